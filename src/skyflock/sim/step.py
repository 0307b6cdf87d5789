"""The step pipeline (DESIGN section 2) and the compiled loop over a chunk of steps.

One step, all agents from one snapshot (synchronous update):

1. refresh (every t_s): step the GPS error processes;
2. broadcast: store each agent's measured state for the refresh t_del later;
3. refresh (every t_s): medium access, links, neighbour table, view and controller ->
   held command (zero-order hold);
4. vehicle: inertia tau and a_max clamp towards the command, then outer noise;
5. position: x <- x + v_old dt;
6. collisions: pairs closer than r_coll, from a Verlet candidate list.
"""

from __future__ import annotations

import numpy as np
from numba import literally

from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import (
    build_grid,
    candidates,
    pairs_within,
    separation2,
    wrap_delta,
)
from skyflock.sim import state
from skyflock.sim.comms import DISK, SINR, new_link_state, receive, schedule_frame, scratch
from skyflock.sim.controllers.base import CTX_AGENT, CTX_KEY, CTX_REFRESH, CTX_SIZE
from skyflock.sim.controllers.dispatch import command
from skyflock.sim.energy import CRASH, deactivate, drain
from skyflock.sim.faults import actuate, estimate
from skyflock.sim.mission import track_target
from skyflock.sim.sensing import gps_step
from skyflock.sim.vehicle import vehicle_step
from skyflock.sim.wind import apply_wind


@kernel
def copy_into(dst, src):
    """dst[...] = src for two (N, D) arrays, as a plain loop (cheap to compile)."""
    n, dim = src.shape
    for i in range(n):
        for a in range(dim):
            dst[i, a] = src[i, a]


@kernel(inline="always")
def broadcast(m, st, slot):
    """Store true state + broadcast GPS error of every agent into history ``slot``."""
    n, dim = st.pos.shape
    for i in range(n):
        for a in range(dim):
            st.hist_pos[slot, i, a] = st.pos[i, a] + st.sent_err[i, a]
            st.hist_vel[slot, i, a] = st.vel[i, a] + st.sent_rate[i, a]


@kernel(nogil=True)
def refresh_agents(ident, m, st, sent_pos, sent_vel, grid, first, last, refresh, params, arena,
                   mission, cmd, links):  # fmt: skip
    """Views and commands of agents first..last-1.

    Returns (pairs in range, links heard, neighbours in the views, summed age of their data
    in steps, table capacity needed). A capacity > 0 means some receiver's neighbour table
    was full: those receivers kept their old table and command, and the caller must grow
    the table and redo the refresh (which is idempotent for the others).

    ``params`` is (N, P): one parameter row per agent (identical rows unless the controller
    gives agents roles, as implicit leaders do).

    Links are tested on the current true distance; the data used are the neighbours'
    broadcasts from t - t_del (or older ones held in the table), the agent's own state is
    current plus its own GPS error. Each agent's command depends only on its own view, so
    blocks can run in any order. ``ident`` (the controller id) is a compile-time literal:
    see ``controllers.dispatch``. ``links`` is None for disk links without weather loss:
    the link models are then pruned at compile time; else the ``comms.LinkState`` whose
    schedule this refresh's ``schedule_frame`` has filled.
    """
    ident = literally(ident)
    n, dim = st.pos.shape
    pos, vel, active, own_err, own_rate = st.pos, st.vel, st.active, st.own_err, st.own_rate
    cand = np.empty(n, np.int64)
    nb_pos = np.empty((n, dim))
    nb_vel = np.empty((n, dim))
    nb_age = np.empty(n)
    ctx = np.empty(CTX_SIZE, np.int64)
    ctx[CTX_REFRESH] = refresh
    ctx[CTX_KEY] = m.controller_key
    fresh_age = m.delay_steps * m.dt
    own_pos = np.empty(dim)
    own_vel = np.empty(dim)
    out = np.empty(dim)
    range2 = m.comm_range * m.comm_range
    blind = mission.copy()  # what an agent that does not know the target is given
    blind[0] = 0.0
    in_range = 0
    heard = 0
    views = 0
    age = 0
    need = 0
    period = m.period
    if links is not None:
        work = scratch(m, n)
    for i in range(first, last):
        if not active[i]:
            continue
        for a in range(dim):
            own_pos[a] = pos[i, a] + own_err[i, a]
            own_vel[a] = vel[i, a] + own_rate[i, a]
        c = candidates(pos[i], i, grid, cand)
        if links is None:
            k = 0
            for t in range(c):
                j = cand[t]
                r2 = 0.0
                for a in range(dim):  # scalar loop: no row views in the hottest loop
                    r2 += wrap_delta(pos[i, a] - pos[j, a], a, period) ** 2
                if r2 <= range2:
                    in_range += 1
                    for a in range(dim):  # in a box: the image nearest the agent
                        nb_pos[k, a] = own_pos[a] + wrap_delta(sent_pos[j, a] - own_pos[a], a,
                                                               period)  # fmt: skip
                        nb_vel[k, a] = sent_vel[j, a]
                    nb_age[k] = fresh_age
                    k += 1
            heard += k
            views += k
            age += k * m.delay_steps
        else:
            got = receive(m, links, st, sent_pos, sent_vel, i, cand, c, refresh, own_pos,
                          nb_pos, nb_vel, nb_age, work)  # fmt: skip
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
            cmd[i, a] = own_vel[a] + m.tau * out[a] if m.accel_output else out[a]
    return in_range, heard, views, age, need


