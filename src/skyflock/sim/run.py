"""``run(scenario) -> Recording``: the time loop, in compiled chunks between recordings.

Python is entered once per chunk (at most one record interval, small enough that the
pre-drawn noise stays below ~16 MB, and one refresh period when the refresh of a large
swarm runs on threads), never once per step.

``snapshots`` is the loop itself: it yields at every record point, with the
:class:`Checkpoint` a run can be resumed from (``skyflock.runner`` writes both as it goes);
``run`` collects its records into one :class:`Recording`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.record import links
from skyflock.record.recording import ACC_SIZE, Recording
from skyflock.sim import controllers
from skyflock.sim.collisions import collision_candidates
from skyflock.sim.comms import LinkState, new_link_state
from skyflock.sim.comms.table import INITIAL_CAPACITY
from skyflock.sim.init import arena_array, initial_state, mission_array
from skyflock.sim.loop import (
    BAD_STATE,
    STATUS_AGENT,
    STATUS_STOP,
    Loop,
    first_nonfinite,
)
from skyflock.sim.mission import Path, track_target
from skyflock.sim.state import recorded
from skyflock.sim.step import STATE_VARS, Model, State, build_model, sizes

NOISE_BUDGET = 2_000_000  # float64 numbers of pre-drawn outer noise per chunk


def memory_needed(sc: Scenario) -> int:
    """Bytes of the recording (every recorded array, per record) and of the state."""
    z, model = sizes(sc), build_model(sc)
    return records(sc) * record_bytes(sc, model) + sum(var.nbytes(z) for var in STATE_VARS)


def record_bytes(sc: Scenario, model: Model) -> int:
    """Bytes of one record: its recorded arrays, and with ``run.record_links`` the links
    heard (int32 per drone) and, for "lists", their senders, estimated at the neighbour
    table's initial capacity per drone (the real count is that of the links delivered)."""
    z = sizes(sc)
    links = {"none": 0, "counts": 4, "lists": 4 + 4 * min(max(z.N - 1, 1), INITIAL_CAPACITY)}
    return (
        sum(var.nbytes(z) for var in recorded(STATE_VARS, model)) + links[sc.run.record_links] * z.N
    )


