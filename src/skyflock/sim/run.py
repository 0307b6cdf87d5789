"""``run(scenario) -> Recording``: the time loop, in compiled chunks between recordings.

Python is entered once per chunk (at most one record interval, and small enough that the
pre-drawn noise stays below ~16 MB), never once per step.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.sim import controllers
from skyflock.sim.init import arena_array, build_model, initial_state, mission_array
from skyflock.sim.state import ACC_SIZE, Model, State
from skyflock.sim.step import advance, collision_candidates

NOISE_BUDGET = 2_000_000  # float64 numbers of pre-drawn outer noise per chunk


@dataclass
class Recording:
    """Snapshots every record interval. T records, N agents, D axes.

    ``counters[t]`` holds the kernel accumulators (see ``state.ACC_*``) summed over the
    interval that ends at ``times[t]`` (zeros at t = 0).
    """

    scenario: Scenario
    times: np.ndarray  # (T,) s
    pos: np.ndarray  # (T, N, D) m
    vel: np.ndarray  # (T, N, D) m/s
    active: np.ndarray  # (T, N) bool
    counters: np.ndarray  # (T, ACC_SIZE) int64
    model: Model
    final: State


def refreshes_in(k: int, n: int, every: int) -> int:
    """How many steps k' in [k, k + n) satisfy k' % every == 0."""
    return (k + n - 1) // every - (k - 1) // every


def run(sc: Scenario, progress: Callable[[int, int], None] | None = None) -> Recording:
    """Simulate a scenario and record it (no metrics; see ``skyflock.simulate``)."""
    m = build_model(sc)
    st = initial_state(sc, m)
    params = controllers.get(sc.controller.name).pack(sc.controller)
    arena, mission = arena_array(sc), mission_array(sc)
    n, dim = st.pos.shape
    total = sc.steps
    every = round(sc.run.record_interval / sc.run.dt)
    n_rec = total // every + 1
    rec = Recording(
        scenario=sc,
        times=np.arange(n_rec) * every * sc.run.dt,
        pos=np.empty((n_rec, n, dim)),
        vel=np.empty((n_rec, n, dim)),
        active=np.empty((n_rec, n), dtype=np.bool_),
        counters=np.zeros((n_rec, ACC_SIZE), dtype=np.int64),
        model=m,
        final=st,
    )
    _snapshot(rec, 0, st)
    chunks = chunk_plan(total, every, max(1, NOISE_BUDGET // (n * dim)))
    draws = _prefetch(_noise_chunks(sc, m, chunks, n, dim))
    ii, jj = collision_candidates(m, st)
    acc = np.zeros(ACC_SIZE, dtype=np.int64)
    threads = numba.get_num_threads()
    for (k, n_steps), (noise, gps) in zip(chunks, draws, strict=True):
        ii, jj = advance(
            m, st, k, n_steps, params, arena, mission, noise, gps, ii, jj, acc, threads
        )
        k += n_steps
        if k % every == 0:
            t = k // every
            _snapshot(rec, t, st)
            rec.counters[t] = acc
            acc[:] = 0
        if progress is not None:
            progress(k, total)
    return rec


def chunk_plan(total: int, every: int, cap: int) -> list[tuple[int, int]]:
    """(first step, length) of each compiled chunk: never across a record point."""
    plan, k = [], 0
    while k < total:
        n_steps = min(every - k % every, cap, total - k)
        plan.append((k, n_steps))
        k += n_steps
    return plan


def _noise_chunks(sc: Scenario, m: Model, chunks, n: int, dim: int):
    """Standard normals for each chunk, drawn in step order from the named streams."""
    noise_gen = rng.stream(sc.run.seed, "outer_noise")
    gps_gen = rng.stream(sc.run.seed, "gps", 1)
    for k, n_steps in chunks:
        shape = (n_steps, n, dim) if m.outer_gain > 0 else (0, n, dim)
        noise = noise_gen.standard_normal(shape)
        gps = gps_gen.standard_normal((refreshes_in(k, n_steps, m.refresh_steps), 2, n, dim))
        yield noise, gps


def _prefetch(items: Iterator):
    """Yield from ``items``, computing the next item in a thread meanwhile.

    numpy draws without the GIL and the compiled chunk runs without it, so drawing the
    next chunk's noise overlaps with simulating this one. The draws happen in the same
    order as without prefetching, so the numbers are identical.
    """
    with ThreadPoolExecutor(max_workers=1) as pool:
        future = pool.submit(next, items, None)
        while (item := future.result()) is not None:
            future = pool.submit(next, items, None)
            yield item


def _snapshot(rec: Recording, t: int, st: State) -> None:
    rec.pos[t] = st.pos
    rec.vel[t] = st.vel
    rec.active[t] = st.active
