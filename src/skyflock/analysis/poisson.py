"""Neighbours within range: the paper's Poisson model (Eq. 1), the exact expectation with
borders, and neighbour counts of uniform placement and of random waypoint motion.

Uniform: N points in an L x L square. The paper's model is Poisson with mean
rho pi r^2, rho = (N - 1) / L^2, which ignores the border. The exact mean is
(N - 1) P(|X - Y| <= r) with, for r <= L,
P = pi r^2 / L^2 - 8 r^3 / (3 L^3) + r^4 / (2 L^4)
(two independent uniform points in a square). Random waypoint: N independent walkers in the
same square, sampled at late times; their stationary density peaks in the centre, so the
neighbour count exceeds the uniform expectation. The ``poisson`` experiment compares them.
"""

from __future__ import annotations

import math

import numpy as np

from skyflock import rng
from skyflock.geometry.neighbors import pairs_within
from skyflock.sim.mission import random_waypoint

SIDE, RANGE = 1000.0, 100.0  # m


def pair_probability(r: float, side: float) -> float:
    """P(|X - Y| <= r) for X, Y uniform in a square of side ``side`` (r <= side)."""
    a = r / side
    return math.pi * a * a - 8.0 * a**3 / 3.0 + a**4 / 2.0


def counts(pos: np.ndarray, radius: float) -> np.ndarray:
    """(N,) number of other points within ``radius`` of each point."""
    ii, jj, _ = pairs_within(pos, np.ones(len(pos), np.bool_), radius, 0.0)
    return np.bincount(np.concatenate([ii, jj]), minlength=len(pos))


def uniform_counts(n: int, samples: int, seed: int) -> np.ndarray:
    gen = rng.stream(seed, "poisson_uniform")
    return np.concatenate([counts(gen.uniform(0, SIDE, (n, 2)), RANGE) for _ in range(samples)])


def waypoint_counts(n: int, samples: int, seed: int, horizon: float = 20000.0) -> np.ndarray:
    """Counts among n random-waypoint walkers (speeds 1-5 m/s, no pause) at ``samples``
    times spread over the second half of ``horizon`` seconds (past the initial transient)."""
    gen = rng.stream(seed, "poisson_waypoint")
    paths = [random_waypoint(gen, (0, 0), (SIDE, SIDE), 1.0, 5.0, 0.0, horizon) for _ in range(n)]
    times = np.linspace(0.5 * horizon, horizon, samples)
    positions = np.stack([p.position(times) for p in paths], axis=1)  # (samples, n, 2)
    return np.concatenate([counts(positions[k], RANGE) for k in range(samples)])
