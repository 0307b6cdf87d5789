"""The time loop, written once: the order of a step's stages and the protocol of a refresh.

Step k, all agents from one snapshot (the stages and their kernels: ``sim.step``):

1-3  ``start``: GPS errors (at a refresh), the broadcast for t + t_del, the moving target
     (at a refresh);
4-5  ``refresh`` (at a refresh, every t_s): the medium access and every agent's view and
     command, held until the next refresh;
6-13 ``motion``: vehicle, faults, wind, outer noise, fault estimation, positions, battery,
     collisions.

``advance`` runs a chunk of steps in compiled code. It stops before the motion of a refresh
that could not finish, with the reason in ``status`` (``STATUS_*``): the neighbour table is
full (grow it and redo that refresh), a drone's state is not finite, or the controller gave a
non-finite command. ``Loop`` is the one Python driver of that protocol: it grows the table
and redoes the refresh (over threads for large swarms), turns a non-finite value or an
exception of an outside controller into one :class:`RunError` line, and is what ``sim.run``,
the learning environments (``skyflock.envs``) and ``benchmarks/profile_stages.py`` step with.

``timer``: None, or an int64 array (``len(STAGES)``,) to which ``advance`` adds the thread
CPU time (ns) of each stage; numba compiles the None case without any clock call.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import literally, types
from numba.extending import overload

from skyflock.errors import RunError, UserError
from skyflock.geometry.jit import kernel, one_line
from skyflock.sim import step
from skyflock.sim.collisions import collide
from skyflock.sim.comms import SINR, schedule_frame, with_capacity
from skyflock.sim.energy import drain
from skyflock.sim.faults import actuate, estimate
from skyflock.sim.mission import track_target
from skyflock.sim.state import ACC_PAIRS_IN_RANGE
from skyflock.sim.vehicle import accelerate
from skyflock.sim.wind import apply_wind

# status (int64 (STATUS_SIZE,)): why a chunk stopped, where, and what it needs
STATUS_STOP, STATUS_AT, STATUS_USED, STATUS_NEED, STATUS_AGENT = range(5)
STATUS_SIZE = 5
GO, TABLE_FULL, BAD_COMMAND, BAD_STATE = range(4)  # values of status[STATUS_STOP]

STAGES = ("sense (GPS, broadcast, target)", "state check", "grid", "schedule (sinr)",
          "refresh (views, controller)", "vehicle", "faults", "wind", "outer noise",
          "fault estimation", "positions", "battery", "collisions")  # fmt: skip
(T_SENSE, T_CHECK, T_GRID, T_SCHEDULE, T_REFRESH, T_VEHICLE, T_FAULTS, T_WIND, T_NOISE,
 T_ESTIMATE, T_POSITIONS, T_BATTERY, T_COLLISIONS) = range(len(STAGES))  # fmt: skip

_clock_gettime = types.ExternalFunction("clock_gettime", types.int32(types.int32, types.voidptr))
CLOCK_THREAD_CPUTIME_ID = 3


@kernel
def cpu_ns():
    """This thread's CPU time in ns (clock_gettime from compiled code, ~0.5 us a call)."""
    buf = np.empty(2, np.int64)
    _clock_gettime(CLOCK_THREAD_CPUTIME_ID, buf.ctypes)
    return buf[0] * 1_000_000_000 + buf[1]


def clock(timer):
    """The thread CPU time in ns when timing (``timer`` an array), else 0."""
    return cpu_ns() if timer is not None else 0


def lap(timer, stage, t0):
    """Add the CPU time since ``t0`` to ``timer[stage]``; return the time now."""
    if timer is None:
        return t0
    t = cpu_ns()
    timer[stage] += t - t0
    return t


@overload(clock, inline="always")
def _clock(timer):
    if isinstance(timer, types.NoneType):
        return lambda timer: 0
    return lambda timer: cpu_ns()


