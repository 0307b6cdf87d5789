"""Per-snapshot metrics at any N: the fast kernels against brute-force references, and a
fixed-seed regression of every per-time series and summary value.

The reference values in ``tests/data/metrics_regression.json`` were written by the metrics
code before issue 13 (cell-list scan in agent order, numpy order parameters) for the
scenarios below; the current code must give the same numbers to 1e-12 (relative, absolute
for values near 0). Regenerate them only after an intended change of a metric, with
``python tests/test_metrics_scale.py``, and say why in the commit message.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.geometry.neighbors import pairs_within_brute
from skyflock.metrics.graph import graph_metrics
from skyflock.metrics.order import SHAPES, heading_sums, outside_sums

REFERENCE = Path(__file__).parent / "data" / "metrics_regression.json"
TOL = 1e-12

# name: (preset, overrides); fixed seeds (the presets'), the metrics at every record
SCENARIOS = {
    "tiny": ("tiny", []),
    "default_120s": ("default", ["run.duration=120"]),
    "dense_1000": ("default", ["swarm.count=1000", "swarm.extent=400", "run.duration=10"]),
    "periodic": ("tiny", ['arena.shape="periodic"', "arena.size=120", "comms.range=40"]),
    "three_d": ("tiny", ["run.dims=3", 'arena.shape="none"']),
    "crash_battery": ("tiny", ['vehicle.collisions="crash"', 'vehicle.power_model="rotary_wing"',
                               "vehicle.battery_energy=4000", "vehicle.battery_reserve=1000",
                               "swarm.min_separation=3", "swarm.extent=30",
                               "controller.p_rep=0.02"]),
    "tracking": ("tracking", ["run.duration=60"]),
    "olfati2006": ("olfati2006", ["run.duration=20"]),
}  # fmt: skip


@st.composite
def snapshots(draw, most: int = 60):
    """(pos (T, N, D), vel, active, radius, period): a few records of a swarm in open space
    or in a periodic box (x and y in [-L/2, L/2), z open), some drones at rest."""
    n_t, n, dim = draw(st.integers(1, 3)), draw(st.integers(0, most)), draw(st.sampled_from([2, 3]))
    period = draw(st.sampled_from([0.0, 60.0, 200.0]))
    half = period / 2 if period else 150.0
    pos = draw(arrays(np.float64, (n_t, n, dim), elements=st.floats(-half, half, exclude_max=True)))
    vel = draw(arrays(np.float64, (n_t, n, dim), elements=st.sampled_from([0.0, -1.5, 0.3, 2.0])))
    active = draw(arrays(np.bool_, (n_t, n)))
    radius = draw(st.floats(0.5, 0.49 * period if period else 120.0))
    return pos, vel, active, radius, period


def as_trajectory(pos, vel, active) -> xr.Dataset:
    return xr.Dataset(
        {"pos": (("time", "agent", "axis"), pos), "vel": (("time", "agent", "axis"), vel),
         "active": (("time", "agent"), active)},
        coords={"time": np.arange(pos.shape[0], dtype=float)},
    )  # fmt: skip


def brute_graph(pos, vel, active, radius, period) -> dict:
    """graph_metrics of one record from all pairs (O(N^2)) and scipy's components."""
    idx = np.flatnonzero(active)
    ii, jj, rr = pairs_within_brute(pos, active, radius, period)
    rank = np.full(len(pos), -1)
    rank[idx] = np.arange(idx.size)
    a, b = rank[ii], rank[jj]
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(idx.size, idx.size))
    n_comp, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels, minlength=n_comp)
    nn = np.full(idx.size, np.inf)
    np.minimum.at(nn, a, rr)
    np.minimum.at(nn, b, rr)
    linked = np.isfinite(nn)
    speed = np.linalg.norm(vel[idx], axis=1)
    u = np.divide(vel[idx], speed[:, None], out=np.zeros_like(vel[idx]), where=speed[:, None] > 0)
    same = (labels[:, None] == labels[None]) & ~np.eye(idx.size, dtype=bool)
    same &= (speed[:, None] > 0) & (speed[None] > 0)
    return {
        "n_clusters": n_comp,
        "min_cluster_size": sizes.min() if idx.size else 0,
        "largest_cluster": sizes.max() if idx.size else 0,
        "n_disconnected": int((~linked).sum()),
        "phi_corr_cluster": (u @ u.T)[same].mean() if same.any() else np.nan,
        "min_distance": rr.min() if rr.size else np.nan,
        "nn_mean": nn[linked].mean() if linked.any() else np.nan,
        "nn_max": nn[linked].max() if linked.any() else np.nan,
    }


