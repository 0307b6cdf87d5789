"""Pair-based metrics per recorded time: clusters, disconnected agents, neighbour distances.

Clusters are the connected components of the graph whose edges are the pairs of active
agents closer than a radius (default: the communication range), found by union-find over
the cell-list pairs in one pass that stores no pair: O(N k) per snapshot, never O(N^2). The
pass reads the agents in cell order (a copy of the positions, O(N)), so that at N = 10^6 a
snapshot costs under a second instead of several (docs/performance.md, issue 13).
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import build_grid, scan_range, wrap_delta

if TYPE_CHECKING:
    import xarray as xr

    from skyflock.record import Trajectory

# the per-time variables of graph_metrics: counts (int64), then floats
INT_METRICS = ("n_clusters", "min_cluster_size", "largest_cluster", "n_disconnected")
FLOAT_METRICS = ("phi_corr_cluster", "min_distance", "nn_mean", "nn_max")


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


@kernel(nogil=True)
def _scan_pairs(pos, active, radius, period):
    """Every pair of active agents within ``radius`` (m), each seen once, in cell order.

    Returns (rank, parent, nn, closest): the position (N,) of each agent in the cell order
    (-1 if inactive); the union-find forest (M,) over the M active agents in that order;
    each one's nearest-neighbour distance (M,) in m (inf: nobody within ``radius``); the
    smallest pair distance (inf: no pair).

    The agents are copied in cell order and each pair of neighbouring cells is visited
    once, from the lower flat cell index, so the scan reads memory in sequence (at
    N = 10^6 a scan in agent order waits on cache misses most of its time). Distances are
    ``separation2``'s arithmetic written on scalars (a row slice per pair costs more than
    the distance); a - b and b - a give the same square, so each distance is the number
    ``pairs_within`` gives, except at an exact half-box tie of a periodic axis, which is
    farther than ``radius`` (< period / 2) either way.
    """
    n, dim = pos.shape
    _, _, dims, start, order, reach, _ = build_grid(pos, active, radius, 4 * n + 64, period)
    m = order.shape[0]
    rank = np.full(n, -1, np.int64)
    cell_pos = np.empty((m, dim))
    for s in range(m):
        rank[order[s]] = s
        for a in range(dim):
            cell_pos[s, a] = pos[order[s], a]
    parent = np.arange(m)
    nn = np.full(m, np.inf)
    closest = np.inf
    wrap = period > 0.0
    nz = dims[2] if dim == 3 else 1
    for c in range(start.shape[0] - 1):
        if start[c] == start[c + 1]:
            continue
        cz, cy, cx = c % nz, (c // nz) % dims[1], c // (nz * dims[1])
        x_lo, x_hi = scan_range(cx, reach, dims[0], wrap)
        y_lo, y_hi = scan_range(cy, reach, dims[1], wrap)
        for gx in range(x_lo, x_hi + 1):
            for gy in range(y_lo, y_hi + 1):
                for z in range(max(cz - reach, 0), min(cz + reach, nz - 1) + 1):
                    c2 = ((gx % dims[0]) * dims[1] + gy % dims[1]) * nz + z
                    if c2 < c:
                        continue
                    for s in range(start[c], start[c + 1]):
                        root_s = _find(parent, s)
                        for u in range(start[c2] if c2 > c else s + 1, start[c2 + 1]):
                            r2 = 0.0
                            for a in range(dim):
                                d = wrap_delta(cell_pos[s, a] - cell_pos[u, a], a, period)
                                r2 += d * d
                            r = np.sqrt(r2)
                            if r <= radius:
                                nn[s] = min(nn[s], r)
                                nn[u] = min(nn[u], r)
                                closest = min(closest, r)
                                root_u = _find(parent, u)
                                if root_u != root_s:  # link the larger root under the smaller
                                    parent[max(root_s, root_u)] = min(root_s, root_u)
                                    root_s = min(root_s, root_u)
    return rank, parent, nn, closest


@kernel
def _agent_labels(rank, parent):
    """Cluster label (N,) of every agent from ``_scan_pairs``' rank and forest: 0..C-1
    numbered in agent order (a cluster by its first member), -1 for inactive agents; and C."""
    n = rank.shape[0]
    labels = np.full(n, -1, np.int64)
    root_label = np.full(parent.shape[0], -1, np.int64)
    n_lab = 0
    for i in range(n):
        if rank[i] < 0:
            continue
        r = _find(parent, rank[i])
        if root_label[r] < 0:
            root_label[r] = n_lab
            n_lab += 1
        labels[i] = root_label[r]
    return labels, n_lab


@kernel(nogil=True)
def cluster_labels(pos, active, radius, period):
    """Cluster label (T, N) of every agent and record: the connected components of the
    active agents within ``radius`` (m) of each other (as counted by graph_metrics),
    numbered 0.. in agent order; -1 for inactive agents. pos (T, N, D) m, active (T, N)."""
    n_t, n = active.shape
    out = np.empty((n_t, n), np.int64)
    for t in range(n_t):
        rank, parent, _, _ = _scan_pairs(pos[t], active[t], radius, period)
        out[t] = _agent_labels(rank, parent)[0]
    return out


@kernel(nogil=True)
def _snapshot_stats(pos, vel, active, radius, period, out_i, out_f):
    """Graph metrics of one snapshot into out_i (4,) and out_f (4,); see graph_metrics.

    Clusters are numbered by their first member in agent order and every sum runs in
    agent order, so the numbers do not depend on how the pairs were scanned.
    """
    n, dim = pos.shape
    rank, parent, nn_cell, closest = _scan_pairs(pos, active, radius, period)
    labels, n_lab = _agent_labels(rank, parent)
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
            nn = nn_cell[rank[i]]
            if np.isinf(nn):
                n_disc += 1
            else:
                n_nn += 1
                nn_sum += nn
                nn_max = max(nn_max, nn)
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


@kernel(nogil=True)
def _snapshots(pos, vel, active, radius, period, out_i, out_f):
    """Graph metrics of the records (T, N, D) into out_i (T, 4) and out_f (T, 4)."""
    for t in range(pos.shape[0]):
        _snapshot_stats(pos[t], vel[t], active[t], radius, period, out_i[t], out_f[t])


THREADED_MIN_AGENTS = 2000  # records go to threads from this many agents (one per thread)


def threads_for(n: int, records: int, threads: int | None = None) -> int:
    """Threads for metrics of ``records`` records of ``n`` agents: ``threads`` (None: one
    below THREADED_MIN_AGENTS, else $SKYFLOCK_THREADS or the usable cores), at most one per
    record."""
    if threads is None:
        if n < THREADED_MIN_AGENTS:
            return 1
        from skyflock.sim.run import default_threads

        threads = default_threads()
    return max(1, min(threads, records))


def graph_metrics(
    traj: Trajectory,
    radius: float | None = None,
    period: float | None = None,
    threads: int | None = None,
) -> xr.Dataset:
    """Per-time cluster and neighbour-distance metrics of the active agents.

    Returns a Dataset over ``time`` with: ``n_clusters``, ``min_cluster_size``,
    ``largest_cluster``, ``n_disconnected`` (agents with nobody within ``radius``),
    ``phi_corr_cluster`` (mean cosine of velocities over ordered pairs in the same
    cluster), ``min_distance``, ``nn_mean``, ``nn_max`` (nearest-neighbour distances in
    m, over agents with a neighbour within ``radius``; NaN when none has one). Distances
    are minimum-image in a periodic box of side ``period`` (m). ``radius`` and ``period``
    default to the run's comms.range and arena. From THREADED_MIN_AGENTS agents the
    records are split over ``threads`` threads (default: $SKYFLOCK_THREADS or the usable
    cores); each record is computed alone, so the numbers do not depend on it.
    """
    import xarray as xr

    from skyflock.record import scenario_of

    if radius is None:
        radius = scenario_of(traj).comms.range
    if period is None:
        period = scenario_of(traj).arena.period
    pos = np.ascontiguousarray(traj.pos.values)
    vel = np.ascontiguousarray(traj.vel.values)
    active = np.ascontiguousarray(traj.active.values)
    n_t = pos.shape[0]
    out_i = np.zeros((n_t, 4), np.int64)
    out_f = np.full((n_t, 4), np.nan)
    blocks = np.linspace(0, n_t, threads_for(pos.shape[1], n_t, threads) + 1).astype(np.int64)
    args = (float(radius), float(period))
    if len(blocks) == 2:
        _snapshots(pos, vel, active, *args, out_i, out_f)
    else:
        with ThreadPoolExecutor(max_workers=len(blocks) - 1) as pool:
            jobs = [pool.submit(_snapshots, pos[a:b], vel[a:b], active[a:b], *args,
                                out_i[a:b], out_f[a:b])
                    for a, b in itertools.pairwise(blocks)]  # fmt: skip
            for job in jobs:
                job.result()
    data = {k: ("time", out_i[:, c]) for c, k in enumerate(INT_METRICS)}
    data.update({k: ("time", out_f[:, c]) for c, k in enumerate(FLOAT_METRICS)})
    ds = xr.Dataset(data, coords={"time": traj.time})
    for k in ("min_distance", "nn_mean", "nn_max"):
        ds[k].attrs["units"] = "m"
    return ds
