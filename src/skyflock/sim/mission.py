"""Moving targets: the random waypoint model (Johnson and Maltz 1996), as a path in time.

A target starts at a uniform random point of the region, picks a uniform random waypoint
and a uniform random speed in [v_min, v_max], flies there in a straight line, pauses, and
repeats. The path is drawn up front from its own named stream, so it does not depend on
the flock. (Tracking it inside the time loop is issue #3 work still to do.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Path:
    """Piecewise-linear target path: ``times`` (K,) in s, ``points`` (K, D) in m."""

    times: np.ndarray
    points: np.ndarray

    def position(self, t) -> np.ndarray:
        """Target position(s) at time(s) ``t`` (s); constant after the last knot."""
        t = np.asarray(t, dtype=float)
        return np.stack(
            [np.interp(t, self.times, self.points[:, a]) for a in range(self.points.shape[1])],
            axis=-1,
        )


def random_waypoint(
    rng: np.random.Generator,
    low,
    high,
    v_min: float,
    v_max: float,
    pause: float,
    duration: float,
) -> Path:
    """A random-waypoint path covering at least ``duration`` seconds.

    Args:
        rng: the target's own stream.
        low, high: (D,) corners of the box the waypoints are drawn from, in m.
        v_min, v_max: speed range in m/s (0 < v_min <= v_max), uniform per leg.
        pause: time spent at each waypoint, in s (>= 0).
        duration: time the path must cover, in s.
    """
    if not 0 < v_min <= v_max:
        raise ValueError(f"need 0 < v_min <= v_max, got {v_min}, {v_max}")
    low, high = np.asarray(low, float), np.asarray(high, float)
    times, points = [0.0], [rng.uniform(low, high)]
    while times[-1] < duration:
        nxt = rng.uniform(low, high)
        speed = rng.uniform(v_min, v_max)
        times.append(times[-1] + np.linalg.norm(nxt - points[-1]) / speed)
        points.append(nxt)
        if pause > 0:
            times.append(times[-1] + pause)
            points.append(nxt)
    return Path(np.array(times), np.array(points))


def mean_speed_no_pause(v_min: float, v_max: float) -> float:
    """Time-average speed without pauses: 1 / E[1/v] = (v_max - v_min) / ln(v_max / v_min).

    Each leg's length is independent of its speed, so time-averaging weights legs by L/v.
    """
    return v_min if v_max == v_min else (v_max - v_min) / np.log(v_max / v_min)