@settings(max_examples=150, deadline=None)
@given(snapshots())
def test_graph_metrics_match_all_pairs(case):
    """The cell-order scan against all pairs, in open space and in periodic boxes, 2-D and
    3-D, with inactive drones and drones at rest: counts exact, distances to 1e-12."""
    pos, vel, active, radius, period = case
    got = graph_metrics(as_trajectory(pos, vel, active), radius, period)
    for t in range(pos.shape[0]):
        want = brute_graph(pos[t], vel[t], active[t], radius, period)
        for k in ("n_clusters", "min_cluster_size", "largest_cluster", "n_disconnected"):
            assert int(got[k][t]) == want[k], k
        for k in ("min_distance", "nn_mean", "nn_max"):
            assert float(got[k][t]) == pytest.approx(want[k], rel=1e-12, nan_ok=True), k
        assert float(got["phi_corr_cluster"][t]) == pytest.approx(
            want["phi_corr_cluster"], rel=1e-9, abs=1e-12, nan_ok=True
        )


@settings(max_examples=30, deadline=None)
@given(snapshots(most=120), st.integers(2, 5))
def test_threads_do_not_change_the_graph_metrics(case, threads):
    pos, vel, active, radius, period = case
    traj = as_trajectory(pos, vel, active)
    one = graph_metrics(traj, radius, period, threads=1)
    many = graph_metrics(traj, radius, period, threads=threads)
    assert one.identical(many)


@settings(max_examples=100, deadline=None)
@given(snapshots())
def test_heading_sums_match_numpy(case):
    _, vel, active, _, _ = case
    count, moving, speed, unit = heading_sums(vel, active)
    norm = np.linalg.norm(vel, axis=-1)
    u = np.divide(vel, norm[..., None], out=np.zeros_like(vel), where=norm[..., None] > 0)
    np.testing.assert_array_equal(count, active.sum(axis=1))
    np.testing.assert_array_equal(moving, (active & (norm > 0)).sum(axis=1))
    np.testing.assert_allclose(speed, (norm * active).sum(axis=1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(unit, (u * active[..., None]).sum(axis=1), rtol=1e-12, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(snapshots(), st.sampled_from(["square", "circle", "none", "periodic"]),
       st.floats(10.0, 400.0))  # fmt: skip
def test_outside_sums_match_the_distance_to_the_arena(case, shape, size):
    """The distance outside a square is to its nearest point (corners included)."""
    pos, _, active, _, _ = case
    half = size / 2
    xy = pos[..., :2]
    if shape == "square":
        nearest = np.clip(xy, -half, half)
        dist = np.linalg.norm(xy - nearest, axis=-1)
    elif shape == "circle":
        dist = np.maximum(np.linalg.norm(xy, axis=-1) - half, 0.0)
    else:
        dist = np.zeros(xy.shape[:-1])
    got = outside_sums(pos, active, SHAPES.get(shape, 0), half)
    np.testing.assert_allclose(got, (dist * active).sum(axis=1), rtol=1e-12, atol=1e-9)


def metric_values(name: str) -> dict:
    """Every per-time series ``add_time_series`` adds and the summary, of one scenario."""
    from skyflock.metrics import add_time_series, summary

    preset, overrides = SCENARIOS[name]
    traj = simulate(load_scenario(preset, overrides), metrics=False, threads=1)
    full = add_time_series(traj)
    added = sorted(set(full.data_vars) - set(traj.data_vars))
    series = {k: full[k].values.astype(float).tolist() for k in added}
    return {"series": series, "summary": {k: float(v) for k, v in summary(full).items()}}


def close(got: float, want: float) -> bool:
    if math.isnan(want):
        return math.isnan(got)
    return abs(got - want) <= TOL * max(1.0, abs(want))


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_metrics_equal_the_recorded_values(name):
    want = json.loads(REFERENCE.read_text())[name]
    got = metric_values(name)
    assert sorted(got["series"]) == sorted(want["series"])
    for k, values in want["series"].items():
        bad = [t for t, (a, b) in enumerate(zip(got["series"][k], values, strict=True))
               if not close(a, b)]  # fmt: skip
        assert not bad, f"{k} differs at records {bad[:5]}"
    assert set(want["summary"]) <= set(got["summary"])  # later metrics may be added
    bad = {k: (got["summary"][k], v) for k, v in want["summary"].items()
           if not close(got["summary"][k], v)}  # fmt: skip
    assert not bad, bad


if __name__ == "__main__":
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps({k: metric_values(k) for k in SCENARIOS}, indent=1) + "\n")
    print(f"written: {REFERENCE}")
