"""Random waypoint targets: uniform waypoints and the closed-form time-average speed."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock import rng
from skyflock.sim.mission import mean_speed_no_pause, random_waypoint


def test_waypoints_are_uniform_in_the_region():
    path = random_waypoint(rng.stream(0, "target"), [0, 0], [100, 50], 1.0, 3.0, 0.0, 2e5)
    pts = path.points
    assert pts[:, 0].min() >= 0 and pts[:, 0].max() <= 100
    assert pts[:, 1].min() >= 0 and pts[:, 1].max() <= 50
    counts = np.histogram2d(pts[:, 0], pts[:, 1], bins=4, range=[[0, 100], [0, 50]])[0].ravel()
    expected = len(pts) / 16
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 37.7  # chi-square, 15 dof, p = 0.001


@pytest.mark.parametrize("v_min, v_max", [(0.5, 4.0), (1.0, 3.0), (2.0, 2.0)])
def test_time_average_speed_matches_the_closed_form(v_min, v_max):
    duration = 2e5
    path = random_waypoint(rng.stream(1, "target"), [0, 0], [200, 200], v_min, v_max, 0.0,
                           duration)  # fmt: skip
    t = np.linspace(0.0, duration, 400_001)
    travelled = np.linalg.norm(np.diff(path.position(t), axis=0), axis=1).sum()
    assert travelled / duration == pytest.approx(mean_speed_no_pause(v_min, v_max), rel=0.02)


def test_pauses_hold_the_target_still_and_positions_interpolate():
    path = random_waypoint(rng.stream(2, "target"), [0, 0], [10, 10], 1.0, 1.0, 5.0, 100.0)
    arrive = path.times[1]
    np.testing.assert_allclose(path.position(arrive + 2.5), path.points[1])
    half = 0.5 * arrive
    np.testing.assert_allclose(path.position(half), 0.5 * (path.points[0] + path.points[1]))
    with pytest.raises(ValueError):
        random_waypoint(rng.stream(2, "target"), [0, 0], [1, 1], 0.0, 1.0, 0.0, 10.0)


def test_a_given_start_moves_only_the_first_waypoint():
    args = ([-100.0, -100.0], [100.0, 100.0], 1.0, 2.0, 0.0, 300.0)
    free = random_waypoint(rng.stream(3, "target"), *args)
    fixed = random_waypoint(rng.stream(3, "target"), *args, start=[5.0, -7.0])
    np.testing.assert_array_equal(fixed.points[0], [5.0, -7.0])
    # the same later waypoints (the path may end one leg earlier or later: legs differ)
    np.testing.assert_array_equal(fixed.points[1:4], free.points[1:4])
    assert fixed.times[1] != free.times[1]  # the first leg has another length
