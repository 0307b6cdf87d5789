"""Collisions: pairs of drones closer than r_coll (DESIGN section 2, step 11).

A pair of active drones is in contact while their distance (the nearest image in a periodic
box) is below ``vehicle.collision_distance``. Every step counts the pairs in contact
(pair-steps) and the contacts that began in this step (events). In crash mode both drones of
a pair in contact leave the flock at the end of the step.

The pairs are tested from a Verlet candidate list: the pairs within r_coll + skin when the
list was built, rebuilt as soon as some drone has moved more than skin / 2 relative to the
mean motion of the swarm (``needs_rebuild``), so no pair within r_coll is ever missed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import pairs_within, separation2
from skyflock.sim import state
from skyflock.sim.energy import CRASH, deactivate
from skyflock.sim.state import Var

STATE = (Var("built_pos", ("N", "D"), np.float64, "pos", "m, positions when the collision list "
             "was built"),)  # fmt: skip


class Collisions(NamedTuple):
    """Parameters of the collision stage, SI units."""

    dt: float  # s, integration step
    distance: float  # m, r_coll
    skin: float  # m, Verlet skin of the candidate list
    crash: bool  # colliding drones leave the flock
    period: float  # m, side of the periodic box (arena shape "periodic"), 0 otherwise


def params(sc: Scenario) -> Collisions:
    """The :class:`Collisions` of a scenario."""
    v = sc.vehicle
    return Collisions(
        dt=sc.run.dt,
        distance=v.collision_distance,
        skin=2.0 * v.collision_distance,
        crash=v.collisions == "crash",
        period=sc.arena.period,
    )


@kernel
def collision_candidates(p, st):
    """The Verlet list (ii, jj) of active pairs within r_coll + skin now; st.built_pos (N, D)
    keeps the positions it was built at. Not inlined: inlined in ``loop.motion`` (numba
    0.68) its write to st.built_pos was lost, so the list was rebuilt at every step."""
    ii, jj, _ = pairs_within(st.pos, st.active, p.distance + p.skin, p.period)
    n, dim = st.pos.shape
    for i in range(n):
        for a in range(dim):
            st.built_pos[i, a] = st.pos[i, a]
    return ii, jj


@kernel(inline="always")
def needs_rebuild(p, st, far2):
    """True when two active drones may have come closer by more than the skin since the
    list was built; far2 (m^2): the largest squared distance of a drone from st.built_pos
    (``step.integrate`` gives it with the positions).

    Some drone has moved more than skin / 2, and some drone's displacement d_i differs from
    the mean displacement c of the active drones by more than skin / 2: a pair's distance
    changes by at most |d_i - d_j| <= |d_i - c| + |d_j - c|, so no pair within r_coll is
    missed, and a flock that moves as a whole keeps its list. (A drone wrapped around a
    periodic box has a large d_i: the list is rebuilt.)
    """
    half2 = (0.5 * p.skin) ** 2
    if not far2 > half2:
        return False
    n, dim = st.pos.shape
    mean = np.zeros(dim)
    count = 0
    for i in range(n):
        if st.active[i]:
            count += 1
            for a in range(dim):
                mean[a] += st.pos[i, a] - st.built_pos[i, a]
    for a in range(dim):
        mean[a] /= max(count, 1)
    for i in range(n):
        if st.active[i]:
            d2 = 0.0
            for a in range(dim):
                d2 += (st.pos[i, a] - st.built_pos[i, a] - mean[a]) ** 2
            if d2 > half2:
                return True
    return False


@kernel(inline="always")
def count_collisions(p, st, ii, jj, acc, t_end):
    """Add colliding pairs (pair-steps) and new contacts (events) to ``acc``.

    In crash mode every drone in contact with another active drone leaves the flock at
    ``t_end`` (s), after all pairs were tested: a drone touching two others takes both out
    whatever the order of the list (three in contact: three crash).
    """
    rc2 = p.distance**2
    hit = np.zeros(0, np.bool_)  # allocated at the first contact in crash mode
    for t in range(ii.shape[0]):
        i, j = ii[t], jj[t]
        if st.active[i] and st.active[j] and separation2(st.pos[i], st.pos[j], p.period) < rc2:
            acc[state.ACC_COLL_STEPS] += 1
            if separation2(st.prev_pos[i], st.prev_pos[j], p.period) >= rc2:
                acc[state.ACC_COLL_EVENTS] += 1
            if p.crash:
                if hit.shape[0] == 0:
                    hit = np.zeros(st.active.shape[0], np.bool_)
                hit[i] = True
                hit[j] = True
    for i in range(hit.shape[0]):
        if hit[i]:
            deactivate(st, i, t_end, CRASH)


@kernel(inline="always")
def collide(p, st, k, ii, jj, acc, far2):
    """Stage of step k, after the positions moved: count the contacts (and crash the drones
    in crash mode) into ``acc``; returns the candidate list (ii, jj), rebuilt if needed
    (far2: see ``needs_rebuild``)."""
    if needs_rebuild(p, st, far2):
        ii, jj = collision_candidates(p, st)
    count_collisions(p, st, ii, jj, acc, (k + 1) * p.dt)
    return ii, jj
