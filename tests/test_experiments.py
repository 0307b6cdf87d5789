"""Experiments: properties of their data, not just that files exist."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from skyflock.experiments import REGISTRY
from skyflock.experiments.delay import delay_margin, simulate_consensus
from skyflock.experiments.poisson import (
    RANGE,
    SIDE,
    pair_probability,
    uniform_counts,
    waypoint_counts,
)


def ring(n: int) -> np.ndarray:
    lap = 2.0 * np.eye(n)
    for i in range(n):
        lap[i, (i + 1) % n] = lap[i, (i - 1) % n] = -1.0
    return lap


def test_consensus_convergence_flips_at_the_analytic_margin():
    lap = ring(10)  # lambda_max = 4: tau* = pi / 8 s
    margin = delay_margin(lap)
    assert margin == pytest.approx(math.pi / 8)
    x0 = np.random.default_rng(1).normal(size=10)
    below = simulate_consensus(lap, 0.95 * margin, 200 * margin, x0)[1]
    above = simulate_consensus(lap, 1.05 * margin, 200 * margin, x0)[1]
    assert below[-1] < 1e-3 * below[0]
    assert above[-1] > 10 * above[0]


def test_delay_margin_experiment(tmp_path):
    result = REGISTRY["delay_margin"].run(tmp_path, quick=True)
    table = pd.read_csv(result.data["runs"])
    assert list(table["converges"]) == [True, True, False]
    assert all(p.exists() for p in result.figures)


def test_pair_probability_in_a_square_matches_monte_carlo():
    gen = np.random.default_rng(3)
    a, b = gen.uniform(0, 1, (2, 400_000, 2))
    hits = (np.linalg.norm(a - b, axis=1) <= 0.3).mean()
    assert pair_probability(0.3, 1.0) == pytest.approx(hits, abs=4 * math.sqrt(hits / 4e5))


def test_measured_neighbours_match_the_exact_mean_and_waypoints_crowd_the_centre():
    n, samples = 200, 60
    per_sample = uniform_counts(n, samples, 7).reshape(samples, n).mean(axis=1)
    exact = (n - 1) * pair_probability(RANGE, SIDE)
    se = per_sample.std(ddof=1) / math.sqrt(samples)
    assert abs(per_sample.mean() - exact) < 4 * se
    eq1 = (n - 1) / SIDE**2 * math.pi * RANGE**2
    assert eq1 - exact > 8 * se  # the border matters: Eq. 1 overestimates
    assert waypoint_counts(n, 20, 8).mean() > exact * 1.2  # not uniform


@pytest.mark.slow
def test_vicsek_transition_quick(tmp_path):
    result = REGISTRY["vicsek_transition"].run(tmp_path, quick=True, workers=2)
    table = pd.read_csv(result.data["order"])
    for _, part in table.groupby("N"):
        order = part.sort_values("eta")["v_a"].to_numpy()
        assert np.all(np.diff(order) < 0)  # monotone decrease
        assert order[0] > 0.9 and order[-1] < 0.4  # ordered and disordered ends
    assert len(result.figures) == 2
