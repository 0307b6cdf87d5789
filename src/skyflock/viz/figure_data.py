"""What the overview figure draws, gathered from the records without matplotlib or xarray.

``OverviewData`` holds every array the figure reads (``viz.overview.draw_overview``): the
per-time series, the sampled trajectories, the final positions and velocities, and the
density image of all drones above ``viz.sample.MAX_TRAJECTORIES``. :class:`OverviewParts`
gathers it from the records block by block in record order, so ``skyflock run`` builds it
from the parts of a run while it assembles trajectory.nc (one part in memory at a time) and
hands it to a drawing process; :func:`overview_data` does the same for a whole trajectory.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from skyflock.viz.sample import (
    DENSITY_RECORDS,
    TRAJECTORY_RECORDS,
    density,
    evenly_spaced,
)

if TYPE_CHECKING:
    from skyflock.config import Scenario
    from skyflock.record import Trajectory


class OverviewData(NamedTuple):
    """The overview's inputs: T records, K drones drawn of N, R records they run through."""

    sc: Scenario
    times: np.ndarray  # (T,) s
    phi_corr: np.ndarray  # (T,)
    phi_vel: np.ndarray  # (T,) m/s
    min_distance: np.ndarray  # (T,) m
    nn_mean: np.ndarray  # (T,) m
    n_active: np.ndarray  # (T,) active drones
    battery_kj: np.ndarray | None  # (T,) mean energy left of the active drones, kJ
    agents: int  # N
    shown: int  # K
    path_times: np.ndarray  # (R,) s, the records the trajectories run through
    paths: np.ndarray  # (R, K, 2) m, horizontal positions there
    last_pos: np.ndarray  # (K, 2) m, at the last record
    last_vel: np.ndarray  # (K, 2) m/s
    target: np.ndarray | None  # (T, D) m, a moving target's recorded positions
    density: tuple | None  # (counts (B, B), lo (2,), hi (2,), records summed); K < N only


def xy_bounds(pos: np.ndarray) -> np.ndarray:
    """(B, 4) per record of pos (B, N, D): the smallest x, y and the largest x, y (m) of all
    drones, active or not (what the density image spans)."""
    xy = pos[..., :2]
    return np.concatenate([xy.min(axis=1), xy.max(axis=1)], axis=1)


class OverviewParts:
    """Gathers an :class:`OverviewData` from the records of a run, block by block in order.

    ``series``: the per-time series of the ``recorded`` records (``phi_corr``, ``phi_vel``,
    ``min_distance``, ``nn_mean``, ``n_active``); ``bounds``: :func:`xy_bounds` of every
    record (needed, above MAX_TRAJECTORIES drones, before the density is counted).
    """

    def __init__(self, sc: Scenario, recorded: int, series: dict, bounds: np.ndarray | None):
        self.sc, self.recorded, self.series = sc, recorded, series
        self.shown = evenly_spaced(sc.swarm.count)
        self.through = evenly_spaced(recorded, TRAJECTORY_RECORDS)
        self.paths = np.empty((self.through.size, self.shown.size, 2))
        self.battery = None
        self.target = None
        self.last = None
        self.counts = None
        self.records = evenly_spaced(recorded, DENSITY_RECORDS)
        if self.shown.size < sc.swarm.count:
            b = bounds[self.records]
            self.lo, self.hi = b[:, :2].min(axis=0), b[:, 2:].max(axis=0)
            self.counts = 0
        self.done = 0

    def add(self, pos, vel, active, battery=None, target=None) -> None:
        """The next block of records: pos, vel (B, N, D) in m, m/s, active (B, N), battery
        (B, N) in J or None, target (B, D) in m or None (a moving target)."""
        first, n_b = self.done, min(pos.shape[0], self.recorded - self.done)
        rows = np.arange(first, first + n_b)
        picked = np.flatnonzero(np.isin(self.through, rows))
        for k in picked:
            self.paths[k] = pos[self.through[k] - first, self.shown, :2]
        if self.counts is not None:
            for k in self.records[np.isin(self.records, rows)]:
                self.counts = self.counts + density(pos[k - first, :, :2], self.lo, self.hi)
        if battery is not None:
            left = np.where(active[:n_b], battery[:n_b], np.nan)
            with warnings.catch_warnings():  # records after the last landing have no value
                warnings.simplefilter("ignore", RuntimeWarning)
                mean = np.nanmean(left, axis=1) / 1e3
            self.battery = _append(self.battery, mean)
        if target is not None:
            self.target = _append(self.target, target[:n_b])
        if first + n_b == self.recorded:
            self.last = (pos[n_b - 1, self.shown, :2], vel[n_b - 1, self.shown, :2])
        self.done += n_b

    def data(self) -> OverviewData:
        """The gathered data (every record added)."""
        s = self.series
        dens = None
        if self.counts is not None:
            dens = (self.counts, self.lo, self.hi, self.records.size)
        times = (np.arange(self.recorded) * round(self.sc.run.record_interval / self.sc.run.dt)
                 * self.sc.run.dt)  # fmt: skip
        return OverviewData(
            sc=self.sc, times=times, phi_corr=s["phi_corr"], phi_vel=s["phi_vel"],
            min_distance=s["min_distance"], nn_mean=s["nn_mean"], n_active=s["n_active"],
            battery_kj=self.battery, agents=self.sc.swarm.count, shown=self.shown.size,
            path_times=times[self.through], paths=self.paths, last_pos=self.last[0],
            last_vel=self.last[1], target=self.target, density=dens,
        )  # fmt: skip


def _append(store, values):
    return values.copy() if store is None else np.concatenate([store, values])


def overview_data(traj: Trajectory) -> OverviewData:
    """The :class:`OverviewData` of a trajectory (its series are computed if missing)."""
    from skyflock.metrics import add_time_series
    from skyflock.record import scenario_of

    if "phi_corr" not in traj:
        traj = add_time_series(traj)
    sc = scenario_of(traj)
    pos = traj.pos.values
    series = {k: traj[k].values for k in ("phi_corr", "phi_vel", "min_distance", "nn_mean")}
    series["n_active"] = traj.active.values.sum(axis=1)
    parts = OverviewParts(sc, traj.sizes["time"], series, xy_bounds(pos))
    parts.add(pos, traj.vel.values, traj.active.values,
              traj.battery.values if "battery" in traj else None,
              traj["target"].values if "target" in traj else None)  # fmt: skip
    return parts.data()
