"""Mission metrics: time to target, centroid distance to the target, path length."""

from __future__ import annotations

import numpy as np
import xarray as xr

from skyflock.record import Trajectory, scenario_of


def target_positions(traj: Trajectory) -> np.ndarray:
    """(T, D) target position at each record, in m (static or moving)."""
    if "target" in traj:
        return traj["target"].values
    sc = scenario_of(traj)
    if sc.mission.kind != "target":
        raise ValueError("the run has no target (mission.kind is 'none')")
    return np.broadcast_to(np.asarray(sc.mission.target, float), (traj.sizes["time"],
                                                                  traj.sizes["axis"]))  # fmt: skip


def centroid_distance(traj: Trajectory) -> xr.DataArray:
    """Distance (m) from the centroid of the active agents (the paper's Eq. 6) to the target;
    NaN at records with no active agent (no flock, no centre)."""
    act = traj.active.values[..., None]
    count = act.sum(axis=1)
    centroid = (traj.pos.values * act).sum(axis=1) / np.maximum(count, 1)
    dist = np.linalg.norm(centroid - target_positions(traj), axis=-1)
    dist[count[:, 0] == 0] = np.nan
    return xr.DataArray(dist, coords={"time": traj.time}, attrs={"units": "m"})


def time_to_target(traj: Trajectory, fraction: float = 0.9, radius: float | None = None):
    """First record time (s) at which at least ``fraction`` of the active agents are within
    ``radius`` (default: mission.radius + mission.slowdown) of the target; None if never.

    Resolution is the record interval. For a moving target, the distance is to where the
    target is at that record.
    """
    sc = scenario_of(traj)
    target = target_positions(traj)[:, None, :]
    radius = sc.mission.radius + sc.mission.slowdown if radius is None else radius
    near = np.linalg.norm(traj.pos.values - target, axis=-1) <= radius
    act = traj.active.values
    share = (near & act).sum(axis=1) / np.maximum(act.sum(axis=1), 1)
    hits = np.flatnonzero(share >= fraction)
    return float(traj.time.values[hits[0]]) if hits.size else None


def centroid_arrival(traj: Trajectory, radius: float | None = None):
    """First record time (s) at which the centroid of the active agents (Eq. 6) is within
    ``radius`` (default: mission.radius + mission.slowdown) of the target; None if never.

    The paper's "time to reach the target point" (Fig. 2) read for the swarm as a whole; it
    does not depend on how many drones fit inside the target area.
    """
    sc = scenario_of(traj)
    radius = sc.mission.radius + sc.mission.slowdown if radius is None else radius
    hits = np.flatnonzero(centroid_distance(traj).values <= radius)
    return float(traj.time.values[hits[0]]) if hits.size else None


def tracking_error(traj: Trajectory, radius: float | None = None) -> tuple[float, float]:
    """(mean centroid-to-target distance in m, share of records with the centroid farther
    than ``radius`` from the target) over the records of ``traj`` (the summary passes its
    steady window), counting only records with an active agent; NaN, NaN if there is none.

    The "path measurement and error rate" of Su, Wang and Lin 2009 as the paper uses it
    (Fig. 4), read as the tracking error of the flock's centre and how often the flock is
    off its target (docs/model.md, mission metrics).
    """
    sc = scenario_of(traj)
    radius = sc.mission.radius + sc.mission.slowdown if radius is None else radius
    dist = centroid_distance(traj).values
    dist = dist[np.isfinite(dist)]
    if dist.size == 0:
        return float("nan"), float("nan")
    return float(dist.mean()), float((dist > radius).mean())


def target_path_length(traj: Trajectory) -> float:
    """Length (m) of the recorded target path (0 for a static target)."""
    return float(np.linalg.norm(np.diff(target_positions(traj), axis=0), axis=-1).sum())


def path_length(traj: Trajectory) -> xr.DataArray:
    """Length (m) of each agent's recorded path: the sum of straight segments between records.

    A lower bound of the true path (exact for straight flight between records). In a
    periodic arena each segment is the minimum-image displacement.
    """
    delta = np.diff(traj.pos.values, axis=0)
    period = scenario_of(traj).arena.period
    if period > 0:
        delta[..., :2] -= period * np.round(delta[..., :2] / period)
    steps = np.linalg.norm(delta, axis=-1)
    return xr.DataArray(steps.sum(axis=0), coords={"agent": traj.agent}, attrs={"units": "m"})
