"""The stages of a step (DESIGN section 2), their parameters and the state they keep.

One step k, all agents from one snapshot (synchronous update). Each stage is a kernel
``stage(params, st, k, ...)``: its own parameter tuple (built next to it by its module's
``params(sc)``), the ``State`` (below) it updates in place, the step index (t = k dt), then
its other inputs. A stage whose tuple is None is left out of the compiled loop.

====  =========================  ==============================  =============================
step  stage                      kernel                          parameters (``Model`` field)
====  =========================  ==============================  =============================
1     GPS errors (at a refresh)  ``sensing.gps_update``          ``sensing.Gps`` (gps)
2     broadcast for t + t_del    ``step.broadcast``              ``step.Core`` (core)
3     moving target (refresh)    ``mission.track_target``        ``mission.Target`` (target)
4     medium access (refresh)    ``comms.schedule_frame``        ``comms.Links`` (links), sinr
5     views and commands         ``step.refresh_agents``         core, links (None: disk links)
      (refresh; zero-order hold  (``comms.receive``,
      between refreshes)         ``controllers.dispatch``)
6     vehicle: inertia, limits   ``vehicle.vehicle_step``        ``vehicle.Vehicle`` (vehicle)
7     actuator faults            ``faults.actuate``              ``faults.Faults`` (faults)
8     wind                       ``wind.apply_wind``             ``wind.Wind`` (wind)
9     outer noise                ``step.integrate``              core
10    fault estimation           ``faults.estimate``             ``faults.Estimator``
                                                                 (estimator)
11    position: x += v_old dt    ``step.integrate``              core
12    battery drain, landing     ``energy.drain``                ``energy.Power`` (power)
13    collisions (crash mode)    ``collisions.collide``          ``collisions.Collisions``
                                                                 (collisions)
====  =========================  ==============================  =============================

The time loop that calls them in this order is ``sim.loop``: stages 1-3 are its ``start``,
4-5 its ``refresh`` (every t_s), 6-13 its ``motion``. ``Model`` holds one tuple per stage
and ``build_model`` builds it. Adding a stage means: its tuple, ``params``, kernel and state
arrays (``STATE``, ``state.Var``) in its own module, a ``Model`` field, a line in
``build_model``, the module in ``STATEFUL``, a call in ``loop.motion`` (or ``loop.start``)
and a row above.

The off stages are pruned at compile time: the loop hands each optional tuple to
``motion`` or ``refresh`` as an argument, and numba removes an ``if p is not None:`` block
when ``p`` is typed None. So a run compiles (and caches) only the stages it uses.
"""

from __future__ import annotations

import sys
from typing import NamedTuple

import numpy as np
from numba import literally

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import (
    block,
    build_grid,
    candidates,
    gap,
    slot_span,
    wrap_delta,
)
from skyflock.sim import collisions, energy, faults, mission, sensing, state, vehicle, wind
from skyflock.sim.collisions import Collisions
from skyflock.sim.collisions import params as collision_params
from skyflock.sim.comms import (
    SINR,
    Links,
    link_budget,
    medium_params,
    receive,
    receive_indexed,
    scratch,
    sinr_index,
)
from skyflock.sim.comms import params as link_params
from skyflock.sim.controllers.base import CTX_AGENT, CTX_KEY, CTX_REFRESH, CTX_SIZE
from skyflock.sim.controllers.dispatch import command
from skyflock.sim.energy import Power
from skyflock.sim.energy import params as power_params
from skyflock.sim.faults import Estimator, Faults, estimator_params
from skyflock.sim.faults import params as fault_params
from skyflock.sim.mission import Target
from skyflock.sim.mission import params as target_params
from skyflock.sim.sensing import Gps, gps_update
from skyflock.sim.sensing import params as gps_params
from skyflock.sim.vehicle import Vehicle
from skyflock.sim.vehicle import params as vehicle_params
from skyflock.sim.wind import Wind
from skyflock.sim.wind import params as wind_params

