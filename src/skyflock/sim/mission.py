"""Moving targets as paths in time: a waypoint route, and the random waypoint model
(Johnson and Maltz 1996).

A target starts at a uniform random point of the region (or at ``mission.start``), picks a
uniform random waypoint and a uniform random speed in [v_min, v_max], flies there in a
straight line, pauses, and repeats. The path is drawn up front from its own named stream,
so it does not depend on the flock. ``track_target`` writes the target's position and
velocity at time t into the mission array before each refresh (DESIGN section 1: moving
targets the flock tracks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from skyflock import rng as streams
from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.sim.state import Var

STATE = (Var("informed", ("N",), np.bool_, None, "the drone knows the mission's target"),)


def informed_flags(sc: Scenario) -> np.ndarray:
    """(N,) bool: which drones know the mission's target (all unless known_by = informed)."""
    m, n = sc.mission, sc.swarm.count
    if m.known_by == "all":
        return np.ones(n, dtype=np.bool_)
    flags = np.zeros(n, dtype=np.bool_)
    flags[streams.pick_agents(sc.run.seed, n, m.informed_fraction, m.informed_count,
                              m.informed_selection)] = True  # fmt: skip
    return flags


def initial_values(sc: Scenario, model, z, made) -> dict[str, np.ndarray]:
    return {"informed": informed_flags(sc)}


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
    start=None,
) -> Path:
    """A random-waypoint path covering at least ``duration`` seconds.

    Args:
        rng: the target's own stream.
        low, high: (D,) corners of the box the waypoints are drawn from, in m.
        v_min, v_max: speed range in m/s (0 < v_min <= v_max), uniform per leg.
        pause: time spent at each waypoint, in s (>= 0).
        duration: time the path must cover, in s.
        start: (D,) the first waypoint in m, or None to draw it like the others (the first
            draw is made either way, so the rest of the path does not depend on ``start``).
    """
    if not 0 < v_min <= v_max:
        raise ValueError(f"need 0 < v_min <= v_max, got {v_min}, {v_max}")
    low, high = np.asarray(low, float), np.asarray(high, float)
    first = rng.uniform(low, high)
    times, points = [0.0], [first if start is None else np.asarray(start, float)]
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


def route(points, speed: float, pause: float) -> Path:
    """The ordered waypoint route flown at ``speed`` (m/s), waiting ``pause`` s at each.

    Starts at the first point at t = 0 and stays at the last one.
    """
    points = np.asarray(points, dtype=float)
    times, knots = [0.0], [points[0]]
    for nxt in points[1:]:
        if pause > 0:
            times.append(times[-1] + pause)
            knots.append(knots[-1])
        times.append(times[-1] + np.linalg.norm(nxt - knots[-1]) / speed)
        knots.append(nxt)
    return Path(np.array(times), np.array(knots))


def target_path(sc: Scenario) -> Path | None:
    """The mission's target as a path: one knot for a static target, None without one."""
    m = sc.mission
    if m.kind == "target":
        return Path(np.zeros(1), np.asarray([m.target], dtype=float))
    if m.kind == "waypoints":
        return route(m.waypoints, m.target_speed, m.pause)
    if m.kind == "random_waypoint":
        gen = streams.stream(sc.run.seed, "target")
        return random_waypoint(gen, m.region_low, m.region_high, m.speed_min, m.speed_max,
                               m.pause, sc.run.duration, m.start or None)  # fmt: skip
    return None


class Target(NamedTuple):
    """Parameters of the target stage: the mission's target path, drawn up front."""

    dt: float  # s, integration step
    times: np.ndarray  # (K,) s, knots of the piecewise-linear path; K = 0 without a target
    points: np.ndarray  # (K, D) m, the target's position at each knot


def params(sc: Scenario) -> Target:
    """The :class:`Target` of a scenario: its path's knots (none without a target)."""
    path = target_path(sc)
    if path is None:
        return Target(sc.run.dt, np.zeros(0), np.zeros((0, sc.run.dims)))
    return Target(sc.run.dt, np.ascontiguousarray(path.times, dtype=np.float64),
                  np.ascontiguousarray(path.points, dtype=np.float64))  # fmt: skip


@kernel
def track_target(p, mission, k):
    """Stage of step k (at a refresh, for a path of more than one knot): write the target's
    position (m) and velocity (m/s) at t = k dt into mission[3:9]. ``p``: :class:`Target`
    with at least one knot."""
    times, points, t = p.times, p.points, k * p.dt
    dim = points.shape[1]
    last = times.shape[0] - 1
    seg = min(max(np.searchsorted(times, t, side="right") - 1, 0), last)
    for a in range(dim):
        if seg == last:
            mission[3 + a] = points[last, a]
            mission[6 + a] = 0.0
        else:
            span = times[seg + 1] - times[seg]
            slope = (points[seg + 1, a] - points[seg, a]) / span if span > 0 else 0.0
            mission[3 + a] = points[seg, a] + slope * (t - times[seg])
            mission[6 + a] = slope