@kernel(nogil=True, inline="always")
def refresh_view(m, st, refresh):
    """What refresh ``refresh`` reads: the delayed broadcasts and a cell list of true positions."""
    slot = refresh % st.hist_pos.shape[0]
    grid = build_grid(st.pos, st.active, m.search_range, 4 * st.pos.shape[0] + 64, m.period)
    return st.hist_pos[slot], st.hist_vel[slot], grid


@kernel(inline="always")
def count_links(acc, in_range, heard, views, age_steps):
    acc[state.ACC_PAIRS_IN_RANGE] += in_range
    acc[state.ACC_LINKS_OK] += heard
    acc[state.ACC_REFRESHES] += 1
    acc[state.ACC_VIEW_SIZE] += views
    acc[state.ACC_VIEW_AGE_STEPS] += age_steps


@kernel
def refresh_commands(ident, m, st, refresh, params, arena, mission, acc, links):
    """Recompute every active agent's held command (DESIGN section 2, steps 2-5), serially.

    With sinr links the medium access of the frame is decided first (a serial pre-pass).
    Returns False, counting nothing, when the neighbour table must grow first
    (``links.report[0]``: the capacity needed). ``run`` splits the same work over threads
    for large swarms (bit-identical result).
    """
    ident = literally(ident)
    sent_pos, sent_vel, grid = refresh_view(m, st, refresh)
    if links is not None and m.link == SINR:
        schedule_frame(m, st.pos, st.active, refresh, links)
    got = refresh_agents(ident, m, st, sent_pos, sent_vel, grid, 0, st.pos.shape[0], refresh,
                         params, arena, mission, st.command, links)  # fmt: skip
    if links is not None and got[4] > 0:
        links.report[0] = got[4]
        return False
    count_links(acc, got[0], got[1], got[2], got[3])
    return True


