"""Mission metrics: time to target, centroid distance to the target, path length.

Each is a function of a trajectory built on an array function of the records (``*_of``),
which ``metrics.summary.RunMetrics`` also feeds record by record.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr

    from skyflock.config import Scenario
    from skyflock.record import Trajectory


def targets_of(sc: Scenario, records: int, recorded: np.ndarray | None = None) -> np.ndarray:
    """(T, D) target position at each of ``records`` records, in m: the ``recorded`` ones
    (a moving target), else the static mission target."""
    if recorded is not None:
        return recorded
    if sc.mission.kind != "target":
        raise ValueError("the run has no target (mission.kind is 'none')")
    return np.broadcast_to(np.asarray(sc.mission.target, float), (records, sc.run.dims))


def target_positions(traj: Trajectory) -> np.ndarray:
    """(T, D) target position at each record, in m (static or moving)."""
    from skyflock.record import scenario_of

    recorded = traj["target"].values if "target" in traj else None
    return targets_of(scenario_of(traj), traj.sizes["time"], recorded)


def arrival_radius(sc: Scenario, radius: float | None = None) -> float:
    """The distance (m) from the target that counts as arrived: mission.radius +
    mission.slowdown unless ``radius`` is given."""
    return sc.mission.radius + sc.mission.slowdown if radius is None else radius


def centroid_distance_of(pos: np.ndarray, active: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Distance (T,) in m from the centroid of the active agents of records pos (T, N, D),
    active (T, N) to the target (T, D); NaN where no agent is active."""
    act = active[..., None]
    count = act.sum(axis=1)
    centroid = (pos * act).sum(axis=1) / np.maximum(count, 1)
    dist = np.linalg.norm(centroid - target, axis=-1)
    dist[count[:, 0] == 0] = np.nan
    return dist


def near_share_of(pos: np.ndarray, active: np.ndarray, target: np.ndarray,
                  radius: float) -> np.ndarray:  # fmt: skip
    """Share (T,) of the active agents of records (T, N, D) within ``radius`` (m) of the
    target (T, D) (0 where none is active)."""
    near = np.linalg.norm(pos - target[:, None, :], axis=-1) <= radius
    return (near & active).sum(axis=1) / np.maximum(active.sum(axis=1), 1)


def first_time(times: np.ndarray, hits: np.ndarray) -> float | None:
    """The first of ``times`` (s) where ``hits`` is True; None if never."""
    found = np.flatnonzero(hits)
    return float(times[found[0]]) if found.size else None


def path_steps(pos: np.ndarray, period: float) -> np.ndarray:
    """Length (T - 1, N) in m of each agent's straight step between consecutive records of
    pos (T, N, D); minimum-image in a periodic box of side ``period`` (m, 0: none)."""
    delta = np.diff(pos, axis=0)
    if period > 0:
        delta[..., :2] -= period * np.round(delta[..., :2] / period)
    return np.linalg.norm(delta, axis=-1)


def errors_of(dist: np.ndarray, radius: float) -> tuple[float, float]:
    """(mean, share farther than ``radius``) of the finite centroid distances ``dist`` (m);
    NaN, NaN if there is none."""
    dist = dist[np.isfinite(dist)]
    if dist.size == 0:
        return float("nan"), float("nan")
    return float(dist.mean()), float((dist > radius).mean())


def centroid_distance(traj: Trajectory) -> xr.DataArray:
    """Distance (m) from the centroid of the active agents (the paper's Eq. 6) to the target;
    NaN at records with no active agent (no flock, no centre)."""
    import xarray as xr

    dist = centroid_distance_of(traj.pos.values, traj.active.values, target_positions(traj))
    return xr.DataArray(dist, coords={"time": traj.time}, attrs={"units": "m"})


def time_to_target(traj: Trajectory, fraction: float = 0.9, radius: float | None = None):
    """First record time (s) at which at least ``fraction`` of the active agents are within
    ``radius`` (default: mission.radius + mission.slowdown) of the target; None if never.

    Resolution is the record interval. For a moving target, the distance is to where the
    target is at that record.
    """
    from skyflock.record import scenario_of

    radius = arrival_radius(scenario_of(traj), radius)
    share = near_share_of(traj.pos.values, traj.active.values, target_positions(traj), radius)
    return first_time(traj.time.values, share >= fraction)


def centroid_arrival(traj: Trajectory, radius: float | None = None):
    """First record time (s) at which the centroid of the active agents (Eq. 6) is within
    ``radius`` (default: mission.radius + mission.slowdown) of the target; None if never.

    The paper's "time to reach the target point" (Fig. 2) read for the swarm as a whole; it
    does not depend on how many drones fit inside the target area.
    """
    from skyflock.record import scenario_of

    radius = arrival_radius(scenario_of(traj), radius)
    return first_time(traj.time.values, centroid_distance(traj).values <= radius)


def tracking_error(traj: Trajectory, radius: float | None = None) -> tuple[float, float]:
    """(mean centroid-to-target distance in m, share of records with the centroid farther
    than ``radius`` from the target) over the records of ``traj`` (the summary passes its
    steady window), counting only records with an active agent; NaN, NaN if there is none.

    The "path measurement and error rate" of Su, Wang and Lin 2009 as the paper uses it
    (Fig. 4), read as the tracking error of the flock's centre and how often the flock is
    off its target (docs/model.md, mission metrics).
    """
    from skyflock.record import scenario_of

    radius = arrival_radius(scenario_of(traj), radius)
    return errors_of(centroid_distance(traj).values, radius)


def target_path_length(traj: Trajectory) -> float:
    """Length (m) of the recorded target path (0 for a static target)."""
    return float(np.linalg.norm(np.diff(target_positions(traj), axis=0), axis=-1).sum())


def path_length(traj: Trajectory) -> xr.DataArray:
    """Length (m) of each agent's recorded path: the sum of straight segments between records.

    A lower bound of the true path (exact for straight flight between records). In a
    periodic arena each segment is the minimum-image displacement.
    """
    import xarray as xr

    from skyflock.record import scenario_of

    steps = path_steps(traj.pos.values, scenario_of(traj).arena.period)
    return xr.DataArray(steps.sum(axis=0), coords={"agent": traj.agent}, attrs={"units": "m"})
