"""Order parameters of Vásárhelyi et al. 2018 (Sci. Robot. 3:eaat3536, Materials and
Methods) as pure functions of a trajectory, each returning a DataArray over ``time``.

Only active agents count. Where the paper leaves a normalisation open, the choice is
stated in the docstring and in docs/model.md.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from skyflock.metrics.graph import unit_vectors
from skyflock.record import Trajectory, scenario_of


def _active_count(traj: Trajectory) -> np.ndarray:
    return traj.active.values.sum(axis=1)


def phi_vel(traj: Trajectory) -> xr.DataArray:
    """Mean speed of the active agents, in m/s."""
    speed = np.linalg.norm(traj.vel.values, axis=-1)
    act = traj.active.values
    with np.errstate(invalid="ignore"):
        val = (speed * act).sum(axis=1) / _active_count(traj)
    return xr.DataArray(val, coords={"time": traj.time}, attrs={"units": "m/s"})


def vicsek_order(traj: Trajectory) -> xr.DataArray:
    """Vicsek et al. 1995 order parameter v_a = |sum_i v_i / |v_i|| / N over active agents.

    1 for a perfectly aligned flock, about sqrt(pi / (4 N)) for independent uniform
    headings in 2-D (dimensionless). Agents without a heading count in N.
    """
    u = unit_vectors(traj.vel.values) * traj.active.values[..., None]
    with np.errstate(invalid="ignore"):
        val = np.linalg.norm(u.sum(axis=1), axis=-1) / _active_count(traj)
    return xr.DataArray(val, coords={"time": traj.time})


def phi_corr(traj: Trajectory) -> xr.DataArray:
    """Global velocity correlation: mean of v_i.v_j/(|v_i||v_j|) over ordered pairs i != j.

    Computed in O(N) as (|sum_i u_i|^2 - N) / (N (N - 1)) with u_i the unit velocities;
    N counts the active agents that move (a zero velocity has no direction).
    """
    u = unit_vectors(traj.vel.values) * traj.active.values[..., None]
    n = (np.abs(u).sum(axis=-1) > 0).sum(axis=1)  # agents with a heading (|v| > 0)
    s2 = (u.sum(axis=1) ** 2).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        val = np.where(n > 1, (s2 - n) / (n * (n - 1)), np.nan)
    return xr.DataArray(val, coords={"time": traj.time})


def outside_distance(pos: np.ndarray, shape: str, size: float) -> np.ndarray:
    """Horizontal distance (m) of each position (..., D) outside the arena (0 inside)."""
    half = 0.5 * size
    if shape == "square":
        excess = np.clip(np.abs(pos[..., :2]) - half, 0.0, None)
        return np.linalg.norm(excess, axis=-1)
    if shape == "circle":
        return np.clip(np.linalg.norm(pos[..., :2], axis=-1) - half, 0.0, None)
    return np.zeros(pos.shape[:-1])


def phi_wall(traj: Trajectory) -> xr.DataArray:
    """Mean distance of the active agents outside the arena, in m (0 without an arena)."""
    arena = scenario_of(traj).arena
    out = outside_distance(traj.pos.values, arena.shape, arena.size) * traj.active.values
    with np.errstate(invalid="ignore"):
        val = out.sum(axis=1) / _active_count(traj)
    return xr.DataArray(val, coords={"time": traj.time}, attrs={"units": "m"})


def obstacle_clearance(traj: Trajectory) -> xr.DataArray:
    """Smallest distance (m) of an active agent to an obstacle surface at each record.

    Negative when some agent is inside an obstacle; NaN without obstacles.
    """
    from skyflock.sim.init import obstacle_clearance as clearance

    sc = scenario_of(traj)
    val = np.full(traj.sizes["time"], np.nan)
    if sc.arena.obstacles:
        gap = clearance(sc, traj.pos.values).min(axis=-1)
        val = np.where(traj.active.values, gap, np.inf).min(axis=1)
    return xr.DataArray(val, coords={"time": traj.time}, attrs={"units": "m"})


def phi_coll(traj: Trajectory) -> xr.DataArray:
    """Collision ratio: colliding pairs per step over all pairs N(N-1)/2, averaged over
    the steps of each record interval (every step counts, not only the snapshots).

    N is the active count at the record; when fewer than two drones are left (all landed, or
    the last pair crashed) the pair count is taken as 1, so the ratio stays finite.
    """
    n = _active_count(traj).astype(float)
    steps = traj.attrs["steps_per_record"]
    val = traj.collision_steps.values / (steps * np.maximum(n * (n - 1) / 2, 1.0))
    val[0] = 0.0
    return xr.DataArray(val, coords={"time": traj.time})