@overload(lap, inline="always")
def _lap(timer, stage, t0):
    if isinstance(timer, types.NoneType):
        return lambda timer, stage, t0: t0

    def impl(timer, stage, t0):
        t = cpu_ns()
        timer[stage] += t - t0
        return t

    return impl


@kernel(inline="always")
def first_nonfinite(st):
    """The lowest index of an active drone whose position or velocity is not finite, or -1."""
    n, dim = st.pos.shape
    for i in range(n):
        if st.active[i]:
            for a in range(dim):
                if not (np.isfinite(st.pos[i, a]) and np.isfinite(st.vel[i, a])):
                    return i
    return -1


@kernel(nogil=True)
def start(model, st, k, gps_noise, used, mission):
    """Stages 1-3 of step k: GPS errors and the moving target at a refresh, the broadcast.

    ``gps_noise[used]`` (2, N, D) feeds the GPS processes; returns the updated ``used``.
    Not inlined: numba 0.68 drops the broadcast of ``step.sense`` (inlined) when this
    function is inlined in ``advance`` too (tests/test_step_reference.py catches it).
    """
    used = step.sense(model.core, model.gps, st, k, gps_noise, used)
    if k % model.core.refresh_steps == 0 and model.target.times.shape[0] > 1:
        track_target(model.target, mission, k)
    return used


@kernel
def refresh(ident, core, links, link_state, st, k, params, arena, mission, acc, status, timer):
    """Stages 4-5 of step k, a refresh: every active agent's held command, serially.

    With sinr links the medium access of the frame is decided first (a serial pre-pass).
    Returns True when it is done; else False, counting nothing, with status[STATUS_STOP]:
    TABLE_FULL (grow the neighbour table to status[STATUS_NEED] entries and redo), BAD_STATE
    or BAD_COMMAND (drone status[STATUS_AGENT]). ``Loop.refresh`` splits the same work over
    threads for large swarms (bit-identical result).
    """
    ident = literally(ident)
    t = clock(timer)
    bad = first_nonfinite(st)
    t = lap(timer, T_CHECK, t)
    if bad >= 0:
        status[STATUS_STOP] = BAD_STATE
        status[STATUS_AGENT] = bad
        return False
    r = k // core.refresh_steps
    sent_pos, sent_vel, grid = step.refresh_view(core, st, r)
    t = lap(timer, T_GRID, t)
    if links is not None and links.link == SINR:
        schedule_frame(core, links, link_state, st, r)
    t = lap(timer, T_SCHEDULE, t)
    got = step.refresh_agents(ident, core, links, link_state, st, sent_pos, sent_vel, grid, 0,
                              st.pos.shape[0], r, params, arena, mission,
                              st.command)  # fmt: skip
    lap(timer, T_REFRESH, t)
    if got[5] >= 0:
        status[STATUS_STOP] = BAD_COMMAND
        status[STATUS_AGENT] = got[5]
        return False
    if links is not None and got[4] > 0:
        status[STATUS_STOP] = TABLE_FULL
        status[STATUS_NEED] = got[4]
        return False
    step.count_links(acc, got[0], got[1], got[2], got[3])
    return True


