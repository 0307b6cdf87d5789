"""Cell list against the all-pairs reference; union-find clusters against a BFS."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from skyflock.geometry.neighbors import build_grid, candidates, pairs_within, pairs_within_brute
from skyflock.metrics.graph import components


def _swarms(dim: int):
    n = st.integers(1, 150)
    return n.flatmap(lambda k: st.tuples(
        arrays(np.float64, (k, dim), elements=st.floats(-500, 500)),
        arrays(np.bool_, (k,)),
        st.floats(0.5, 300.0),
    ))  # fmt: skip


def _sorted(pairs):
    i, j, r = pairs
    order = np.lexsort((j, i))
    return i[order], j[order], r[order]


def _same(a, b):
    ia, ja, ra = _sorted(a)
    ib, jb, rb = _sorted(b)
    assert np.array_equal(ia, ib) and np.array_equal(ja, jb)
    np.testing.assert_allclose(ra, rb, rtol=1e-12)


@settings(max_examples=150, deadline=None)
@given(_swarms(2))
def test_pairs_within_matches_all_pairs_2d(case):
    pos, active, radius = case
    _same(pairs_within(pos, active, radius, 0.0), pairs_within_brute(pos, active, radius))


@settings(max_examples=100, deadline=None)
@given(_swarms(3))
def test_pairs_within_matches_all_pairs_3d(case):
    pos, active, radius = case
    _same(pairs_within(pos, active, radius, 0.0), pairs_within_brute(pos, active, radius))


def _boxed(dim: int):
    """Swarms in a periodic box [-L/2, L/2) with a radius below L/2."""
    n = st.integers(1, 150)
    return st.tuples(n, st.floats(1.0, 100.0), st.floats(0.01, 0.49)).flatmap(
        lambda c: st.tuples(
            arrays(np.float64, (c[0], dim), elements=st.floats(-0.5, 0.4999)).map(
                lambda p, L=c[1]: p * L
            ),
            arrays(np.bool_, (c[0],)),
            st.just(c[2] * c[1]),
            st.just(c[1]),
        )
    )


@settings(max_examples=150, deadline=None)
@given(_boxed(2))
def test_periodic_pairs_match_minimum_image_all_pairs_2d(case):
    pos, active, radius, box = case
    _same(pairs_within(pos, active, radius, box), pairs_within_brute(pos, active, radius, box))


@settings(max_examples=80, deadline=None)
@given(_boxed(3))
def test_periodic_pairs_match_minimum_image_all_pairs_3d(case):
    """x and y wrap, z does not."""
    pos, active, radius, box = case
    _same(pairs_within(pos, active, radius, box), pairs_within_brute(pos, active, radius, box))


def test_periodic_pairs_across_the_seam():
    box = 10.0
    pos = np.array([[-4.9, 0.0], [4.9, 0.0], [0.0, 4.95], [0.0, -4.95], [0.0, 0.0]])
    i, j, r = _sorted(pairs_within(pos, np.ones(5, np.bool_), 0.5, box))
    assert list(zip(i, j, strict=True)) == [(0, 1), (2, 3)]
    np.testing.assert_allclose(r, [0.2, 0.1], atol=1e-12)
    assert pairs_within(pos, np.ones(5, np.bool_), 0.5, 0.0)[0].size == 0


def test_clustered_and_spread_swarm():
    """Dense clumps far apart: the cell cap enlarges cells, results stay exact."""
    rng = np.random.default_rng(3)
    centres = rng.uniform(-1e6, 1e6, (20, 2))
    pos = (centres[:, None, :] + rng.normal(0, 5, (20, 50, 2))).reshape(-1, 2)
    active = rng.random(len(pos)) > 0.05
    _same(pairs_within(pos, active, 4.0, 0.0), pairs_within_brute(pos, active, 4.0))


def test_candidates_cover_the_radius():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 100, (400, 2))
    active = np.ones(400, np.bool_)
    grid = build_grid(pos, active, 7.0, 4 * 400 + 64, 0.0)
    out = np.empty(400, np.int64)
    for i in range(0, 400, 37):
        got = set(out[: candidates(pos[i], i, grid, out)].tolist())
        near = set(np.flatnonzero(np.linalg.norm(pos - pos[i], axis=1) <= 7.0).tolist()) - {i}
        assert near <= got
        assert i not in got


def _bfs_components(n, ii, jj):
    adj = [[] for _ in range(n)]
    for a, b in zip(ii, jj, strict=True):
        adj[a].append(b)
        adj[b].append(a)
    label = [-1] * n
    nxt = 0
    for s in range(n):
        if label[s] < 0:
            stack = [s]
            label[s] = nxt
            while stack:
                u = stack.pop()
                for v in adj[u]:
                    if label[v] < 0:
                        label[v] = nxt
                        stack.append(v)
            nxt += 1
    return np.array(label)


@settings(max_examples=100, deadline=None)
@given(_swarms(2))
def test_union_find_matches_bfs(case):
    pos, _, radius = case
    active = np.ones(len(pos), np.bool_)
    ii, jj, _ = pairs_within(pos, active, radius, 0.0)
    assert np.array_equal(components(len(pos), ii, jj), _bfs_components(len(pos), ii, jj))


def test_graph_metrics_match_brute_force():
    import xarray as xr

    from skyflock.metrics.graph import graph_metrics

    rng = np.random.default_rng(8)
    n_t, n = 6, 120
    pos = rng.uniform(0, 300, (n_t, n, 2))
    vel = rng.normal(0, 1, (n_t, n, 2))
    active = rng.random((n_t, n)) > 0.1
    traj = xr.Dataset(
        {"pos": (("time", "agent", "axis"), pos), "vel": (("time", "agent", "axis"), vel),
         "active": (("time", "agent"), active)},
        coords={"time": np.arange(n_t, dtype=float)},
    )  # fmt: skip
    radius = 25.0
    got = graph_metrics(traj, radius, 0.0)
    for t in range(n_t):
        idx = np.flatnonzero(active[t])
        p, v = pos[t, idx], vel[t, idx]
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        ii, jj = np.nonzero(np.triu(d <= radius, k=1))
        labels = _bfs_components(len(idx), ii, jj)
        sizes = np.bincount(labels)
        nn = d.min(axis=1)
        linked = nn <= radius
        u = v / np.linalg.norm(v, axis=1, keepdims=True)
        same = (labels[:, None] == labels[None]) & ~np.eye(len(idx), dtype=bool)
        corr = (u @ u.T)[same].mean()
        assert got.n_clusters[t] == sizes.size
        assert got.min_cluster_size[t] == sizes.min()
        assert got.largest_cluster[t] == sizes.max()
        assert got.n_disconnected[t] == (~linked).sum()
        assert float(got.min_distance[t]) == pytest.approx(nn.min())
        assert float(got.nn_mean[t]) == pytest.approx(nn[linked].mean())
        assert float(got.nn_max[t]) == pytest.approx(nn[linked].max())
        assert float(got.phi_corr_cluster[t]) == pytest.approx(corr)


@settings(max_examples=80, deadline=None)
@given(_swarms(2), st.integers(0, 7), st.booleans())
def test_candidate_slots_are_candidates_in_the_same_order(case, block, periodic):
    """``candidate_slots`` lists the grid positions of exactly ``candidates``' agents, in the
    same order, and ``slot_span`` holds every slot a block of the cell order can reach."""
    from skyflock.geometry.neighbors import candidate_slots, slot_span

    pos, active, radius = case
    period = 1200.0 if periodic else 0.0
    radius = min(radius, 0.45 * period) if periodic else radius
    grid = build_grid(pos, active, radius, 4 * len(pos) + 64, period)
    order = grid[4]
    bounds = np.linspace(0, len(order), 9).astype(np.int64)
    first, last = bounds[block], bounds[block + 1]
    lo, hi = slot_span(pos, grid, first, last)
    ids, slots = np.empty(len(pos), np.int64), np.empty(len(pos), np.int64)
    for t in range(first, last):
        i = order[t]
        c = candidates(pos[i], i, grid, ids)
        assert candidate_slots(pos[i], i, grid, slots) == c
        assert np.array_equal(order[slots[:c]], ids[:c])
        assert c == 0 or (lo <= slots[:c].min() and slots[:c].max() < hi)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e308])
@pytest.mark.parametrize("share", ["one", "all"])
def test_non_finite_positions_never_hang_the_cell_list(bad, share):
    """A controller's NaN once made build_grid's cell-growing loop spin forever; every agent
    still gets a cell, and the finite ones keep their pairs."""
    rng = np.random.default_rng(0)
    pos = rng.uniform(-50, 50, (40, 2))
    if share == "one":
        pos[7] = bad
    else:
        pos[:] = bad
    active = np.ones(40, bool)
    for period in (0.0, 200.0):
        grid = build_grid(pos, active, 10.0, 4 * 40 + 64, period)
        assert grid[4].shape[0] == 40  # every active agent is in a cell
        ii = pairs_within(pos, active, 10.0, period)[0]
        if share == "one" and period == 0.0:
            keep = np.arange(40) != 7
            assert len(ii) == len(pairs_within_brute(pos[keep], active[keep], 10.0)[0])
