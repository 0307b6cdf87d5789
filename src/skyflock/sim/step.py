"""The step pipeline (DESIGN section 2) and the compiled loop over a chunk of steps.

One step, all agents from one snapshot (synchronous update):

1. refresh (every t_s): step the GPS error processes;
2. broadcast: store each agent's measured state for the refresh t_del later;
3. refresh (every t_s): links, view and controller -> held command (zero-order hold);
4. vehicle: inertia tau and a_max clamp towards the command, then outer noise;
5. position: x <- x + v_old dt;
6. collisions: pairs closer than r_coll, from a Verlet candidate list.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from skyflock.sim import state as S
from skyflock.sim.comms import link_ok
from skyflock.sim.controllers.dispatch import command
from skyflock.sim.neighbors import build_grid, candidates, distance, pairs_within
from skyflock.sim.sensing import gps_step
from skyflock.sim.vehicle import vehicle_update


@njit(cache=True)
def broadcast(m, st, slot):
    """Store true state + broadcast GPS error of every agent into history ``slot``."""
    st.hist_pos[slot] = st.pos + st.sent_err
    st.hist_vel[slot] = st.vel + st.sent_rate


@njit(cache=True, parallel=True)
def refresh_commands(m, st, refresh, params, arena, mission, acc, n_threads):
    """Recompute every active agent's command from its view (DESIGN section 2, steps 2-5).

    Links are tested on the current true distance; the data used are the neighbours'
    broadcasts from t - t_del. Agents are split in blocks over threads; each agent's
    result depends only on its own view, so the output is independent of threading.
    """
    n, dim = st.pos.shape
    slot = refresh % st.hist_pos.shape[0]
    sent_pos = st.hist_pos[slot]
    sent_vel = st.hist_vel[slot]
    grid = build_grid(st.pos, st.active, m.comm_range, 4 * n + 64)
    n_blocks = max(1, min(4 * n_threads, n // 32))
    # plain locals: numba's parallel loops do not write through NamedTuple fields
    pos, vel, active, cmd = st.pos, st.vel, st.active, st.command
    own_err, own_rate = st.own_err, st.own_rate
    in_range = np.zeros(n_blocks, np.int64)
    heard = np.zeros(n_blocks, np.int64)
    for b in prange(n_blocks):
        cand = np.empty(n, np.int64)
        nb_pos = np.empty((n, dim))
        nb_vel = np.empty((n, dim))
        own_pos = np.empty(dim)
        own_vel = np.empty(dim)
        out = np.empty(dim)
        for i in range(b * n // n_blocks, (b + 1) * n // n_blocks):
            if not active[i]:
                continue
            c = candidates(pos[i], i, grid, cand)
            k = 0
            for t in range(c):
                j = cand[t]
                r = distance(pos[i], pos[j])
                if r <= m.comm_range:
                    in_range[b] += 1
                    if link_ok(m.link, r, m.comm_range, m.loss_p, m.loss_range, m.link_key,
                               refresh, i, j):  # fmt: skip
                        nb_pos[k] = sent_pos[j]
                        nb_vel[k] = sent_vel[j]
                        k += 1
            heard[b] += k
            for a in range(dim):
                own_pos[a] = pos[i, a] + own_err[i, a]
                own_vel[a] = vel[i, a] + own_rate[i, a]
            command(m.controller, own_pos, own_vel, nb_pos[:k], nb_vel[:k], params, arena,
                    mission, out)  # fmt: skip
            for a in range(dim):
                cmd[i, a] = own_vel[a] + m.tau * out[a] if m.accel_output else out[a]
    acc[S.ACC_PAIRS_IN_RANGE] += in_range.sum()
    acc[S.ACC_LINKS_OK] += heard.sum()
    acc[S.ACC_REFRESHES] += 1


@njit(cache=True)
def move(m, st, noise, s):
    """Vehicle update, outer noise and position update of every active agent.

    ``noise[s]``: (N, D) standard normals; ``noise`` is empty when sigma_out = 0.
    """
    n, dim = st.pos.shape
    v_meas = np.empty(dim)
    v_new = np.empty(dim)
    use_noise = noise.shape[0] > 0
    for i in range(n):
        for a in range(dim):
            st.prev_pos[i, a] = st.pos[i, a]
        if not st.active[i]:
            continue
        for a in range(dim):
            v_meas[a] = st.vel[i, a] + st.own_rate[i, a]
        vehicle_update(st.vel[i], v_meas, st.command[i], m.dt, m.tau, m.a_max, m.v_max, v_new)
        for a in range(dim):
            st.pos[i, a] += st.vel[i, a] * m.dt
            st.vel[i, a] = v_new[a] + (m.outer_gain * noise[s, i, a] if use_noise else 0.0)


@njit(cache=True)
def collision_candidates(m, st):
    """Verlet list: pairs within r_coll + skin now (rebuilt when anyone moved skin/2)."""
    ii, jj, _ = pairs_within(st.pos, st.active, m.collision_distance + m.skin)
    st.built_pos[:] = st.pos
    return ii, jj


@njit(cache=True)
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


@njit(cache=True)
def count_collisions(m, st, ii, jj, acc):
    """Add colliding pairs (pair-steps) and new contacts (events) to ``acc``."""
    rc = m.collision_distance
    for t in range(ii.shape[0]):
        i, j = ii[t], jj[t]
        if st.active[i] and st.active[j] and distance(st.pos[i], st.pos[j]) < rc:
            acc[S.ACC_COLL_STEPS] += 1
            if distance(st.prev_pos[i], st.prev_pos[j]) >= rc:
                acc[S.ACC_COLL_EVENTS] += 1


@njit(cache=True)
def advance(m, st, k0, n_steps, params, arena, mission, noise, gps_noise, ii, jj, acc, n_threads):
    """Run steps k0 .. k0 + n_steps - 1 in compiled code.

    noise: (n_steps, N, D) standard normals (or (0, N, D) when sigma_out = 0);
    gps_noise: (R, 2, N, D) standard normals, one slice per refresh in the chunk
    (own and broadcast processes). ii, jj: the current collision candidate list.
    Returns the (possibly rebuilt) candidate list.
    """
    r_steps, d_steps = m.refresh_steps, m.delay_steps
    slots = st.hist_pos.shape[0]
    used = 0
    for s in range(n_steps):
        k = k0 + s
        is_refresh = k % r_steps == 0
        if is_refresh:
            gps_step(st.own_err, st.own_rate, gps_noise[used, 0], m.gps_h, m.gps_damping,
                     m.gps_spring, m.gps_gain)  # fmt: skip
            gps_step(st.sent_err, st.sent_rate, gps_noise[used, 1], m.gps_h, m.gps_damping,
                     m.gps_spring, m.gps_gain)  # fmt: skip
            used += 1
        if (k + d_steps) % r_steps == 0:
            broadcast(m, st, ((k + d_steps) // r_steps) % slots)
        if is_refresh:
            refresh_commands(m, st, k // r_steps, params, arena, mission, acc, n_threads)
        move(m, st, noise, s)
        if needs_rebuild(m, st):
            ii, jj = collision_candidates(m, st)
        count_collisions(m, st, ii, jj, acc)
    return ii, jj