def physical_memory() -> float:
    """Bytes of RAM (inf when the system does not say)."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def check_memory(sc: Scenario, fraction: float = 0.8) -> None:
    """Raise a ConfigError, before allocating, when a run cannot fit in memory (no check
    when the system does not say how much it has)."""
    total = physical_memory()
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


def default_threads() -> int:
    """Threads for the refresh of large swarms: $SKYFLOCK_THREADS, else the usable cores."""
    env = os.environ.get("SKYFLOCK_THREADS")
    return max(1, int(env)) if env else max(1, len(os.sched_getaffinity(0)))


class Checkpoint(NamedTuple):
    """All the time loop carries from one record point to the next: a run resumed from it
    goes on exactly as the uninterrupted run (the kernel counters are zero at a record point,
    and every other random number is counter-based, keyed by the seed and the step)."""

    step: int  # k, steps done (a multiple of the steps per record)
    state: State  # every per-agent array, with the delay ring and the estimators' windows
    link_state: LinkState | None  # the neighbour table and schedule (None: disk links)
    candidates: tuple[np.ndarray, np.ndarray]  # (ii, jj): the collision pairs' Verlet list
    mission: np.ndarray  # the controller protocol's mission array (moving target in place)
    streams: tuple[dict, dict] | None  # bit_generator.state of the outer-noise and GPS
    # streams after the draws of steps < step (None: fresh streams, at step 0)


class Snapshot(NamedTuple):
    """The loop at a record point. Its arrays are the live ones: copy what you keep before
    asking for the next snapshot."""

    record: int  # t: the record's index (time t * run.record_interval)
    counters: np.ndarray  # (ACC_SIZE,) int64, kernel counters summed over the interval
    checkpoint: Checkpoint


def run(
    sc: Scenario,
    progress: Callable[[int, int], None] | None = None,
    threads: int | None = None,
    keep_partial: bool = False,
) -> Recording:
    """Simulate a scenario and record it (no metrics; see ``skyflock.simulate``).

    With ``keep_partial``, Ctrl-C ends the run early and returns the records made so far
    (``Recording.complete`` is then False) instead of raising KeyboardInterrupt.

    Large or dense swarms split each refresh over ``threads`` threads (``loop.Loop``: by
    the drones and the neighbour pairs in range); every agent's command depends only on its
    own view, so the numbers are identical whatever the thread count.
    """
    check_memory(sc)
    model = build_model(sc)
    rec = new_recording(sc, model, 0, records(sc))
    try:
        for snap in snapshots(sc, model, progress, threads):
            record_into(rec, snap.record, snap)
            rec.final = snap.checkpoint.state
            rec.recorded = snap.record + 1
    except KeyboardInterrupt:
        if not keep_partial or rec.recorded == 0:
            raise
    return rec


def records(sc: Scenario) -> int:
    """Records of the whole run (t = 0 included)."""
    return sc.steps // round(sc.run.record_interval / sc.run.dt) + 1


def new_recording(sc: Scenario, model: Model, first: int, count: int) -> Recording:
    """An empty Recording of records first .. first + count - 1 (a whole run, or a buffer
    of part of it), with room for every array the stages record (``state.recorded``);
    ``final`` and ``recorded`` are set as records are made."""
    every = round(sc.run.record_interval / sc.run.dt)
    times = np.arange(first, first + count) * every * sc.run.dt
    z = sizes(sc)
    target = model.target
    path = Path(target.times, target.points) if target.times.shape[0] > 0 else None
    arrays = {var.record: np.empty((count, *var.shape_in(z)), var.dtype)
              for var in recorded(STATE_VARS, model)}  # fmt: skip
    return Recording(
        scenario=sc,
        times=times,
        counters=np.zeros((count, ACC_SIZE), dtype=np.int64),
        model=model,
        final=None,
        target=None if path is None else path.position(times),
        recorded=0,
        controller=controllers.registry.provenance(sc),
        links_heard=None if sc.run.record_links == "none" else np.zeros((count, z.N), np.int32),
        links_from=[None] * count if sc.run.record_links == "lists" else None,
        **arrays,
    )


def snapshots(
    sc: Scenario,
    model: Model | None = None,
    progress: Callable[[int, int], None] | None = None,
    threads: int | None = None,
    start: Checkpoint | None = None,
) -> Iterator[Snapshot]:
    """The time loop: a :class:`Snapshot` at every record point, from t = 0 or after the
    ``start`` checkpoint (its own record is not repeated).

    ``model``: ``build_model(sc)`` (built when None). ``progress(k, total)`` is called after
    each compiled chunk (steps done, steps of the run). A drone whose state or command turns
    non-finite, or an outside controller that raises, ends the loop with a ``loop.RunError``
    (the snapshots before it were all finite).
    """
    model = model or build_model(sc)
    core, target = model.core, model.target
    spec = controllers.for_scenario(sc)
    params = controllers.agent_params(sc)
    total = sc.steps
    every = round(sc.run.record_interval / sc.run.dt)
    acc = np.zeros(ACC_SIZE, dtype=np.int64)
    if start is None:
        st = initial_state(sc, model)
        mission = mission_array(sc)
        if target.times.shape[0] > 0:
            track_target(target, mission, 0)
        ii, jj = collision_candidates(model.collisions, st)
        link_state = new_link_state(model.links, st.pos.shape[0])
        k0, streams = 0, None
        yield Snapshot(0, acc, Checkpoint(0, st, link_state, (ii, jj), mission, None))
    else:
        k0, st, link_state, (ii, jj), mission, streams = start
    n, dim = st.pos.shape
    stepper = Loop(spec, model, params, arena_array(sc), threads or default_threads())
    cap = max(1, NOISE_BUDGET // (n * dim))
    chunks = chunk_plan(total, every, cap, core.refresh_steps if stepper.threaded else total, k0)
    draws = _prefetch(_noise_chunks(sc, core, chunks, n, dim, streams))
    try:
        for (k, n_steps), (noise, gps, streams) in zip(chunks, draws, strict=True):
            ii, jj, link_state = stepper.steps(st, link_state, k, n_steps, mission, noise, gps,
                                               ii, jj, acc)  # fmt: skip
            k += n_steps
            if k % every == 0:
                bad = first_nonfinite(st)
                if bad >= 0:  # between two refreshes: not recorded either
                    stepper.status[STATUS_STOP], stepper.status[STATUS_AGENT] = BAD_STATE, bad
                    raise stepper.failure(k)
                cp = Checkpoint(k, st, link_state, (ii, jj), mission, streams)
                yield Snapshot(k // every, acc, cp)
                acc[:] = 0
            if progress is not None:
                progress(k, total)
    finally:
        stepper.close()


def record_into(rec: Recording, row: int, snap: Snapshot) -> None:
    """Copy a snapshot's records into row ``row`` of ``rec``."""
    st = snap.checkpoint.state
    for var in recorded(STATE_VARS, rec.model):
        getattr(rec, var.record)[row] = getattr(st, var.name)
    rec.counters[row] = snap.counters
    if rec.links_heard is not None:  # run.record_links: read from the neighbour table
        ls, sc = snap.checkpoint.link_state, rec.scenario
        every = round(sc.sensing.refresh_period / sc.run.dt)
        refresh = links.last_refresh(snap.checkpoint.step, every)
        counts, senders = links.heard(ls.held_id, ls.held_at, ls.held_count, st.active, refresh)
        rec.links_heard[row] = counts
        if rec.links_from is not None:
            rec.links_from[row] = senders