@kernel
def motion(core, vehicle, faults, wind, estimator, power, collisions, st, noise, s, k, ii, jj,
           acc, timer):  # fmt: skip
    """Stages 6-13 of step k (chunk step s): vehicle, faults, wind, outer noise, fault
    estimation, positions, battery, collisions. Returns the Verlet list (ii, jj).

    noise: (n_steps, N, D) standard normals of the chunk, or (0, N, D) without outer noise.
    A stage whose tuple is None is pruned at compile time (a separate, cached compilation
    for each combination of stages).
    """
    t = clock(timer)
    accelerate(vehicle, st.active, st.vel, st.own_rate, st.command, st.integ, st.new_vel)
    t = lap(timer, T_VEHICLE, t)
    if faults is not None:
        actuate(faults, st, k)
    t = lap(timer, T_FAULTS, t)
    if wind is not None:
        apply_wind(wind, st, k)
    t = lap(timer, T_WIND, t)
    noisy = noise.shape[0] > 0
    rows = (st.active, st.pos, st.prev_pos, st.vel, st.new_vel, st.built_pos)
    if estimator is None and power is None:  # one pass: noise, positions, velocities
        far2 = step.integrate(core, *rows, noise, s, noisy, True, True)
        t = lap(timer, T_POSITIONS, t)
    else:
        step.integrate(core, *rows, noise, s, noisy, False, False)
        t = lap(timer, T_NOISE, t)
        if estimator is not None:
            estimate(estimator, st, k)
        t = lap(timer, T_ESTIMATE, t)
        far2 = step.integrate(core, *rows, noise, s, False, True, False)
        t = lap(timer, T_POSITIONS, t)
        if power is not None:
            drain(power, st, k)
        step.integrate(core, *rows, noise, s, False, False, True)
        t = lap(timer, T_BATTERY, t)
    ii, jj = collide(collisions, st, k, ii, jj, acc, far2)
    lap(timer, T_COLLISIONS, t)
    return ii, jj


@kernel(nogil=True)
def advance(ident, model, st, link_state, k0, n_steps, params, arena, mission, noise, gps_noise,
            ii, jj, acc, status, sensed, finish, timer):  # fmt: skip
    """Steps k0 .. k0 + n_steps - 1 in compiled code; with ``finish``, also stages 1-5 of
    step k0 + n_steps (the environments stop there, with the observations made).

    model: ``step.Model``; link_state: a ``comms.LinkState`` when ``model.links`` is set,
    else None. params (N, P): the controller's parameter rows; arena, mission: the
    controller protocol's arrays (``controllers.base``; the mission is updated in place).
    noise: (n_steps, N, D) standard normals (or (0, N, D) when sigma_out = 0); gps_noise:
    (R, 2, N, D) standard normals, one slice per refresh in the chunk (own and broadcast
    processes), of which status[STATUS_USED] are already consumed (updated). ii, jj: the
    collision candidate list. With ``sensed``, stages 1-5 of step k0 were done by the caller
    (a threaded or redone refresh). Returns the (possibly rebuilt) candidate list.

    A refresh that cannot finish (``refresh``) stops the loop before its motion stage with
    status[STATUS_AT] = its chunk step s: the caller grows the table and redoes the refresh
    (then resumes at step k0 + s with ``sensed``), or reports the non-finite value.
    """
    ident = literally(ident)  # one compiled loop per controller (controllers.dispatch)
    core = model.core
    for s in range(n_steps + 1 if finish else n_steps):
        k = k0 + s
        if s > 0 or not sensed:
            t = clock(timer)
            if k % core.refresh_steps == 0 or (k + core.delay_steps) % core.refresh_steps == 0:
                # (stages 1-3 have nothing to do on the other steps: a call of ``start``,
                # which passes the whole State, costs ~0.3 us)
                status[STATUS_USED] = start(model, st, k, gps_noise, status[STATUS_USED],
                                            mission)  # fmt: skip
            lap(timer, T_SENSE, t)
            status[STATUS_AT] = s  # where an exception in the controller came from
            if k % core.refresh_steps == 0 and not refresh(ident, core, model.links, link_state,
                                                           st, k, params, arena, mission, acc,
                                                           status, timer):  # fmt: skip
                status[STATUS_AT] = s
                return ii, jj
        if s < n_steps:
            ii, jj = motion(core, model.vehicle, model.faults, model.wind, model.estimator,
                            model.power, model.collisions, st, noise, s, k, ii, jj, acc,
                            timer)  # fmt: skip
    return ii, jj


