"""Pair-based metrics per recorded time: clusters, disconnected agents, neighbour distances.

Clusters are the connected components of the graph whose edges are the pairs of active
agents closer than a radius (default: the communication range), found by union-find over
the cell-list pairs in one pass that stores nothing: O(N k) per snapshot, never O(N^2).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import build_grid, candidates, separation2
from skyflock.record import Trajectory, scenario_of


@kernel
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        parent[i], i = root, parent[i]
    return root


@kernel
def _union(parent, a, b):
    ra, rb = _find(parent, a), _find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = min(ra, rb)


@kernel
def _labels(parent):
    """Component labels 0..C-1 from a union-find forest, in order of first appearance."""
    n = parent.shape[0]
    labels = np.empty(n, np.int64)
    for i in range(n):
        labels[i] = -1
    next_label = 0
    for i in range(n):
        r = _find(parent, i)
        if labels[r] < 0:
            labels[r] = next_label
            next_label += 1
        labels[i] = labels[r]
    return labels


@kernel
def components(n, ii, jj):
    """Component label (N,) of every node of the graph with edges (ii, jj); labels 0..C-1."""
    parent = np.arange(n)
    for t in range(ii.shape[0]):
        _union(parent, ii[t], jj[t])
    return _labels(parent)


@kernel
def _snapshot_stats(pos, vel, active, radius, period, out_i, out_f):
    """Graph metrics of one snapshot into out_i (4,) and out_f (4,); see graph_metrics."""
    n, dim = pos.shape
    # one pass over the cell-list pairs: union-find and nearest neighbours, nothing stored
    grid = build_grid(pos, active, radius, 4 * n + 64, period)
    cand = np.empty(n, np.int64)
    parent = np.arange(n)
    nn = np.empty(n)
    for i in range(n):
        nn[i] = np.inf
    closest = np.inf
    for i in range(n):
        if not active[i]:
            continue
        for t in range(candidates(pos[i], i, grid, cand)):
            j = cand[t]
            if j > i:
                r = np.sqrt(separation2(pos[i], pos[j], period))
                if r <= radius:
                    _union(parent, i, j)
                    nn[i] = min(nn[i], r)
                    nn[j] = min(nn[j], r)
                    closest = min(closest, r)
    labels = _labels(parent)
    n_lab = 0
    for i in range(n):
        n_lab = max(n_lab, labels[i] + 1)
    sizes = np.zeros(n_lab, np.int64)
    moving = np.zeros(n_lab, np.int64)  # members with a heading (|v| > 0)
    sums = np.zeros((n_lab, dim))
    n_active = 0
    for i in range(n):
        if active[i]:
            n_active += 1
            sizes[labels[i]] += 1
            norm = 0.0
            for a in range(dim):
                norm += vel[i, a] ** 2
            norm = np.sqrt(norm)
            if norm > 0.0:
                moving[labels[i]] += 1
                for a in range(dim):
                    sums[labels[i], a] += vel[i, a] / norm
    n_clusters, smallest, largest, pairs, dot = 0, n, 0, 0, 0.0
    for c in range(n_lab):
        if sizes[c] > 0:
            n_clusters += 1
            smallest = min(smallest, sizes[c])
            largest = max(largest, sizes[c])
            pairs += moving[c] * (moving[c] - 1)
            for a in range(dim):
                dot += sums[c, a] ** 2
            dot -= moving[c]
    n_disc, nn_sum, nn_max, n_nn = 0, 0.0, 0.0, 0
    for i in range(n):
        if active[i]:
            if np.isinf(nn[i]):
                n_disc += 1
            else:
                n_nn += 1
                nn_sum += nn[i]
                nn_max = max(nn_max, nn[i])
    out_i[0], out_i[1], out_i[2], out_i[3] = (
        n_clusters,
        smallest if n_clusters else 0,
        largest,
        n_disc,
    )
    out_f[0] = dot / pairs if pairs > 0 else np.nan
    out_f[1] = closest if n_nn > 0 else np.nan
    out_f[2] = nn_sum / n_nn if n_nn > 0 else np.nan
    out_f[3] = nn_max if n_nn > 0 else np.nan
    return n_active


@kernel
def _all_snapshots(pos, vel, active, radius, period):
    n_t = pos.shape[0]
    out_i = np.zeros((n_t, 4), np.int64)
    out_f = np.full((n_t, 4), np.nan)
    for t in range(n_t):
        _snapshot_stats(pos[t], vel[t], active[t], radius, period, out_i[t], out_f[t])
    return out_i, out_f


def graph_metrics(
    traj: Trajectory, radius: float | None = None, period: float | None = None
) -> xr.Dataset:
    """Per-time cluster and neighbour-distance metrics of the active agents.

    Returns a Dataset over ``time`` with: ``n_clusters``, ``min_cluster_size``,
    ``largest_cluster``, ``n_disconnected`` (agents with nobody within ``radius``),
    ``phi_corr_cluster`` (mean cosine of velocities over ordered pairs in the same
    cluster), ``min_distance``, ``nn_mean``, ``nn_max`` (nearest-neighbour distances in
    m, over agents with a neighbour within ``radius``; NaN when none has one). Distances
    are minimum-image in a periodic box of side ``period`` (m). ``radius`` and ``period``
    default to the run's comms.range and arena.
    """
    if radius is None:
        radius = scenario_of(traj).comms.range
    if period is None:
        period = scenario_of(traj).arena.period
    out_i, out_f = _all_snapshots(
        np.ascontiguousarray(traj.pos.values),
        np.ascontiguousarray(traj.vel.values),
        np.ascontiguousarray(traj.active.values),
        float(radius),
        float(period),
    )
    ints = ("n_clusters", "min_cluster_size", "largest_cluster", "n_disconnected")
    floats = ("phi_corr_cluster", "min_distance", "nn_mean", "nn_max")
    data = {k: ("time", out_i[:, c]) for c, k in enumerate(ints)}
    data.update({k: ("time", out_f[:, c]) for c, k in enumerate(floats)})
    ds = xr.Dataset(data, coords={"time": traj.time})
    for k in ("min_distance", "nn_mean", "nn_max"):
        ds[k].attrs["units"] = "m"
    return ds


def unit_vectors(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (..., D) scaled to unit length; zero rows stay zero."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)
