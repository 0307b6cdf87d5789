"""``run(scenario) -> Recording``: the time loop, in compiled chunks between recordings.

Python is entered once per chunk (at most one record interval, small enough that the
pre-drawn noise stays below ~16 MB, and one refresh period when the refresh of a large
swarm runs on threads), never once per step.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.record.recording import ACC_SIZE, Recording
from skyflock.sim import controllers
from skyflock.sim.collisions import collision_candidates
from skyflock.sim.comms import (
    SINR,
    LinkState,
    medium_params,
    new_link_state,
    schedule_frame,
    with_capacity,
)
from skyflock.sim.init import arena_array, initial_state, mission_array
from skyflock.sim.mission import Path, track_target
from skyflock.sim.state import State, history_slots
from skyflock.sim.step import Model, build_model, count_links, refresh_view, sense

NOISE_BUDGET = 2_000_000  # float64 numbers of pre-drawn outer noise per chunk


def memory_needed(sc: Scenario) -> int:
    """Bytes of the recording (pos, vel, active per record) and of the delay ring."""
    n, dim = sc.swarm.count, sc.run.dims
    records = round(sc.run.duration / sc.run.record_interval) + 1
    steps = round(sc.comms.delay / sc.run.dt), round(sc.sensing.refresh_period / sc.run.dt)
    slots = history_slots(*steps, medium_params(sc).hold)
    battery = 8 if sc.vehicle.power_model != "none" else 0
    estimates = 8 * (dim + 1) if sc.faults.estimator != "none" else 0
    window = round(sc.faults.window / sc.run.dt) if sc.faults.estimator == "batch" else 0
    return (records * n * (2 * dim * 8 + 1 + battery + estimates)
            + 2 * (slots + window) * n * dim * 8)  # fmt: skip


def check_memory(sc: Scenario, fraction: float = 0.8) -> None:
    """Raise a ConfigError, before allocating, when a run cannot fit in memory."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # not available: no check
        return
    need = memory_needed(sc)
    if need > fraction * total:
        raise ConfigError(
            "run.record_interval",
            sc.run.record_interval,
            f"a value (or a smaller swarm.count, run.duration or comms.delay) that fits in "
            f"memory: the run needs {need / 2**30:.1f} GiB, the machine has "
            f"{total / 2**30:.1f} GiB",
        )


def refreshes_in(k: int, n: int, every: int) -> int:
    """How many steps k' in [k, k + n) satisfy k' % every == 0."""
    return (k + n - 1) // every - (k - 1) // every


PARALLEL_MIN_AGENTS = 2000  # below this a thread hand-off per refresh costs more than it saves


def default_threads() -> int:
    """Threads for the refresh of large swarms: $SKYFLOCK_THREADS, else the usable cores."""
    env = os.environ.get("SKYFLOCK_THREADS")
    return max(1, int(env)) if env else max(1, len(os.sched_getaffinity(0)))