@kernel(nogil=True, inline="always")
def sense(m, st, k, gps_noise, used):
    """Stages 1-2 of step k: GPS errors (at a refresh) and the broadcast for t + t_del.

    ``gps_noise[used]`` feeds the GPS processes; returns the updated ``used``.
    """
    r_steps, d_steps = m.refresh_steps, m.delay_steps
    if k % r_steps == 0:
        gps_step(st.own_err, st.own_rate, gps_noise[used, 0], m.gps_h, m.gps_damping,
                 m.gps_spring, m.gps_gain)  # fmt: skip
        gps_step(st.sent_err, st.sent_rate, gps_noise[used, 1], m.gps_h, m.gps_damping,
                 m.gps_spring, m.gps_gain)  # fmt: skip
        used += 1
    if (k + d_steps) % r_steps == 0:
        broadcast(m, st, ((k + d_steps) // r_steps) % st.hist_pos.shape[0])
    return used


@kernel
def outer_noise(vel, active, xi, gain):
    """v += sqrt(2 sigma_out dt) xi for every active agent (xi: (N, D) standard normals)."""
    n, dim = vel.shape
    for i in range(n):
        if active[i]:
            for a in range(dim):
                vel[i, a] += gain * xi[i, a]


@kernel
def move_positions(pos, prev, vel, active, dt, period):
    """x <- x + v_old dt for active agents; keeps the old positions in ``prev``.

    In a periodic box of side ``period`` (> 0) x and y are wrapped into [-L/2, L/2).
    """
    n, dim = pos.shape
    for i in range(n):
        for a in range(dim):
            prev[i, a] = pos[i, a]
        if active[i]:
            for a in range(dim):
                pos[i, a] += vel[i, a] * dt
            if period > 0.0:
                for a in range(2):
                    pos[i, a] -= period * np.floor(pos[i, a] / period + 0.5)


@kernel(inline="always")
def collision_candidates(m, st):
    """Verlet list: pairs within r_coll + skin now (rebuilt when anyone moved skin/2)."""
    ii, jj, _ = pairs_within(st.pos, st.active, m.collision_distance + m.skin, m.period)
    copy_into(st.built_pos, st.pos)
    return ii, jj


@kernel(inline="always")
def needs_rebuild(m, st):
    half2 = (0.5 * m.skin) ** 2
    n, dim = st.pos.shape
    for i in range(n):
        d2 = 0.0
        for a in range(dim):
            d2 += (st.pos[i, a] - st.built_pos[i, a]) ** 2
        if d2 > half2:
            return True
    return False


@kernel(inline="always")
def count_collisions(m, st, ii, jj, acc, t_end):
    """Add colliding pairs (pair-steps) and new contacts (events) to ``acc``.

    In crash mode both drones of a colliding pair leave the flock at ``t_end`` (s).
    """
    rc2 = m.collision_distance**2
    for t in range(ii.shape[0]):
        i, j = ii[t], jj[t]
        if st.active[i] and st.active[j] and separation2(st.pos[i], st.pos[j], m.period) < rc2:
            acc[state.ACC_COLL_STEPS] += 1
            if separation2(st.prev_pos[i], st.prev_pos[j], m.period) >= rc2:
                acc[state.ACC_COLL_EVENTS] += 1
            if m.crash:
                deactivate(st, i, t_end, CRASH)
                deactivate(st, j, t_end, CRASH)


@kernel(inline="always")
def motion(m, st, noise, s, ii, jj, acc, k, wind, faults, estimating, power):
    """Stages 4-6 of step k: vehicle, faults, wind, outer noise, fault estimation,
    positions, battery, collisions. Returns the Verlet list.
    """
    t_end = (k + 1) * m.dt
    vehicle_step(st.vel, st.own_rate, st.command, st.active, m.dt, m.tau, m.a_max, m.v_max,
                 st.integ, m.k_i, st.new_vel)  # fmt: skip
    if faults is not None:  # None: pruned at compile time
        actuate(m, st, k * m.dt)
    if wind is not None:
        apply_wind(m, st, k * m.dt)
    if noise.shape[0] > 0:
        outer_noise(st.new_vel, st.active, noise[s], m.outer_gain)
    if estimating is not None:
        estimate(m, st, k)
    move_positions(st.pos, st.prev_pos, st.vel, st.active, m.dt, m.period)
    if power is not None:
        drain(m, st, t_end)
    copy_into(st.vel, st.new_vel)
    if needs_rebuild(m, st):
        ii, jj = collision_candidates(m, st)
    count_collisions(m, st, ii, jj, acc, t_end)
    return ii, jj


@kernel(nogil=True)
def advance(ident, m, st, k0, n_steps, params, arena, mission, path_t, path_x, noise, gps_noise,
            ii, jj, acc, used, first_sensed, wind, faults, estimating, power,
            links):  # fmt: skip
    """Run steps k0 .. k0 + n_steps - 1 in compiled code.

    wind, faults, estimating, power, links: None to leave that optional stage out (links:
    disk links without loss), anything else to run it (see ``stage_flags``; links is then
    the ``comms.LinkState``). A None argument prunes the stage at compile time, so a run
    compiles only the stages it uses.

    noise: (n_steps, N, D) standard normals (or (0, N, D) when sigma_out = 0);
    gps_noise: (R, 2, N, D) standard normals, one slice per refresh in the chunk (own and
    broadcast processes), of which ``used`` are already consumed. path_t (K,) s and path_x
    (K, D) m: the target's path (K = 0 without a target). ii, jj: the collision
    candidate list. With ``first_sensed``, stages 1-3 of step k0 were done by the caller
    (the threaded refresh of large swarms). Returns the (possibly rebuilt) candidate list.

    If a refresh finds the neighbour table full, the loop stops before that refresh's
    motion stage with ``links.report`` = (capacity needed, chunk step s, GPS draws used):
    the caller grows the table, redoes the refresh and resumes at step k0 + s with
    ``first_sensed``.
    """
    ident = literally(ident)  # one compiled loop per controller (controllers.dispatch)
    for s in range(n_steps):
        k = k0 + s
        if s > 0 or not first_sensed:
            used = sense(m, st, k, gps_noise, used)
            if k % m.refresh_steps == 0:
                if path_t.shape[0] > 1:
                    track_target(mission, path_t, path_x, k * m.dt)
                done = refresh_commands(ident, m, st, k // m.refresh_steps, params, arena,
                                        mission, acc, links)  # fmt: skip
                if links is not None and not done:  # stop: the table grows (see run)
                    links.report[1] = s
                    links.report[2] = used
                    return ii, jj
        ii, jj = motion(m, st, noise, s, ii, jj, acc, k, wind, faults, estimating, power)
    return ii, jj


def stage_flags(m, n: int = 0) -> tuple:
    """(wind, faults, estimating, power, links) for ``advance`` with N = ``n`` agents.

    The first four are True to run the stage, else None; links is None for disk links
    without loss, else a fresh ``comms.LinkState`` (which needs ``n``).
    """
    lossy = m.link != DISK or m.extra_loss > 0.0
    if lossy and n < 1:
        raise ValueError("lossy links keep a link state: give the number of agents")
    flags = tuple(True if on else None for on in (m.wind_on, m.faults_on, m.estimator != 0,
                                                  m.power_on))  # fmt: skip
    return (*flags, new_link_state(m, n) if lossy else None)
