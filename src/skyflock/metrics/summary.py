"""Per-time series attached to a trajectory, their steady-state summary, and the fitness.

Steady state is the last third of the run (documented in docs/model.md). The summary is read
from a :class:`RunMetrics`: the per-record metrics of one run, filled block by block in
record order, either while ``skyflock run`` goes (without xarray) or at once from a
trajectory (``summary(traj)``). Both feed the same functions, so the numbers are the same.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np

from skyflock.config.controllers import OlfatiSaber
from skyflock.geometry.shapes import smooth_cutoff
from skyflock.metrics.mission import (
    arrival_radius,
    centroid_distance_of,
    errors_of,
    first_time,
    near_share_of,
    path_steps,
    targets_of,
)
from skyflock.metrics.order import clearance_of
from skyflock.metrics.series import SERIES, series
from skyflock.record.recording import ACC_COLL_STEPS, BATTERY, CRASH
from skyflock.record.variables import COUNTER_SERIES, counter_series

if TYPE_CHECKING:
    from skyflock.config import Scenario
    from skyflock.record import Trajectory

STEADY_FRACTION = 1.0 / 3.0

# Vásárhelyi et al. 2018 fitness tolerances (their Materials and Methods, as we read them)
V_TOL = 1.5  # m/s
A_TOL = 3e-5  # collision and disconnection ratios
R_TOL = 10.0  # m


def add_time_series(traj: Trajectory) -> Trajectory:
    """Return ``traj`` with the order parameters and graph metrics as variables
    (``metrics.series.SERIES``; the lattice energy ``energy`` when ``run.record_energy``)."""
    from skyflock.record import scenario_of

    cols = series(scenario_of(traj), traj.pos.values, traj.vel.values, traj.active.values,
                  traj.collision_steps.values, steps=traj.attrs["steps_per_record"])  # fmt: skip
    return traj.assign({name: ("time", cols[name], attrs) for name, attrs in SERIES
                        if name in cols})  # fmt: skip


def window_start(t_end: float, fraction: float = STEADY_FRACTION) -> float:
    """First time (s) of the steady window of a run recorded until ``t_end`` (s)."""
    return t_end * (1.0 - fraction) - 1e-9 * max(1.0, t_end)  # 600 s -> from 400 s, not 401


def steady_window(traj: Trajectory, fraction: float = STEADY_FRACTION) -> Trajectory:
    """The records with time >= (1 - fraction) * duration."""
    return traj.sel(time=slice(window_start(float(traj.time[-1]), fraction), None))


def step_up(phi: float, phi0: float, width: float) -> float:
    """F1 of Vásárhelyi et al. 2018: 0 below phi0 - width, 1 above phi0, a half-cosine between.

    It is the smooth cut-off s(phi, phi0 - width, width) of the target seeking (Eq. 8).
    """
    return float(smooth_cutoff(phi, phi0 - width, width))


def peak(phi: float, tol: float) -> float:
    """F3 of Vásárhelyi et al. 2018: tol^2 / (phi + tol)^2, 1 at phi = 0."""
    return tol**2 / (phi + tol) ** 2


def _mean(values: np.ndarray) -> float:
    """Mean as xarray takes it: NaNs skipped for floats (NaN when nothing is left)."""
    if values.dtype.kind != "f":
        return float(np.mean(values))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all NaN: NaN
        return float(np.nanmean(values))


def _min(values: np.ndarray) -> float:
    """Minimum, NaNs skipped (NaN when nothing is left)."""
    finite = values[~np.isnan(values)] if values.dtype.kind == "f" else values
    return float(finite.min()) if finite.size else float("nan")


class RunMetrics:
    """What the summary reads from one run of ``sc`` with ``records`` records: the per-time
    series, the counters' series and the per-record mission, obstacle and lattice metrics,
    filled by :meth:`add` in record order, then the drones' fate (:meth:`finish`).

    Per record it keeps a few numbers; per drone its path length (with a target) and its
    battery at the first and the last record, so it holds no trajectory.
    """

    def __init__(self, sc: Scenario, records: int, times: np.ndarray | None = None):
        self.sc = sc
        every = round(sc.run.record_interval / sc.run.dt)
        self.times = np.arange(records) * every * sc.run.dt if times is None else times
        self.recorded = 0
        self.cols: dict[str, np.ndarray] = {}
        self.counters = None  # (T, ACC_SIZE) the kernel counters (from add)
        self.target_rows = None  # (T, D) m, a moving target's recorded positions (from add)
        self.target = None  # (T, D) m, with a target
        self.path = None  # (N,) m, each drone's path so far, with a target
        self.last_pos = None
        self.battery = None  # (2, N) J: at the first and the last record
        self.active_end = 0
        self.off_time = self.off_cause = None

    def add(self, pos, vel, active, counters, battery=None, target=None) -> None:
        """Records ``recorded`` .. ``recorded`` + B - 1: pos, vel (B, N, D) in m, m/s,
        active (B, N), counters (B, ACC_SIZE), battery (B, N) in J or None, target (B, D)
        in m (a moving target's positions) or None."""
        cols = series(self.sc, pos, vel, active, counters[:, ACC_COLL_STEPS], self.recorded)
        cols |= {v.name: v.data for v in counter_series(counters, cols["n_active"],
                                                        self.sc.run.dt)}  # fmt: skip
        self.counters = self._rows(self.counters, counters, self.recorded)
        if target is not None:
            self.target_rows = self._rows(self.target_rows, target, self.recorded)
        self._store(cols, pos, vel, active, battery, target)

    @classmethod
    def of(cls, traj: Trajectory) -> RunMetrics:
        """The RunMetrics of a trajectory (its series are used if it has them)."""
        from skyflock.record import scenario_of

        sc = scenario_of(traj)
        run = cls(sc, traj.sizes["time"], traj.time.values)
        pos, vel, active = traj.pos.values, traj.vel.values, traj.active.values
        if "phi_corr" in traj:
            cols = {name: traj[name].values for name, _ in SERIES if name in traj}
        else:
            cols = series(sc, pos, vel, active, traj.collision_steps.values,
                          steps=traj.attrs["steps_per_record"])  # fmt: skip
        cols |= {name: traj[name].values for name in COUNTER_SERIES if name in traj}
        battery = traj.battery.values if "battery" in traj else None
        target = traj["target"].values if "target" in traj else None
        run._store(cols, pos, vel, active, battery, target)
        if "off_cause" in traj:
            run.finish(traj.off_time.values, traj.off_cause.values)
        return run

    def _store(self, cols, pos, vel, active, battery, target) -> None:
        sc, first, n_b = self.sc, self.recorded, pos.shape[0]
        if sc.mission.has_target:
            where = targets_of(sc, n_b, target)
            cols["centroid_distance"] = centroid_distance_of(pos, active, where)
            cols["near_share"] = near_share_of(pos, active, where, arrival_radius(sc))
            self.target = self._rows(self.target, where, first)
            steps = path_steps(
                pos if self.last_pos is None else np.concatenate([self.last_pos[None], pos]),
                sc.arena.period,
            )
            if self.path is None:
                self.path = np.zeros(pos.shape[1])
            for row in steps:  # in record order: the sum over records of ``path_length``
                self.path += row
            self.last_pos = pos[-1].copy()
        if sc.arena.obstacles:
            cols["obstacle_clearance"] = clearance_of(sc, pos, active)
        if isinstance(sc.controller, OlfatiSaber):  # implicit_leaders too
            from skyflock.metrics.olfati import connectivity_of, deviation_of, mismatch_of

            cols["relative_connectivity"] = connectivity_of(sc, pos, vel, active)
            cols["velocity_mismatch"] = mismatch_of(vel, active)
            cols["deviation_energy"] = deviation_of(sc, pos, active)
        for name, values in cols.items():
            self.cols[name] = self._rows(self.cols.get(name), np.asarray(values), first)
        if battery is not None:
            first_row = battery[0] if first == 0 else self.battery[0]
            self.battery = np.stack([first_row, battery[-1]])
        self.active_end = int(active[-1].sum())
        self.recorded += n_b

    def _rows(self, store, values, first):
        if store is None:
            store = np.zeros((self.times.shape[0], *values.shape[1:]), values.dtype)
        store[first : first + values.shape[0]] = values
        return store

    def finish(self, off_time: np.ndarray, off_cause: np.ndarray) -> None:
        """The drones' fate as the trajectory holds it (``record.variables.final_state``):
        off_time (N,) s (NaN: still flying), off_cause (N,)."""
        self.off_time, self.off_cause = off_time, off_cause

    def column(self, name: str, window: bool = False) -> np.ndarray:
        """The recorded values of a per-record metric, or those of the steady window."""
        values = self.cols[name][: self.recorded]
        return values[self._window()] if window else values

    def _window(self, fraction: float = STEADY_FRACTION) -> np.ndarray:
        times = self.times[: self.recorded]
        return times >= window_start(float(times[-1]), fraction)

    def summary(self, fraction: float = STEADY_FRACTION) -> dict[str, float]:
        """Steady-state means of the per-time metrics, run totals, and the fitness; for an
        Olfati-Saber-family run also the lattice metrics (``metrics.olfati``)."""
        w = self._window(fraction)

        def steady(name):
            return self.column(name)[w]

        out = {
            "phi_vel": _mean(steady("phi_vel")),
            "phi_corr": _mean(steady("phi_corr")),
            "phi_corr_cluster": _mean(steady("phi_corr_cluster")),
            "v_a": _mean(steady("v_a")),
            "phi_wall": _mean(steady("phi_wall")),
            "phi_coll": _mean(steady("phi_coll")),
            "n_clusters": _mean(steady("n_clusters")),
            "min_cluster_size": _min(steady("min_cluster_size")),
            "n_disconnected": _mean(steady("n_disconnected")),
            "nn_mean": _mean(steady("nn_mean")),
            "min_distance": _min(steady("min_distance")),
            "collision_events_total": int(self.column("collision_events").sum()),
            "min_distance_run": _min(self.column("min_distance")),
            "neighbors_in_range": _mean(steady("neighbors_in_range")),
            "link_success": _mean(steady("link_success")),
            "link_age_mean_s": _mean(steady("link_age")) if "link_age" in self.cols else np.nan,
            "steady_from_s": float(self.times[: self.recorded][w][0]),
        }
        out.update(self.fitness(fraction))
        out.update(self.fleet())
        sc = self.sc
        if "energy" in self.cols:
            energy = self.column("energy")
            out["energy_start"] = float(energy[0])
            out["energy_end"] = float(energy[-1])
            out["energy_max_rise"] = float(np.maximum(np.diff(energy), 0.0).max())
        if sc.arena.obstacles:
            out["obstacle_clearance_min_m"] = _min(self.column("obstacle_clearance"))
        if isinstance(sc.controller, OlfatiSaber):
            out["relative_connectivity"] = _mean(steady("relative_connectivity"))
            out["velocity_mismatch_m2_s2"] = _mean(steady("velocity_mismatch"))
            out["deviation_energy"] = _mean(steady("deviation_energy"))
        if sc.mission.has_target:
            times = self.times[: self.recorded]
            reached = first_time(times, self.column("near_share") >= 0.9)
            out["time_to_target_s"] = float("nan") if reached is None else reached
            dist = self.column("centroid_distance")
            arrived = first_time(times, dist <= arrival_radius(sc))
            out["centroid_arrival_s"] = float("nan") if arrived is None else arrived
            out["centroid_distance_end_m"] = float(dist[-1])
            out["tracking_error_m"], out["off_target_share"] = errors_of(
                dist[w], arrival_radius(sc)
            )
            out["path_length_mean_m"] = _mean(self.path)
            target = self.target[: self.recorded]
            out["target_path_m"] = float(np.linalg.norm(np.diff(target, axis=0), axis=-1).sum())
        return out

    def fitness(self, fraction: float = STEADY_FRACTION) -> dict[str, float]:
        """See :func:`fitness`."""
        w = self._window(fraction)
        speed = self.sc.controller.preferred_speed  # a capability of the parameter model
        v_flock = float("nan") if speed is None else speed
        fifth = self.sc.swarm.count / 5
        mean = {k: float(np.nan_to_num(_mean(self.column(k)[w]))) for k in
                ("phi_vel", "phi_coll", "n_disconnected", "phi_wall", "min_cluster_size",
                 "phi_corr_cluster")}  # fmt: skip
        parts = {
            "F_speed": step_up(mean["phi_vel"], v_flock, V_TOL),
            "F_coll": peak(mean["phi_coll"], A_TOL),
            "F_disc": peak(mean["n_disconnected"], fifth),
            "F_wall": float(np.exp(-((mean["phi_wall"] / R_TOL) ** 2))),
            "F_cluster": step_up(mean["min_cluster_size"], fifth, fifth),
            "F_corr": max(mean["phi_corr_cluster"], 0.0),
        }
        parts["fitness"] = float(np.prod(list(parts.values())))
        return parts

    def fleet(self) -> dict[str, float]:
        """Drones left at the end, who landed or crashed and when, the energy used and the usable
        energy left above the landing reserve (J, mean over all drones)."""
        n = self.sc.swarm.count
        cause = np.zeros(n, np.int64) if self.off_cause is None else self.off_cause
        when = np.full(n, np.nan) if self.off_time is None else self.off_time
        out = {
            "active_end": self.active_end,
            "landed": int((cause == BATTERY).sum()),
            "crashed": int((cause == CRASH).sum()),
        }
        if self.battery is not None:
            out["energy_used_mean_J"] = float((self.battery[0] - self.battery[1]).mean())
            left = np.maximum(self.battery[1] - self.sc.vehicle.battery_reserve, 0.0)
            out["energy_left_mean_J"] = float(left.mean())  # above the reserve: 0 once landed
            landed = when[cause == BATTERY]
            out["first_landing_s"] = float(landed.min()) if landed.size else float("nan")
            out["last_landing_s"] = float(landed.max()) if landed.size else float("nan")
        return out


def fitness(traj: Trajectory, fraction: float = STEADY_FRACTION) -> dict[str, float]:
    """Vásárhelyi et al. 2018 fitness over the steady window, with its partial factors.

    F = F_speed F_coll F_disc F_wall F_cluster F_corr, from time averages over the window:
    F_speed = F1(phi_vel, v_flock, v_tol) with v_flock the controller's preferred_speed (NaN,
    and so the fitness, without one: ``fitness_note``); F_coll = F3(phi_coll, a_tol);
    F_disc = F3(mean disconnected agents, N/5); F_wall = exp(-phi_wall^2 / r_tol^2);
    F_cluster = F1(mean minimum cluster size, N/5, N/5); F_corr = max(phi_corr_cluster, 0).
    See docs/model.md for how this was read from the paper.
    """
    return RunMetrics.of(traj).fitness(fraction)


def fitness_note(sc) -> str | None:
    """Why the Vásárhelyi fitness of a scenario's runs is not defined (NaN), in one line;
    None when it is."""
    if sc.controller.preferred_speed is None:
        return (
            f"fitness: not defined: controller {sc.controller.name} declares no preferred "
            "speed (the preferred_speed of its parameter model; docs/controllers.md)"
        )
    return None


def summary(traj: Trajectory, fraction: float = STEADY_FRACTION) -> dict[str, float]:
    """Steady-state means of the per-time metrics, run totals, and the fitness; for an
    Olfati-Saber-family run also the lattice metrics of ``metrics.olfati.lattice_summary``
    (over the steady window), and with a target the mission metrics."""
    return RunMetrics.of(traj).summary(fraction)
