"""Per-time series attached to a trajectory, their steady-state summary, and the fitness.

Steady state is the last third of the run (documented in docs/model.md).
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import OlfatiSaber
from skyflock.geometry.shapes import smooth_cutoff
from skyflock.metrics.graph import graph_metrics
from skyflock.metrics.mission import (
    centroid_arrival,
    centroid_distance,
    path_length,
    target_path_length,
    time_to_target,
    tracking_error,
)
from skyflock.metrics.order import (
    obstacle_clearance,
    phi_coll,
    phi_corr,
    phi_vel,
    phi_wall,
    vicsek_order,
)
from skyflock.record import Trajectory, scenario_of
from skyflock.sim.energy import BATTERY, CRASH

STEADY_FRACTION = 1.0 / 3.0

# Vásárhelyi et al. 2018 fitness tolerances (their Materials and Methods, as we read them)
V_TOL = 1.5  # m/s
A_TOL = 3e-5  # collision and disconnection ratios
R_TOL = 10.0  # m


def add_time_series(traj: Trajectory) -> Trajectory:
    """Return ``traj`` with the order parameters and graph metrics as variables."""
    series = {
        "n_active": traj.active.sum("agent"),
        "phi_vel": phi_vel(traj),
        "phi_corr": phi_corr(traj),
        "v_a": vicsek_order(traj),
        "phi_wall": phi_wall(traj),
        "phi_coll": phi_coll(traj),
    }
    if scenario_of(traj).run.record_energy:
        from skyflock.metrics.olfati import lattice_energy

        series["energy"] = lattice_energy(traj)
    out = traj.assign(series)
    return out.merge(graph_metrics(traj), compat="no_conflicts")  # xarray's default, explicit


def steady_window(traj: Trajectory, fraction: float = STEADY_FRACTION) -> Trajectory:
    """The records with time >= (1 - fraction) * duration."""
    t_end = float(traj.time[-1])
    start = t_end * (1.0 - fraction) - 1e-9 * max(1.0, t_end)  # 600 s -> from 400 s, not 401
    return traj.sel(time=slice(start, None))


def step_up(phi: float, phi0: float, width: float) -> float:
    """F1 of Vásárhelyi et al. 2018: 0 below phi0 - width, 1 above phi0, a half-cosine between.

    It is the smooth cut-off s(phi, phi0 - width, width) of the target seeking (Eq. 8).
    """
    return float(smooth_cutoff(phi, phi0 - width, width))


def peak(phi: float, tol: float) -> float:
    """F3 of Vásárhelyi et al. 2018: tol^2 / (phi + tol)^2, 1 at phi = 0."""
    return tol**2 / (phi + tol) ** 2


def fitness(traj: Trajectory, fraction: float = STEADY_FRACTION) -> dict[str, float]:
    """Vásárhelyi et al. 2018 fitness over the steady window, with its partial factors.

    F = F_speed F_coll F_disc F_wall F_cluster F_corr, from time averages over the window:
    F_speed = F1(phi_vel, v_flock, v_tol); F_coll = F3(phi_coll, a_tol);
    F_disc = F3(mean disconnected agents, N/5); F_wall = exp(-phi_wall^2 / r_tol^2);
    F_cluster = F1(mean minimum cluster size, N/5, N/5); F_corr = max(phi_corr_cluster, 0).
    See docs/model.md for how this was read from the paper.
    """
    w = steady_window(_with_series(traj), fraction)
    sc = scenario_of(traj)
    v_flock = getattr(sc.controller, "v_flock", float("nan"))
    fifth = sc.swarm.count / 5
    mean = {k: float(np.nan_to_num(w[k].mean())) for k in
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


def summary(traj: Trajectory, fraction: float = STEADY_FRACTION) -> dict[str, float]:
    """Steady-state means of the per-time metrics, run totals, and the fitness; for an
    Olfati-Saber-family run also the lattice metrics of ``metrics.olfati.lattice_summary``."""
    full = _with_series(traj)
    w = steady_window(full, fraction)
    out = {
        "phi_vel": float(w.phi_vel.mean()),
        "phi_corr": float(w.phi_corr.mean()),
        "phi_corr_cluster": float(w.phi_corr_cluster.mean()),
        "v_a": float(w.v_a.mean()),
        "phi_wall": float(w.phi_wall.mean()),
        "phi_coll": float(w.phi_coll.mean()),
        "n_clusters": float(w.n_clusters.mean()),
        "min_cluster_size": float(w.min_cluster_size.min()),
        "n_disconnected": float(w.n_disconnected.mean()),
        "nn_mean": float(w.nn_mean.mean()),
        "min_distance": float(w.min_distance.min()),
        "collision_events_total": int(full.collision_events.sum()),
        "min_distance_run": float(full.min_distance.min()),
        "neighbors_in_range": float(w.neighbors_in_range.mean()),
        "link_success": float(w.link_success.mean()),
        "link_age_mean_s": float(w.link_age.mean()) if "link_age" in w else float("nan"),
        "steady_from_s": float(w.time[0]),
    }
    out.update(fitness(full, fraction))
    out.update(fleet_summary(full))
    if "energy" in full:
        out["energy_start"] = float(full.energy[0])
        out["energy_end"] = float(full.energy[-1])
        out["energy_max_rise"] = float(np.maximum(np.diff(full.energy.values), 0.0).max())
    if scenario_of(traj).arena.obstacles:
        out["obstacle_clearance_min_m"] = float(obstacle_clearance(full).min())
    if isinstance(scenario_of(traj).controller, OlfatiSaber):  # implicit_leaders too
        from skyflock.metrics.olfati import lattice_summary  # loads the controller module

        out.update(lattice_summary(w))
    if scenario_of(traj).mission.has_target:
        reached = time_to_target(full)
        out["time_to_target_s"] = float("nan") if reached is None else reached
        arrived = centroid_arrival(full)
        out["centroid_arrival_s"] = float("nan") if arrived is None else arrived
        out["centroid_distance_end_m"] = float(centroid_distance(full)[-1])
        out["tracking_error_m"], out["off_target_share"] = tracking_error(w)
        out["path_length_mean_m"] = float(path_length(full).mean())
        out["target_path_m"] = target_path_length(full)
    return out


def fleet_summary(traj: Trajectory) -> dict[str, float]:
    """Drones left at the end, who landed or crashed and when, the energy used and the usable
    energy left above the landing reserve (J, mean over all drones)."""
    n = traj.sizes["agent"]
    cause = traj.off_cause.values if "off_cause" in traj else np.zeros(n, np.int64)
    when = traj.off_time.values if "off_time" in traj else np.full(n, np.nan)
    out = {
        "active_end": int(traj.active.values[-1].sum()),
        "landed": int((cause == BATTERY).sum()),
        "crashed": int((cause == CRASH).sum()),
    }
    if "battery" in traj:
        used = traj.battery.values[0] - traj.battery.values[-1]
        out["energy_used_mean_J"] = float(used.mean())
        reserve = scenario_of(traj).vehicle.battery_reserve
        left = np.maximum(traj.battery.values[-1] - reserve, 0.0)
        out["energy_left_mean_J"] = float(left.mean())  # above the reserve: 0 once landed
        landed = when[cause == BATTERY]
        out["first_landing_s"] = float(landed.min()) if landed.size else float("nan")
        out["last_landing_s"] = float(landed.max()) if landed.size else float("nan")
    return out


def _with_series(traj: Trajectory) -> Trajectory:
    return traj if "phi_corr" in traj else add_time_series(traj)