def run(
    sc: Scenario,
    progress: Callable[[int, int], None] | None = None,
    threads: int | None = None,
    keep_partial: bool = False,
) -> Recording:
    """Simulate a scenario and record it (no metrics; see ``skyflock.simulate``).

    With ``keep_partial``, Ctrl-C ends the run early and returns the records made so far
    (``Recording.complete`` is then False) instead of raising KeyboardInterrupt.

    Swarms of at least PARALLEL_MIN_AGENTS agents split each refresh over ``threads``
    threads; every agent's command depends only on its own view, so the numbers are
    identical whatever the thread count.
    """
    check_memory(sc)
    model = build_model(sc)
    core, target = model.core, model.target
    st = initial_state(sc, model)
    spec = controllers.for_scenario(sc)
    params = controllers.agent_params(sc)
    arena, mission = arena_array(sc), mission_array(sc)
    n, dim = st.pos.shape
    path = Path(target.times, target.points) if target.times.shape[0] > 0 else None
    if path is not None:
        track_target(target, mission, 0)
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
        model=model,
        final=st,
        target=None if path is None else path.position(np.arange(n_rec) * every * sc.run.dt),
        battery=None if model.power is None else np.empty((n_rec, n)),
        estimate=None if model.estimator is None else np.empty((n_rec, n, dim + 1)),
    )
    _snapshot(rec, 0, st)
    threads = threads or default_threads()
    threaded = threads > 1 and n >= PARALLEL_MIN_AGENTS
    cap = max(1, NOISE_BUDGET // (n * dim))
    chunks = chunk_plan(total, every, cap, core.refresh_steps if threaded else total)
    draws = _prefetch(_noise_chunks(sc, core, chunks, n, dim))
    ii, jj = collision_candidates(model.collisions, st)
    acc = np.zeros(ACC_SIZE, dtype=np.int64)
    link_state = new_link_state(model.links, n)
    try:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            for (k, n_steps), (noise, gps) in zip(chunks, draws, strict=True):
                used, sensed = 0, False
                if threaded and k % core.refresh_steps == 0:
                    used = sense(core, model.gps, st, k, gps, 0)
                    if target.times.shape[0] > 1:
                        track_target(target, mission, k)
                    link_state = _threaded_refresh(pool, threads, spec, model, st, link_state,
                                                   k // core.refresh_steps, params, arena,
                                                   mission, acc)  # fmt: skip
                    sensed = True
                done = 0
                while True:
                    ii, jj = spec.advance(model, st, link_state, k + done, n_steps - done, params,
                                          arena, mission, noise[done:], gps, ii, jj, acc, used,
                                          sensed)  # fmt: skip
                    if link_state is None or link_state.report[0] == 0:
                        break
                    # a neighbour table was full at the refresh of step k + done + s: grow it,
                    # redo that refresh here and go on from its motion stage
                    done += int(link_state.report[1])
                    used = int(link_state.report[2])
                    link_state = _threaded_refresh(pool, threads, spec, model, st, link_state,
                                                   (k + done) // core.refresh_steps, params,
                                                   arena, mission, acc)  # fmt: skip
                    sensed = True
                k += n_steps
                if k % every == 0:
                    _snapshot(rec, k // every, st)
                    rec.counters[k // every] = acc
                    acc[:] = 0
                    rec.recorded = k // every + 1
                if progress is not None:
                    progress(k, total)
    except KeyboardInterrupt:
        if not keep_partial:
            raise
    return rec


def _threaded_refresh(pool, threads, spec, model: Model, st: State,
                      link_state: LinkState | None, refresh: int, params, arena, mission,
                      acc) -> LinkState | None:  # fmt: skip
    """The refresh stages (4-5 of ``step``) with blocks of agents on threads (the kernels
    release the GIL).

    The medium access is decided first, serially. A full neighbour table grows and the
    refresh is redone (receivers that fitted get the same result again). Returns the link
    state (a new one if the table grew).
    """
    core, links = model.core, model.links
    sent_pos, sent_vel, grid = refresh_view(core, st, refresh)
    if links is not None and links.link == SINR:
        schedule_frame(core, links, link_state, st, refresh)
    bounds = np.linspace(0, st.pos.shape[0], 4 * threads + 1).astype(np.int64)
    while True:
        if link_state is not None and link_state.report[0] > 0:
            link_state = with_capacity(link_state, int(link_state.report[0]))
        head = (core, links, link_state, st, sent_pos, sent_vel, grid)
        tail = (refresh, params, arena, mission, st.command)
        jobs = [
            pool.submit(spec.refresh, *head, lo, hi, *tail) for lo, hi in itertools.pairwise(bounds)
        ]
        counts = np.array([job.result() for job in jobs])
        need = int(counts[:, 4].max())
        if need == 0:
            break
        link_state.report[0] = need
    total = counts.sum(axis=0)
    count_links(acc, total[0], total[1], total[2], total[3])
    return link_state


def chunk_plan(total: int, every: int, cap: int, boundary: int) -> list[tuple[int, int]]:
    """(first step, length) of each compiled chunk.

    A chunk never crosses a record point (multiple of ``every``) or a multiple of
    ``boundary`` (the refresh period when refreshes are threaded, so that every refresh
    starts a chunk), and is at most ``cap`` steps long.
    """
    plan, k = [], 0
    while k < total:
        n_steps = min(every - k % every, boundary - k % boundary, cap, total - k)
        plan.append((k, n_steps))
        k += n_steps
    return plan


def _noise_chunks(sc: Scenario, core, chunks, n: int, dim: int):
    """Standard normals for each chunk, drawn in step order from the named streams
    (``core``: ``step.Core``)."""
    noise_gen = rng.stream(sc.run.seed, "outer_noise")
    gps_gen = rng.stream(sc.run.seed, "gps", 1)
    for k, n_steps in chunks:
        shape = (n_steps, n, dim) if core.outer_gain > 0 else (0, n, dim)
        noise = noise_gen.standard_normal(shape)
        gps = gps_gen.standard_normal((refreshes_in(k, n_steps, core.refresh_steps), 2, n, dim))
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
    if rec.battery is not None:
        rec.battery[t] = st.battery
    if rec.estimate is not None:
        rec.estimate[t] = st.est
