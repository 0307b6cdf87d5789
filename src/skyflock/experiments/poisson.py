"""``poisson``: neighbours within range against the paper's Poisson model (Eq. 1) and the
exact expectation with borders, for uniform placement and for random waypoint motion.

Uniform: N points in an L x L square. The paper's model is Poisson with mean
rho pi r^2, rho = (N - 1) / L^2, which ignores the border. The exact mean is
(N - 1) P(|X - Y| <= r) with, for r <= L,
P = pi r^2 / L^2 - 8 r^3 / (3 L^3) + r^4 / (2 L^4)
(two independent uniform points in a square). Random waypoint: N independent walkers in the
same square, sampled at late times; their stationary density peaks in the centre, so the
neighbour count exceeds the uniform expectation.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import rng
from skyflock.experiments.base import Result, experiment, figure, save_figure, save_table
from skyflock.sim.mission import random_waypoint
from skyflock.sim.neighbors import pairs_within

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


@experiment("poisson", "Neighbours in range: Poisson model (Eq. 1), exact with borders, RWP")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    from scipy.stats import poisson as poisson_law

    n, samples = (200, 40) if quick else (200, 400)
    result = Result("poisson")
    uniform, moving = uniform_counts(n, samples, 1), waypoint_counts(n, samples, 2)
    lam = (n - 1) / SIDE**2 * math.pi * RANGE**2
    exact = (n - 1) * pair_probability(RANGE, SIDE)
    k = np.arange(0, max(uniform.max(), moving.max()) + 1)
    table = pd.DataFrame({
        "k": k,
        "uniform": np.bincount(uniform, minlength=k.size) / uniform.size,
        "random_waypoint": np.bincount(moving, minlength=k.size) / moving.size,
        "poisson_eq1": poisson_law.pmf(k, lam),
        "poisson_exact_mean": poisson_law.pmf(k, exact),
    })  # fmt: skip
    save_table(result, out, "distribution", table)
    means = pd.DataFrame({"quantity": ["Eq. 1 mean rho pi r^2", "exact mean with borders",
                                       "measured, uniform", "measured, random waypoint"],
                          "value": [lam, exact, uniform.mean(), moving.mean()]})  # fmt: skip
    save_table(result, out, "means", means)
    fig, ax = figure()
    ax.bar(k - 0.2, table["uniform"], 0.4, label="measured, uniform placement")
    ax.bar(k + 0.2, table["random_waypoint"], 0.4, label="measured, random waypoint")
    ax.plot(k, table["poisson_eq1"], "k-", label=f"Poisson, Eq. 1 (mean {lam:.2f})")
    ax.plot(k, table["poisson_exact_mean"], "r--", label=f"Poisson, exact mean {exact:.2f}")
    ax.set_xlabel(f"neighbours within {RANGE:.0f} m")
    ax.set_ylabel("probability")
    ax.set_title(f"{n} drones in a {SIDE:.0f} m square")
    ax.legend()
    save_figure(result, out, fig)
    result.finding = (
        f"Eq. 1 predicts a mean of {lam:.2f} neighbours; the border lowers the "
        f"exact mean to {exact:.2f}, and uniform placement measures "
        f"{uniform.mean():.2f}. Random waypoint motion is not uniform (denser in "
        f"the centre): {moving.mean():.2f}."
    )
    return result