def checkpoint_arrays(cp: Checkpoint) -> dict[str, np.ndarray]:
    """A checkpoint as a flat dict of arrays (``record.parts`` writes it as .npz)."""
    out = {"step": np.int64(cp.step), "mission": cp.mission,
           "candidates.ii": cp.candidates[0], "candidates.jj": cp.candidates[1],
           "streams": np.array(json.dumps(cp.streams))}  # fmt: skip
    out |= {f"state.{name}": value for name, value in zip(State._fields, cp.state, strict=True)}
    if cp.link_state is not None:
        out |= {f"links.{name}": value
                for name, value in zip(LinkState._fields, cp.link_state, strict=True)}  # fmt: skip
    return out


def checkpoint_from(sc: Scenario, arrays: dict[str, np.ndarray]) -> Checkpoint:
    """The :class:`Checkpoint` that :func:`checkpoint_arrays` wrote, for the same scenario
    (ConfigError naming what does not fit if the arrays are not that scenario's)."""
    n, dim = sc.swarm.count, sc.run.dims
    pos = arrays.get("state.pos")
    missing = [f"state.{f}" for f in State._fields if f"state.{f}" not in arrays]
    if missing or pos is None or pos.shape != (n, dim):
        raise ConfigError("checkpoint", "its arrays", f"the state of {n} drones in {dim} "
                          f"axes (missing: {missing[:3]})")  # fmt: skip
    state = State(*(np.ascontiguousarray(arrays[f"state.{f}"]) for f in State._fields))
    link_state = None
    if "links.schedule" in arrays:
        link_state = LinkState(*(np.ascontiguousarray(arrays[f"links.{f}"])
                                 for f in LinkState._fields))  # fmt: skip
    streams = json.loads(str(arrays["streams"]))
    return Checkpoint(
        step=int(arrays["step"]),
        state=state,
        link_state=link_state,
        candidates=(arrays["candidates.ii"], arrays["candidates.jj"]),
        mission=np.ascontiguousarray(arrays["mission"]),
        streams=None if streams is None else tuple(streams),
    )


def chunk_plan(total: int, every: int, cap: int, boundary: int,
               start: int = 0) -> list[tuple[int, int]]:  # fmt: skip
    """(first step, length) of each compiled chunk from step ``start``.

    A chunk never crosses a record point (multiple of ``every``) or a multiple of
    ``boundary`` (the refresh period when refreshes are threaded, so that every refresh
    starts a chunk), and is at most ``cap`` steps long. A chunk's length depends only on
    its first step, so the plan from a record point is the tail of the whole run's plan.
    """
    plan, k = [], start
    while k < total:
        n_steps = min(every - k % every, boundary - k % boundary, cap, total - k)
        plan.append((k, n_steps))
        k += n_steps
    return plan


def _noise_chunks(sc: Scenario, core, chunks, n: int, dim: int, streams=None):
    """Standard normals for each chunk, drawn in step order from the named streams
    (``core``: ``step.Core``), and the streams' states after them.

    ``streams``: the states to start from (a checkpoint's), else the streams are fresh.
    The states are taken here, right after each chunk's draws, because ``_prefetch`` draws
    the next chunk before the loop has simulated this one.
    """
    noise_gen = rng.stream(sc.run.seed, "outer_noise")
    gps_gen = rng.stream(sc.run.seed, "gps", 1)
    if streams is not None:
        noise_gen.bit_generator.state, gps_gen.bit_generator.state = streams
    for k, n_steps in chunks:
        shape = (n_steps, n, dim) if core.outer_gain > 0 else (0, n, dim)
        noise = noise_gen.standard_normal(shape)
        gps = gps_gen.standard_normal((refreshes_in(k, n_steps, core.refresh_steps), 2, n, dim))
        yield noise, gps, (noise_gen.bit_generator.state, gps_gen.bit_generator.state)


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
