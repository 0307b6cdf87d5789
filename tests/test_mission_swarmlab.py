"""Mission and SwarmLab metrics on synthetic trajectories with hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.metrics.mission import (
    centroid_arrival,
    centroid_distance,
    path_length,
    target_path_length,
    time_to_target,
    tracking_error,
)
from skyflock.metrics.order import phi_coll
from skyflock.metrics.swarmlab import connectivity, order, safety, union
from test_metrics import synthetic

TARGET_OVERRIDES = ('mission.kind="target"', "mission.target=[100.0, 0.0]", "mission.radius=5",
                    "mission.slowdown=5")  # fmt: skip


def marching(n_t=11, speed=10.0):
    """Three drones flying along +x at ``speed`` m/s, 1 s apart in time, 2 m apart in y."""
    t = np.arange(n_t, dtype=float)
    pos = np.zeros((n_t, 3, 2))
    pos[:, :, 0] = speed * t[:, None]
    pos[:, :, 1] = [-2.0, 0.0, 2.0]
    vel = np.zeros_like(pos)
    vel[..., 0] = speed
    return synthetic(pos, vel, overrides=TARGET_OVERRIDES)


def test_centroid_distance_and_time_to_target():
    traj = marching()
    np.testing.assert_allclose(centroid_distance(traj).values, np.abs(100.0 - 10.0 * np.arange(11)))
    # within R + d = 10 m: the outer drones (2 m off the axis) at x >= 90.2, i.e. t = 10 s
    assert time_to_target(traj, fraction=1.0) == 10.0
    assert time_to_target(traj, fraction=1.0, radius=15.0) == 9.0
    assert time_to_target(marching(n_t=5), fraction=0.5) is None


def test_centroid_arrival_and_tracking_error():
    traj = marching()  # the centroid is 100 - 10 t m from the target, R + d = 10 m
    assert centroid_arrival(traj) == 9.0
    assert centroid_arrival(traj, radius=35.0) == 7.0
    assert centroid_arrival(marching(n_t=5)) is None
    mean, share = tracking_error(traj)  # distances 100, 90, ..., 0: 9 of 11 beyond 10 m
    assert mean == pytest.approx(50.0) and share == pytest.approx(9 / 11)
    assert tracking_error(traj, radius=100.0)[1] == 0.0
    assert target_path_length(traj) == 0.0  # a static target


def test_a_flock_with_no_active_drone_has_no_centre():
    traj = marching()
    traj["active"].values[6:] = False  # every drone down from t = 6 s, at x = 60 m
    dist = centroid_distance(traj).values
    assert np.isnan(dist[6:]).all() and np.isfinite(dist[:6]).all()
    mean, share = tracking_error(traj)  # only the six records with drones: 100, 90, ..., 50
    assert mean == pytest.approx(75.0) and share == 1.0
    assert centroid_arrival(traj, radius=45.0) is None  # not "arrived" at the origin's centroid
    traj["active"].values[:] = False
    assert all(np.isnan(v) for v in tracking_error(traj))


def test_path_length_of_straight_flight():
    np.testing.assert_allclose(path_length(marching()).values, [100.0] * 3)


def test_union_and_connectivity():
    traj = marching()  # three drones 2 m apart, all within the 100 m range: a complete graph
    np.testing.assert_allclose(union(traj).values, 1.0)
    np.testing.assert_allclose(connectivity(traj).values, 3 / 3)  # complete graph: lambda2 = n
    pos = np.zeros((1, 3, 2))
    pos[0, :, 0] = [0.0, 90.0, 180.0]  # a path 0 - 1 - 2 (comm range 100 m)
    path = synthetic(pos, np.ones((1, 3, 2)))
    assert connectivity(path).values[0] == pytest.approx(1.0 / 3)
    pos[0, 2, 0] = 500.0  # drone 2 cut off: two components
    split = synthetic(pos, np.ones((1, 3, 2)))
    assert connectivity(split).values[0] == pytest.approx(0.0, abs=1e-12)
    assert union(split).values[0] == pytest.approx(0.5)


def test_order_and_safety_follow_their_definitions():
    traj = synthetic(np.zeros((3, 5, 2)), np.ones((3, 5, 2)), collision_steps=np.array([0, 10, 0]))
    np.testing.assert_allclose(order(traj).values, 1.0)
    np.testing.assert_allclose(safety(traj).values, 1.0 - phi_coll(traj).values)
    assert safety(traj).values[1] == pytest.approx(1.0 - 10 / (100 * 10))


def test_mission_metrics_need_a_target():
    with pytest.raises(ValueError, match="no target"):
        centroid_distance(synthetic(np.zeros((2, 3, 2)), np.ones((2, 3, 2))))