STATE = (
    state.Var("pos", ("N", "D"), np.float64, None, "m, true position", record="pos"),
    state.Var("vel", ("N", "D"), np.float64, None, "m/s, true velocity", record="vel"),
    state.Var("active", ("N",), np.bool_, True, "the drone flies", record="active"),
    state.Var("command", ("N", "D"), np.float64, "vel", "m/s, desired velocity held between "
              "refreshes"),
    state.Var("hist_pos", ("H", "N", "D"), np.float64, lambda z, made: ring(z, made, "pos",
              "sent_err"), "m, broadcast positions waiting to be received (the delay ring)"),
    state.Var("hist_vel", ("H", "N", "D"), np.float64, lambda z, made: ring(z, made, "vel",
              "sent_rate"), "m/s, their velocities"),
    state.Var("new_vel", ("N", "D"), np.float64, "vel", "m/s, scratch: velocities at the end "
              "of the step"),
    state.Var("prev_pos", ("N", "D"), np.float64, "pos", "m, positions at the start of the step"),
)  # fmt: skip


def ring(z: state.Sizes, made: dict, true: str, error: str) -> np.ndarray:
    """The delay ring at t = 0: messages 'sent' before t = 0 carry the initial state (from
    ``init``) plus the broadcast GPS error (from ``sensing``)."""
    return np.repeat((made[true] + made[error])[None], z.H, axis=0)


# the stages that keep state; State is their declarations in this order
STATEFUL = (sys.modules[__name__], sensing, mission, energy, vehicle, wind, faults, collisions)
STATE_VARS = tuple(var for module in STATEFUL for var in module.STATE)
State = state.compose("State", __name__, STATE_VARS)


class Core(NamedTuple):
    """Parameters every refresh reads (timing, ranges, the box, the controller's output) and
    those of the small stages of this module, SI units."""

    dt: float  # s, integration step
    refresh_steps: int  # steps per refresh period t_s
    delay_steps: int  # steps of the communication delay t_del
    comm_range: float  # m, a link needs the true distance <= this
    search_range: float  # m, radius of the neighbour search (sinr: also the interferers)
    period: float  # m, side of the periodic box (arena shape "periodic"), 0 otherwise
    outer_gain: float  # m/s, sqrt(2 sigma_out dt): outer noise per step and axis
    accel_output: bool  # the controller returns an acceleration u: v_d = v_meas + tau u
    tau: float  # s, the vehicle's time constant in that conversion (Vehicle.tau)
    controller_key: int  # the controller's random stream key (the kernel context's ctx[2])
    axes: np.ndarray  # (0,) * D, empty: its ndim is D as a compile-time constant, so the
    # refresh's loops over the axes have a fixed length (~2.5x faster than a loop over a
    # length known at run time)


def params(sc: Scenario) -> Core:
    """The :class:`Core` of a scenario."""
    dt, c = sc.run.dt, sc.comms
    interferers = link_budget(sc)["interference_range"] if c.link == "sinr" else 0.0
    return Core(
        dt=dt,
        refresh_steps=round(sc.sensing.refresh_period / dt),
        delay_steps=round(c.delay / dt),
        comm_range=c.range,
        search_range=max(c.range, interferers) if c.link == "sinr" else c.range,
        period=sc.arena.period,
        outer_gain=float(np.sqrt(2 * sc.outer_noise * dt)),
        accel_output=sc.controller.output == "acceleration",
        tau=vehicle_params(sc).tau,
        controller_key=rng.stream_key(sc.run.seed, sc.controller.name) % 2**52,
        axes=np.empty((0,) * sc.run.dims),
    )


class Model(NamedTuple):
    """The parameters of every stage, one tuple each, in the order of the step.

    An optional stage's field is None when the scenario does not use it: the compiled loop
    then leaves the stage out (module docstring).
    """

    core: Core
    gps: Gps
    target: Target
    links: Links | None  # None: disk links without weather loss
    vehicle: Vehicle
    faults: Faults | None  # None: no faults injected or estimated
    wind: Wind | None  # None: no wind and no gusts
    estimator: Estimator | None  # None: faults.estimator = "none"
    power: Power | None  # None: no power model (batteries never drain)
    collisions: Collisions