# The refresh is threaded by its work, the neighbour pairs in range: a thread hand-off costs
# ~0.1-0.4 ms of Python per refresh (the State's dispatch, the blocks), a pair ~20-40 ns.
PARALLEL_MIN_AGENTS = 2000  # from this many drones every refresh is threaded
PARALLEL_MIN_PAIRS = 30_000  # from MIN_BY_WORK drones: threaded when the last refresh had these
PARALLEL_MIN_BY_WORK = 500  # below this a refresh has too little work to split (N (N-1) pairs)


class Loop:
    """The time loop of one swarm with one controller (``controllers.registry.Controller``).

    ``steps`` runs a chunk; a refresh that stopped is grown and redone here (``refresh``).
    With ``threads`` > 1 the refresh is split over the threads (4 blocks each) when it has
    enough work: always from PARALLEL_MIN_AGENTS drones, and from PARALLEL_MIN_BY_WORK
    drones when the previous refresh counted at least PARALLEL_MIN_PAIRS pairs in range (a
    dense swarm; the first refresh is serial). Every agent's command depends only on its own
    view, so the numbers are identical whatever the thread count and whichever refreshes
    were threaded. ``threaded``: refreshes may be done here, on the threads, so a chunk must
    start at each refresh (``sim.run.chunk_plan``); ``threaded_refreshes`` counts them.
    """

    def __init__(self, spec, model, params: np.ndarray, arena: np.ndarray, threads: int = 1):
        self.spec, self.model, self.params, self.arena = spec, model, params, arena
        self.threads = max(1, threads)
        n = params.shape[0]
        self.threaded = self.threads > 1 and n >= min(PARALLEL_MIN_AGENTS, PARALLEL_MIN_BY_WORK)
        self.last_pairs = -1 if n < PARALLEL_MIN_AGENTS else PARALLEL_MIN_PAIRS  # -1: unknown
        self.threaded_refreshes = 0
        self.status = np.zeros(STATUS_SIZE, np.int64)
        self._pool = None

    def _split(self, k: int) -> bool:
        """Refresh step k on the threads (enough work last time, or a large swarm)."""
        if not self.threaded or k % self.model.core.refresh_steps != 0:
            return False
        return self.params.shape[0] >= PARALLEL_MIN_AGENTS or self.last_pairs >= PARALLEL_MIN_PAIRS

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def steps(self, st, link_state, k: int, n_steps: int, mission, noise, gps, ii, jj, acc,
              finish: bool = False, sensed: bool = False, timer=None):  # fmt: skip
        """Steps k .. k + n_steps - 1 (with ``finish``, and stages 1-5 of k + n_steps).

        gps: this chunk's GPS draws, none used yet. Returns (ii, jj, link_state): the
        collision list and the link state (a new one if the neighbour table grew).
        RunError when a drone's state or command turns non-finite or an outside controller
        raises (the state is then that of the refresh that failed).
        """
        status, core = self.status, self.model.core
        status[:] = 0
        done = 0
        if not sensed and n_steps > 0 and self._split(k):
            status[STATUS_USED] = self._call(start, self.model, st, k, gps, 0, mission)
            link_state = self.refresh(st, link_state, k, mission, acc, split=True)
            sensed = True
        pairs = int(acc[ACC_PAIRS_IN_RANGE])
        while True:
            ii, jj = self._call(self.spec.advance, self.model, st, link_state, k + done,
                                n_steps - done, self.params, self.arena, mission, noise[done:],
                                gps, ii, jj, acc, status, sensed, finish, timer,
                                at=k + done, chunk=True)  # fmt: skip
            if status[STATUS_STOP] == GO:
                if self.threaded and not (sensed or finish) and k % core.refresh_steps == 0:
                    self.last_pairs = int(acc[ACC_PAIRS_IN_RANGE]) - pairs  # its one refresh
                return ii, jj, link_state
            done += int(status[STATUS_AT])
            if status[STATUS_STOP] != TABLE_FULL:
                raise self.failure(k + done)
            # a neighbour table was full at the refresh of step k + done: grow it, redo that
            # refresh here and go on from its motion stage
            link_state = self.refresh(st, link_state, k + done, mission, acc)
            sensed = True

    def refresh(self, st, link_state, k: int, mission, acc, split: bool | None = None):
        """Stages 4-5 of step k (after ``start``) in blocks of agents, on the threads when
        ``split`` (default: when there is enough work; the kernels release the GIL); a full
        neighbour table grows and the refresh is redone (receivers that fitted get the same
        result again). Returns the link state (a new one if the table grew); RunError on a
        non-finite state or command."""
        core, links, status = self.model.core, self.model.links, self.status
        bad = first_nonfinite(st)
        if bad >= 0:
            status[STATUS_STOP], status[STATUS_AGENT] = BAD_STATE, bad
            raise self.failure(k)
        r = k // core.refresh_steps
        sent_pos, sent_vel, grid = step.refresh_view(core, st, r)
        if links is not None and links.link == SINR:
            schedule_frame(core, links, link_state, st, r)
        split = self._split(k) if split is None else split
        blocks = 4 * self.threads if split else 1
        bounds = np.linspace(0, st.pos.shape[0], blocks + 1).astype(np.int64)
        need = int(status[STATUS_NEED]) if status[STATUS_STOP] == TABLE_FULL else 0
        while True:
            if need > 0:
                link_state = with_capacity(link_state, need)
            head = (link_state, st, sent_pos, sent_vel, grid)
            tail = (r, self.params, self.arena, mission, st.command)
            args = [(*head, lo, hi, *tail) for lo, hi in itertools.pairwise(bounds)]
            counts = np.array(self._blocks(args, k))
            bad = counts[:, 5][counts[:, 5] >= 0]
            if bad.size:
                status[STATUS_STOP], status[STATUS_AGENT] = BAD_COMMAND, bad.min()
                raise self.failure(k)
            need = int(counts[:, 4].max())
            if need == 0:
                break
            if need <= link_state.held_id.shape[1]:  # cannot happen: never loop on it
                raise RuntimeError(f"neighbour table of {need} entries reported full")
        total = counts.sum(axis=0)
        step.count_links(acc, total[0], total[1], total[2], total[3])
        self.last_pairs = int(total[0])
        self.threaded_refreshes += split
        status[STATUS_STOP] = GO
        return link_state

    def _blocks(self, args, k: int) -> list:
        refresh_block = self.spec.refresh
        core, links = self.model.core, self.model.links
        if len(args) == 1:
            return [self._call(refresh_block, core, links, *args[0], at=k)]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.threads)
        jobs = [self._pool.submit(self._call, refresh_block, core, links, *a, at=k) for a in args]
        return [job.result() for job in jobs]

    def _call(self, fn, *args, at: int = 0, chunk: bool = False):
        """fn(*args) at step ``at`` (``chunk``: a chunk from there, whose last step begun is in
        the status); an exception from an outside controller's code becomes a RunError."""
        try:
            return fn(*args)
        except UserError:
            raise
        except Exception as exc:
            if self.spec.builtin:
                raise
            t = (at + (int(self.status[STATUS_AT]) if chunk else 0)) * self.model.core.dt
            raise RunError(f"{self.spec.source}: {type(exc).__name__}: {one_line(exc)} "
                           f"(controller {self.spec.name}, at t = {t:g} s)") from exc  # fmt: skip

    def failure(self, k: int) -> RunError:
        """The RunError of a refresh at step k that stopped on a non-finite value."""
        spec, status = self.spec, self.status
        agent, t = int(status[STATUS_AGENT]), k * self.model.core.dt
        where = spec.name if spec.builtin else f"{spec.name} ({spec.source})"
        if status[STATUS_STOP] == BAD_COMMAND:
            return RunError(f"controller {where} produced a non-finite command for drone "
                            f"{agent} at t = {t:g} s")  # fmt: skip
        return RunError(f"the state of drone {agent} turned non-finite before t = {t:g} s "
                        f"(controller {where})")  # fmt: skip
