"""Pair-based metrics per recorded time: clusters, disconnected agents, neighbour distances.

Clusters are the connected components of the graph whose edges are the pairs of active
agents closer than a radius (default: the communication range), found by union-find over
the cell-list pairs: O(N k) per snapshot, never O(N^2).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from numba import njit

from skyflock.record import Trajectory, scenario_of
from skyflock.sim.neighbors import pairs_within


@njit(cache=True)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        parent[i], i = root, parent[i]
    return root


@njit(cache=True)
def components(n, ii, jj):
    """Component label (N,) of every node of the graph with edges (ii, jj); labels 0..C-1."""
    parent = np.arange(n)
    for t in range(ii.shape[0]):
        a, b = _find(parent, ii[t]), _find(parent, jj[t])
        if a != b:
            parent[max(a, b)] = min(a, b)
    labels = np.full(n, -1, np.int64)
    next_label = 0
    for i in range(n):
        r = _find(parent, i)
        if labels[r] < 0:
            labels[r] = next_label
            next_label += 1
        labels[i] = labels[r]
    return labels


def _corr_within(units: np.ndarray, labels: np.ndarray) -> float:
    """Mean cosine over ordered pairs i != j in the same cluster (NaN if there are none)."""
    n_lab = labels.max() + 1
    sums = np.zeros((n_lab, units.shape[1]))
    np.add.at(sums, labels, units)
    sizes = np.bincount(labels, minlength=n_lab)
    pairs = (sizes * (sizes - 1)).sum()
    if pairs == 0:
        return float("nan")
    return float(((sums**2).sum() - sizes.sum()) / pairs)


def graph_metrics(traj: Trajectory, radius: float | None = None) -> xr.Dataset:
    """Per-time cluster and neighbour-distance metrics of the active agents.

    Returns a Dataset over ``time`` with: ``n_clusters``, ``min_cluster_size``,
    ``largest_cluster``, ``n_disconnected`` (agents with nobody within ``radius``),
    ``phi_corr_cluster`` (velocity correlation within clusters), ``min_distance``,
    ``nn_mean``, ``nn_max`` (nearest-neighbour distances in m, over agents that have a
    neighbour within ``radius``; NaN when none has).
    """
    if radius is None:
        radius = scenario_of(traj).comms.range
    pos, vel, act = traj.pos.values, traj.vel.values, traj.active.values
    n_t = pos.shape[0]
    names = ("n_clusters", "min_cluster_size", "largest_cluster", "n_disconnected")
    ints = {k: np.zeros(n_t, np.int64) for k in names}
    floats = {k: np.full(n_t, np.nan) for k in ("phi_corr_cluster", "min_distance", "nn_mean",
                                                 "nn_max")}  # fmt: skip
    for t in range(n_t):
        idx = np.flatnonzero(act[t])
        if idx.size == 0:
            continue
        ii, jj, rr = pairs_within(pos[t, idx], np.ones(idx.size, np.bool_), radius)
        labels = components(idx.size, ii, jj)
        sizes = np.bincount(labels)
        ints["n_clusters"][t] = sizes.size
        ints["min_cluster_size"][t] = sizes.min()
        ints["largest_cluster"][t] = sizes.max()
        nn = np.full(idx.size, np.inf)
        np.minimum.at(nn, ii, rr)
        np.minimum.at(nn, jj, rr)
        ints["n_disconnected"][t] = int(np.isinf(nn).sum())
        units = unit_vectors(vel[t, idx])
        floats["phi_corr_cluster"][t] = _corr_within(units, labels)
        if rr.size:
            finite = nn[np.isfinite(nn)]
            floats["min_distance"][t] = rr.min()
            floats["nn_mean"][t] = finite.mean()
            floats["nn_max"][t] = finite.max()
    data = {k: ("time", v) for k, v in {**ints, **floats}.items()}
    ds = xr.Dataset(data, coords={"time": traj.time})
    for k in ("min_distance", "nn_mean", "nn_max"):
        ds[k].attrs["units"] = "m"
    return ds


def unit_vectors(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (..., D) scaled to unit length; zero rows stay zero."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)