def build_model(sc: Scenario) -> Model:
    """The frozen :class:`Model` of a scenario: every stage's ``params(sc)``."""
    return Model(
        core=params(sc),
        gps=gps_params(sc),
        target=target_params(sc),
        links=link_params(sc),
        vehicle=vehicle_params(sc),
        faults=fault_params(sc),
        wind=wind_params(sc),
        estimator=estimator_params(sc),
        power=power_params(sc),
        collisions=collision_params(sc),
    )


def sizes(sc: Scenario) -> state.Sizes:
    """The sizes of a scenario's state arrays."""
    n, dim, f = sc.swarm.count, sc.run.dims, sc.faults
    delay, refresh = round(sc.comms.delay / sc.run.dt), round(sc.sensing.refresh_period / sc.run.dt)
    hold = medium_params(sc).hold
    window = round(f.window / sc.run.dt) if f.estimator == "batch" else 0
    return state.Sizes(N=n, D=dim, H=state.history_slots(delay, refresh, hold), W=window,
                       R=n if f.estimator == "rls" else 0)  # fmt: skip


@kernel(inline="always")
def broadcast(core, st, k):
    """Stage 2 of step k: if a refresh reads this step's messages t_del later, store every
    agent's true state plus its broadcast GPS error (m, m/s) in the delay ring
    st.hist_pos, st.hist_vel (H, N, D), slot (that refresh's index) mod H."""
    r_steps, d_steps = core.refresh_steps, core.delay_steps
    if (k + d_steps) % r_steps != 0:
        return
    slot = ((k + d_steps) // r_steps) % st.hist_pos.shape[0]
    n, dim = st.pos.shape
    for i in range(n):
        for a in range(dim):
            st.hist_pos[slot, i, a] = st.pos[i, a] + st.sent_err[i, a]
            st.hist_vel[slot, i, a] = st.vel[i, a] + st.sent_rate[i, a]


@kernel(nogil=True, inline="always")
def sense(core, gps, st, k, gps_noise, used):
    """Stages 1-2 of step k: GPS errors (at a refresh) and the broadcast for t + t_del.

    ``gps_noise[used]`` (2, N, D) feeds the GPS processes; returns the updated ``used``.
    """
    if k % core.refresh_steps == 0:
        gps_update(gps, st, gps_noise[used])
        used += 1
    broadcast(core, st, k)
    return used


@kernel(nogil=True)
def refresh_agents(ident, core, links, link_state, st, sent_pos, sent_vel, grid, first, last,
                   refresh, params, arena, mission, cmd):  # fmt: skip
    """Stage 5 for the agents at positions first..last-1 of the grid's cell order: their
    views and commands (m/s) into cmd (N, D).

    Returns (pairs in range, links heard, neighbours in the views, summed age of their data
    in steps, table capacity needed, lowest agent whose command is not finite or -1). A
    capacity > 0 means some receiver's neighbour table was full: those receivers kept their
    old table and command, and the caller must grow the table and redo the refresh (which is
    idempotent for the others).

    ``params`` is (N, P): one parameter row per agent (identical rows unless the controller
    gives agents roles, as implicit leaders do). sent_pos, sent_vel (N, D): the delayed
    broadcasts this refresh reads; grid: a cell list of the true positions (``refresh_view``)
    whose ``order`` holds every active agent, sorted by cell.

    Links are tested on the current true distance; the data used are the neighbours'
    broadcasts from t - t_del (or older ones held in the table), the agent's own state is
    current plus its own GPS error. Each agent's command depends only on its own view, so
    blocks can run in any order. Agents are visited in cell order, and with disk links the
    candidates' data are first copied into rows sorted by cell: neighbours are then read
    from contiguous memory instead of from random places in (N, D) arrays larger than the
    cache (N = 10^6). The values and the order of every view are unchanged.
    ``ident`` (the controller id) is a compile-time literal: see ``controllers.dispatch``.
    ``links`` (``comms.Links``) is None for disk links without weather loss: the link models
    are then pruned at compile time; else ``link_state`` is the ``comms.LinkState`` whose
    schedule this refresh's ``schedule_frame`` has filled.
    """
    ident = literally(ident)
    n, dim = st.pos.shape[0], core.axes.ndim  # D = st.pos.shape[1], known when compiled
    pos, vel, active, own_err, own_rate = st.pos, st.vel, st.active, st.own_err, st.own_rate
    order = grid[4]
    last = min(last, order.shape[0])
    cand = np.empty(n, np.int64)
    nb_pos = np.empty((n, dim))
    nb_vel = np.empty((n, dim))
    nb_age = np.empty(n)
    ctx = np.empty(CTX_SIZE, np.int64)
    ctx[CTX_REFRESH] = refresh
    ctx[CTX_KEY] = core.controller_key
    fresh_age = core.delay_steps * core.dt
    own_pos = np.empty(dim)
    own_vel = np.empty(dim)
    out = np.empty(dim)
    range2 = core.comm_range * core.comm_range
    blind = mission.copy()  # what an agent that does not know the target is given
    blind[0] = 0.0
    in_range = 0
    heard = 0
    views = 0
    age = 0
    need = 0
    bad = -1
    period = core.period
    if links is not None:
        work = scratch(links, n)
        indexed = links.link == SINR and period == 0.0
        index = sinr_index(core, links, link_state, st, grid, indexed)
    else:  # the candidates' true positions and broadcasts, in cell order
        s_lo, s_hi = slot_span(pos, grid, first, last)
        size, dims, start, nz = grid[1], grid[2], grid[3], grid[2][2] if dim == 3 else 1
        # cells whose nearest point is beyond the range are skipped (they can hold no
        # neighbour; the margin covers the rounding of the cell coordinates); not in a box,
        # whose scanned block wraps around
        cull = range2 / (size * size) * (1.0 + 1e-6) if period == 0.0 else np.inf
        c_pos = np.empty((s_hi - s_lo, dim))
        c_sent = np.empty((s_hi - s_lo, dim))
        c_vel = np.empty((s_hi - s_lo, dim))
        for u in range(s_hi - s_lo):
            j = order[s_lo + u]
            for a in range(dim):
                c_pos[u, a] = pos[j, a]
                c_sent[u, a] = sent_pos[j, a]
                c_vel[u, a] = sent_vel[j, a]
    for slot in range(first, last):
        i = order[slot]
        if not active[i]:
            continue
        for a in range(dim):
            own_pos[a] = pos[i, a] + own_err[i, a]
            own_vel[a] = vel[i, a] + own_rate[i, a]
        if links is None:  # the candidate_slots scan, its cells read in place
            x_lo, x_hi, y_lo, y_hi, z_lo, z_hi, u_x, u_y, u_z = block(pos[i], grid)
            k = 0
            for xr in range(x_lo, x_hi + 1):
                x = xr % dims[0]
                g_x = gap(u_x, xr) ** 2
                if g_x > cull:
                    continue
                for yr in range(y_lo, y_hi + 1):
                    y = yr % dims[1]
                    g_xy = g_x + gap(u_y, yr) ** 2
                    if g_xy > cull:
                        continue
                    for z in range(z_lo, z_hi + 1):
                        if dim == 3 and g_xy + gap(u_z, z) ** 2 > cull:
                            continue
                        c = (x * dims[1] + y) * nz + z
                        for t in range(start[c], start[c + 1]):
                            if t == slot:
                                continue
                            u = t - s_lo
                            r2 = 0.0
                            for a in range(dim):  # scalar loop: no row views here
                                r2 += wrap_delta(pos[i, a] - c_pos[u, a], a, period) ** 2
                            if r2 <= range2:
                                for a in range(dim):  # in a box: the image nearest the agent
                                    nb_pos[k, a] = own_pos[a] + wrap_delta(
                                        c_sent[u, a] - own_pos[a], a, period)  # fmt: skip
                                    nb_vel[k, a] = c_vel[u, a]
                                nb_age[k] = fresh_age
                                k += 1
            in_range += k
            heard += k
            views += k
            age += k * core.delay_steps
        else:
            if indexed:
                got = receive_indexed(core, links, link_state, st, sent_pos, sent_vel, i, grid,
                                      index, cand, refresh, own_pos, nb_pos, nb_vel, nb_age,
                                      work)  # fmt: skip
            else:
                c = candidates(pos[i], i, grid, cand)
                got = receive(core, links, link_state, st, sent_pos, sent_vel, i, cand, c,
                              refresh, own_pos, nb_pos, nb_vel, nb_age, work)  # fmt: skip
            in_range += got[0]
            heard += got[1]
            if got[4] > 0:  # table full: no command now, the refresh is redone
                need = max(need, got[4])
                continue
            k = got[2]
            views += k
            age += got[3]
        ctx[CTX_AGENT] = i
        command(ident, own_pos, own_vel, nb_pos[:k], nb_vel[:k], nb_age[:k], params[i], arena,
                mission if st.informed[i] else blind, ctx, out)  # fmt: skip
        for a in range(dim):
            if not np.isfinite(out[a]) and (bad < 0 or i < bad):
                bad = i
            cmd[i, a] = own_vel[a] + core.tau * out[a] if core.accel_output else out[a]
    return in_range, heard, views, age, need, bad


@kernel(nogil=True, inline="always")
def refresh_view(core, st, refresh):
    """What refresh ``refresh`` reads: the delayed broadcasts (N, D) in m and m/s, and a cell
    list of the true positions over the search range."""
    slot = refresh % st.hist_pos.shape[0]
    grid = build_grid(st.pos, st.active, core.search_range, 4 * st.pos.shape[0] + 64,
                      core.period)  # fmt: skip
    return st.hist_pos[slot], st.hist_vel[slot], grid


@kernel(inline="always")
def count_links(acc, in_range, heard, views, age_steps):
    acc[state.ACC_PAIRS_IN_RANGE] += in_range
    acc[state.ACC_LINKS_OK] += heard
    acc[state.ACC_REFRESHES] += 1
    acc[state.ACC_VIEW_SIZE] += views
    acc[state.ACC_VIEW_AGE_STEPS] += age_steps


@kernel
def integrate(core, active, pos, prev, vel, new, built, noise, s, noisy, move, land):
    """Stages 9 and 11 and the step's end, each part when asked, in one pass over the agents
    (every agent's part reads and writes only its own rows, so one pass gives the numbers
    of one pass per part). The arrays are the State's ``active``, ``pos``, ``prev_pos``,
    ``vel``, ``new_vel`` and ``built_pos`` (passed one by one: a call that passes the whole
    State costs ~0.3 us).

    ``noisy``: stage 9, new_vel += sqrt(2 sigma_out dt) xi (m/s) for every active agent,
    xi = noise[s] (N, D) standard normals. ``move``: stage 11, x <- x + v_old dt (m) for
    active agents, the old positions kept in prev_pos; in a periodic box of side L =
    ``core.period`` (> 0) x and y are wrapped into [-L/2, L/2). ``land``: vel <- new_vel,
    the step's velocities become the current ones. Returns, with ``move``, the largest
    squared distance (m^2) of a drone from where it was when the collision list was built
    (built_pos; NaN distances ignored), else 0.
    """
    gain, dt, period = core.outer_gain, core.dt, core.period
    n, dim = pos.shape
    far2 = 0.0
    for i in range(n):
        if noisy and active[i]:
            for a in range(dim):
                new[i, a] += gain * noise[s, i, a]
        if move:
            for a in range(dim):
                prev[i, a] = pos[i, a]
            if active[i]:
                for a in range(dim):
                    pos[i, a] += vel[i, a] * dt
                if period > 0.0:
                    for a in range(2):
                        pos[i, a] -= period * np.floor(pos[i, a] / period + 0.5)
            d2 = 0.0
            for a in range(dim):
                d2 += (pos[i, a] - built[i, a]) ** 2
            if d2 > far2:
                far2 = d2
        if land:
            for a in range(dim):
                vel[i, a] = new[i, a]
    return far2
