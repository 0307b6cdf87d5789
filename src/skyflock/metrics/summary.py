"""Per-time series attached to a trajectory, their steady-state summary, and the fitness.

Steady state is the last third of the run (documented in docs/model.md).
"""

from __future__ import annotations

import math

import numpy as np

from skyflock.metrics.graph import graph_metrics
from skyflock.metrics.order import phi_coll, phi_corr, phi_vel, phi_wall
from skyflock.record import Trajectory, scenario_of

STEADY_FRACTION = 1.0 / 3.0

# Vásárhelyi et al. 2018 fitness tolerances (their Materials and Methods)
V_TOL = 1.5  # m/s
A_TOL = 3e-5  # collision and disconnection ratios
R_TOL = 10.0  # m


def add_time_series(traj: Trajectory) -> Trajectory:
    """Return ``traj`` with the order parameters and graph metrics as variables."""
    series = {
        "phi_vel": phi_vel(traj),
        "phi_corr": phi_corr(traj),
        "phi_wall": phi_wall(traj),
        "phi_coll": phi_coll(traj),
    }
    out = traj.assign(series)
    return out.merge(graph_metrics(traj))


def steady_window(traj: Trajectory, fraction: float = STEADY_FRACTION) -> Trajectory:
    """The records with time >= (1 - fraction) * duration."""
    t_end = float(traj.time[-1])
    start = t_end * (1.0 - fraction) - 1e-9 * max(1.0, t_end)  # 600 s -> from 400 s, not 401
    return traj.sel(time=slice(start, None))


def fitness(traj: Trajectory, fraction: float = STEADY_FRACTION) -> dict[str, float]:
    """Vásárhelyi et al. 2018 fitness over the steady window, with its partial factors.

    F = F_speed F_coll F_disc F_wall F_corr with F_speed = exp(-(phi_vel - v_flock)^2 / v_tol^2),
    F_coll = a_tol^2/(phi_coll + a_tol)^2, F_disc = the same for the disconnected fraction,
    F_wall = exp(-phi_wall^2 / r_tol^2), F_corr = max(phi_corr_cluster, 0).
    """
    w = steady_window(_with_series(traj), fraction)
    sc = scenario_of(traj)
    v_flock = getattr(sc.controller, "v_flock", float("nan"))
    n = w.active.values.sum(axis=1).clip(min=1)
    parts = {
        "F_speed": math.exp(-((float(w.phi_vel.mean()) - v_flock) ** 2) / V_TOL**2),
        "F_coll": A_TOL**2 / (float(w.phi_coll.mean()) + A_TOL) ** 2,
        "F_disc": A_TOL**2 / (float((w.n_disconnected / n).mean()) + A_TOL) ** 2,
        "F_wall": math.exp(-(float(w.phi_wall.mean()) ** 2) / R_TOL**2),
        "F_corr": max(float(np.nan_to_num(w.phi_corr_cluster.mean())), 0.0),
    }
    parts["fitness"] = float(np.prod(list(parts.values())))
    return parts


def summary(traj: Trajectory, fraction: float = STEADY_FRACTION) -> dict[str, float]:
    """Steady-state means of the per-time metrics, run totals, and the fitness."""
    full = _with_series(traj)
    w = steady_window(full, fraction)
    out = {
        "phi_vel": float(w.phi_vel.mean()),
        "phi_corr": float(w.phi_corr.mean()),
        "phi_corr_cluster": float(w.phi_corr_cluster.mean()),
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
        "steady_from_s": float(w.time[0]),
    }
    out.update(fitness(full, fraction))
    return out


def _with_series(traj: Trajectory) -> Trajectory:
    return traj if "phi_corr" in traj else add_time_series(traj)
