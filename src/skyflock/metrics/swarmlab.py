"""SwarmLab's swarm metrics (Soria, Schiano and Floreano, "SwarmLab: a Matlab drone swarm
simulator", IROS 2020): order, safety, union and algebraic connectivity.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from skyflock.geometry.neighbors import pairs_within
from skyflock.metrics.graph import graph_metrics
from skyflock.metrics.order import phi_coll, phi_corr
from skyflock.record import Trajectory, scenario_of

CONNECTIVITY_MAX_AGENTS = 3000  # dense Laplacian eigenvalues beyond this: NaN


def order(traj: Trajectory) -> xr.DataArray:
    """Mean cosine between the velocities of all pairs (the same as phi_corr)."""
    return phi_corr(traj)


def safety(traj: Trajectory) -> xr.DataArray:
    """1 - colliding pairs / all pairs, averaged over the steps of each record interval."""
    return 1.0 - phi_coll(traj)


def union(traj: Trajectory) -> xr.DataArray:
    """1 - (connected components - 1) / (N - 1) of the graph of pairs within comm range."""
    g = graph_metrics(traj)
    n = traj.active.values.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        val = 1.0 - (g.n_clusters.values - 1) / (n - 1)
    return xr.DataArray(val, coords={"time": traj.time})


def laplacian(positions: np.ndarray, radius: float, period: float = 0.0) -> np.ndarray:
    """(N, N) Laplacian of the graph of pairs within ``radius`` (m), unit weights."""
    n = len(positions)
    ii, jj, _ = pairs_within(positions, np.ones(n, np.bool_), radius, period)
    lap = np.zeros((n, n))
    lap[ii, jj] = lap[jj, ii] = -1.0
    lap[np.arange(n), np.arange(n)] = -lap.sum(axis=1)
    return lap


def connectivity(traj: Trajectory) -> xr.DataArray:
    """lambda_2(L) / N, the algebraic connectivity of the comm-range graph over N.

    Dense eigenvalues (O(N^3)); NaN for more than CONNECTIVITY_MAX_AGENTS active agents.
    """
    sc = scenario_of(traj)
    radius = sc.comms.range
    out = np.full(traj.sizes["time"], np.nan)
    for t in range(traj.sizes["time"]):
        idx = np.flatnonzero(traj.active.values[t])
        n = idx.size
        if n < 2 or n > CONNECTIVITY_MAX_AGENTS:
            continue
        lap = laplacian(traj.pos.values[t, idx], radius, sc.arena.period)
        out[t] = np.linalg.eigvalsh(lap)[1] / n
    return xr.DataArray(out, coords={"time": traj.time})
