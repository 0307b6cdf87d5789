"""Order parameters of Vásárhelyi et al. 2018 (Sci. Robot. 3:eaat3536, Materials and
Methods) as pure functions of a trajectory, each returning a DataArray over ``time``.

Only active agents count. Where the paper leaves a normalisation open, the choice is
stated in the docstring and in docs/model.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from skyflock.geometry.jit import kernel

if TYPE_CHECKING:
    import xarray as xr

    from skyflock.record import Trajectory


@kernel(nogil=True)
def heading_sums(vel, active):
    """One pass over the velocities (T, N, D) in m/s and active flags (T, N).

    Returns, per record: active agents (T,), active agents that move (T,, |v| > 0), the sum
    of their speeds (T,) in m/s and the sum of their unit velocities (T, D). Sums run in
    agent order, which is numpy's order for the unit vectors (a strided axis), so
    ``phi_corr`` and ``vicsek_order`` are the numbers of a numpy version to the last bit;
    the speed sum differs from numpy's pairwise sum by rounding only (~1e-16 relative).
    """
    n_t, n, dim = vel.shape
    count = np.zeros(n_t, np.int64)
    moving = np.zeros(n_t, np.int64)
    speed = np.zeros(n_t)
    unit = np.zeros((n_t, dim))
    for t in range(n_t):
        for i in range(n):
            if not active[t, i]:
                continue
            count[t] += 1
            norm = 0.0
            for a in range(dim):
                norm += vel[t, i, a] * vel[t, i, a]
            norm = np.sqrt(norm)
            speed[t] += norm
            if norm > 0.0:
                moving[t] += 1
                for a in range(dim):
                    unit[t, a] += vel[t, i, a] / norm
    return count, moving, speed, unit


def _headings(traj: Trajectory):
    return heading_sums(np.ascontiguousarray(traj.vel.values),
                        np.ascontiguousarray(traj.active.values))  # fmt: skip


def _active_count(traj: Trajectory) -> np.ndarray:
    return traj.active.values.sum(axis=1)


def _over_time(traj: Trajectory, values: np.ndarray, **attrs) -> xr.DataArray:
    import xarray as xr

    return xr.DataArray(values, coords={"time": traj.time}, attrs=attrs)


def mean_speed(count: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """phi_vel (T,) in m/s from ``heading_sums``' active counts and summed speeds."""
    with np.errstate(invalid="ignore"):
        return speed / count


def vicsek_of(count: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """v_a (T,) from the active counts and the summed unit velocities (T, D)."""
    with np.errstate(invalid="ignore"):
        return np.sqrt((unit**2).sum(axis=-1)) / count


def corr_of(moving: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """phi_corr (T,) from the counts of moving agents and the summed unit velocities."""
    s2 = (unit**2).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(moving > 1, (s2 - moving) / (moving * (moving - 1)), np.nan)


def phi_vel(traj: Trajectory) -> xr.DataArray:
    """Mean speed of the active agents, in m/s."""
    count, _, speed, _ = _headings(traj)
    return _over_time(traj, mean_speed(count, speed), units="m/s")


def vicsek_order(traj: Trajectory) -> xr.DataArray:
    """Vicsek et al. 1995 order parameter v_a = |sum_i v_i / |v_i|| / N over active agents.

    1 for a perfectly aligned flock, about sqrt(pi / (4 N)) for independent uniform
    headings in 2-D (dimensionless). Agents without a heading count in N.
    """
    count, _, _, unit = _headings(traj)
    return _over_time(traj, vicsek_of(count, unit))


def phi_corr(traj: Trajectory) -> xr.DataArray:
    """Global velocity correlation: mean of v_i.v_j/(|v_i||v_j|) over ordered pairs i != j.

    Computed in O(N) as (|sum_i u_i|^2 - N) / (N (N - 1)) with u_i the unit velocities;
    N counts the active agents that move (a zero velocity has no direction).
    """
    _, n, _, unit = _headings(traj)
    return _over_time(traj, corr_of(n, unit))


SHAPES = {"square": 1, "circle": 2}  # arena shapes with an outside (0: none, periodic)


@kernel(nogil=True)
def outside_sums(pos, active, shape, half):
    """Sum (T,) in m over the active agents of the horizontal distance outside the arena:
    shape 1 (square of half side ``half``): |(max(|x| - half, 0), max(|y| - half, 0))|,
    the distance to the square, corners included; shape 2 (circle of radius ``half``):
    max(rho - half, 0); any other shape: 0."""
    n_t, n, _ = pos.shape
    out = np.zeros(n_t)
    if shape != 1 and shape != 2:
        return out
    for t in range(n_t):
        for i in range(n):
            if not active[t, i]:
                continue
            x, y = pos[t, i, 0], pos[t, i, 1]
            if shape == 1:
                ex, ey = max(abs(x) - half, 0.0), max(abs(y) - half, 0.0)
                out[t] += np.sqrt(ex * ex + ey * ey)
            else:
                out[t] += max(np.sqrt(x * x + y * y) - half, 0.0)
    return out


def wall_of(total: np.ndarray, count: np.ndarray) -> np.ndarray:
    """phi_wall (T,) in m from ``outside_sums`` and the active counts."""
    with np.errstate(invalid="ignore"):
        return total / count


def phi_wall(traj: Trajectory) -> xr.DataArray:
    """Mean distance of the active agents outside the arena, in m (0 without an arena)."""
    from skyflock.record import scenario_of

    arena = scenario_of(traj).arena
    total = outside_sums(np.ascontiguousarray(traj.pos.values),
                         np.ascontiguousarray(traj.active.values),
                         SHAPES.get(arena.shape, 0), 0.5 * arena.size)  # fmt: skip
    return _over_time(traj, wall_of(total, _active_count(traj)), units="m")


def clearance_of(sc, pos: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Smallest distance (T,) in m of an active agent to an obstacle surface, of records
    pos (T, N, D), active (T, N); NaN without obstacles."""
    from skyflock.sim.init import obstacle_clearance as clearance

    val = np.full(pos.shape[0], np.nan)
    if sc.arena.obstacles:
        gap = clearance(sc, pos).min(axis=-1)
        val = np.where(active, gap, np.inf).min(axis=1)
    return val


def obstacle_clearance(traj: Trajectory) -> xr.DataArray:
    """Smallest distance (m) of an active agent to an obstacle surface at each record.

    Negative when some agent is inside an obstacle; NaN without obstacles.
    """
    from skyflock.record import scenario_of

    val = clearance_of(scenario_of(traj), traj.pos.values, traj.active.values)
    return _over_time(traj, val, units="m")


def coll_ratio(collision_steps: np.ndarray, count: np.ndarray, steps: int,
               first: int = 0) -> np.ndarray:  # fmt: skip
    """phi_coll (T,) of records first.. from their colliding pair-steps and active counts,
    ``steps`` steps per record interval; 0 at record 0 (no interval ends there)."""
    n = count.astype(float)
    val = collision_steps / (steps * np.maximum(n * (n - 1) / 2, 1.0))
    if first == 0 and val.size:
        val[0] = 0.0
    return val


def phi_coll(traj: Trajectory) -> xr.DataArray:
    """Collision ratio: colliding pairs per step over all pairs N(N-1)/2, averaged over
    the steps of each record interval (every step counts, not only the snapshots).

    N is the active count at the record; when fewer than two drones are left (all landed, or
    the last pair crashed) the pair count is taken as 1, so the ratio stays finite.
    """
    val = coll_ratio(traj.collision_steps.values, _active_count(traj),
                     traj.attrs["steps_per_record"])  # fmt: skip
    return _over_time(traj, val)
