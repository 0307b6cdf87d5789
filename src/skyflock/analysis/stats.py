"""Uncertainty from replicate seeds: intervals for shares, means, contrasts and censored times.

Every effect the experiments state carries a 95 % interval computed here:

- a share of runs (collapsed, arrived, off target): the Wilson score interval;
- a difference of means, or a difference of differences (an interaction), over independent
  groups of seeds: the contrast sum_k w_k mean_k with Welch's standard error
  sqrt(sum_k w_k^2 s_k^2 / n_k) and Welch-Satterthwaite degrees of freedom (Student t);
- a time that some runs never reach (arrival, censored at the run's duration): the
  Kaplan-Meier median, and a percentile bootstrap interval over the runs for a difference of
  such medians. A censored run is never averaged in as its cap.

All functions are pure; the bootstrap takes its generator from a fixed seed, so a page built
twice from the same data reads the same.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

LEVEL = 0.95
BOOTSTRAP = 2000  # resamples for a difference of Kaplan-Meier medians
BOOTSTRAP_SEED = 20


@dataclass(frozen=True)
class Estimate:
    """A value with its 95 % interval (lo, hi); ``n`` runs behind it; ``method`` names how
    the interval was found ("t", "wilson", "bootstrap", or "none" with too few runs)."""

    value: float
    lo: float
    hi: float
    n: int
    method: str

    @property
    def shown(self) -> bool:
        """The interval excludes 0 (the effect is shown at the 95 % level)."""
        return bool(self.lo > 0 or self.hi < 0)

    def text(self, fmt: str = "{:+.0f}", unit: str = "") -> str:
        """'+113 s (95 % CI +90 to +136)', or the value alone when there is no interval."""
        unit = f" {unit}" if unit else ""
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)):
            return f"{fmt.format(self.value)}{unit} (no interval: {self.n} runs)"
        return (f"{fmt.format(self.value)}{unit} (95 % CI {fmt.format(self.lo)} to "
                f"{fmt.format(self.hi)})")  # fmt: skip


def wilson(k: int, n: int, level: float = LEVEL) -> Estimate:
    """The share k/n with its Wilson score interval (NaN for n = 0)."""
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, 0, "wilson")
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + level / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return Estimate(p, max(0.0, centre - half), min(1.0, centre + half), n, "wilson")


def contrast(groups: Sequence[Sequence[float]], weights: Sequence[float],
             level: float = LEVEL) -> Estimate:  # fmt: skip
    """sum_k w_k mean(groups[k]) with a Welch t interval (independent groups of runs).

    Needs at least two values in every group with a nonzero weight for an interval; a group
    without any value gives NaN. Equal values in every group give a zero-width interval.
    """
    from scipy.stats import t as student

    arrays = [np.asarray(g, float) for g in groups]
    n_total = int(sum(a.size for a in arrays))
    if any(a.size == 0 for a, w in zip(arrays, weights, strict=True) if w):
        return Estimate(math.nan, math.nan, math.nan, n_total, "t")
    value = float(sum(w * a.mean() for a, w in zip(arrays, weights, strict=True)))
    if any(a.size < 2 for a, w in zip(arrays, weights, strict=True) if w):
        return Estimate(value, math.nan, math.nan, n_total, "none")
    parts = [w * w * a.var(ddof=1) / a.size for a, w in zip(arrays, weights, strict=True) if w]
    variance = float(sum(parts))
    if variance == 0.0:
        return Estimate(value, value, value, n_total, "t")
    dof = variance**2 / sum(p * p / (a.size - 1) for p, a in
                            zip(parts, [a for a, w in zip(arrays, weights, strict=True) if w],
                                strict=True))  # fmt: skip
    half = float(student.ppf(0.5 + level / 2, dof)) * math.sqrt(variance)
    return Estimate(value, value - half, value + half, n_total, "t")


def mean_interval(values: Sequence[float], level: float = LEVEL) -> Estimate:
    """The mean with its t interval."""
    return contrast([values], [1.0], level)


def difference(a: Sequence[float], b: Sequence[float], level: float = LEVEL) -> Estimate:
    """mean(b) - mean(a), Welch t interval."""
    return contrast([a, b], [-1.0, 1.0], level)


def interaction(a0: Sequence[float], a1: Sequence[float], b0: Sequence[float],
                b1: Sequence[float], level: float = LEVEL) -> Estimate:  # fmt: skip
    """(mean b1 - mean b0) - (mean a1 - mean a0): how much the effect of the second factor
    (0 -> 1) changes from level a to level b of the first; Welch t interval."""
    return contrast([a0, a1, b0, b1], [1.0, -1.0, -1.0, 1.0], level)


def kaplan_meier(times: Sequence[float], arrived: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """Kaplan-Meier survival S(t) of "not arrived yet": event times and S just after each.

    ``times`` holds the arrival time of the runs that arrived and the censoring time (the
    run's duration) of those that did not (``arrived`` False).
    """
    t = np.asarray(times, float)
    e = np.asarray(arrived, bool)
    events = np.unique(t[e])
    survival, s = [], 1.0
    for u in events:
        at_risk = int((t >= u).sum())
        s *= 1.0 - int(((t == u) & e).sum()) / at_risk
        survival.append(s)
    return events, np.array(survival)


def km_median(times: Sequence[float], arrived: Sequence[bool]) -> float:
    """The Kaplan-Meier median: the first event time with S <= 1/2; NaN when more than half
    of the runs never arrive (the median is then beyond the censoring time)."""
    events, survival = kaplan_meier(times, arrived)
    below = np.flatnonzero(survival <= 0.5 + 1e-12)
    return float(events[below[0]]) if below.size else math.nan


def median_difference(a_times, a_arrived, b_times, b_arrived, level: float = LEVEL) -> Estimate:
    """KM median of b minus KM median of a, with a percentile bootstrap interval over the runs
    of each group (resamples where a median is not reached are dropped and make the interval
    NaN if they are more than 2.5 % of them)."""
    a_t, a_e = np.asarray(a_times, float), np.asarray(a_arrived, bool)
    b_t, b_e = np.asarray(b_times, float), np.asarray(b_arrived, bool)
    value = km_median(b_t, b_e) - km_median(a_t, a_e)
    n = a_t.size + b_t.size
    if a_t.size < 2 or b_t.size < 2:
        return Estimate(value, math.nan, math.nan, n, "none")
    gen = np.random.default_rng(BOOTSTRAP_SEED)
    draws = []
    for _ in range(BOOTSTRAP):
        i = gen.integers(0, a_t.size, a_t.size)
        j = gen.integers(0, b_t.size, b_t.size)
        draws.append(km_median(b_t[j], b_e[j]) - km_median(a_t[i], a_e[i]))
    draws = np.array(draws)
    finite = draws[np.isfinite(draws)]
    if finite.size < (1 - (1 - level) / 2) * BOOTSTRAP:
        return Estimate(value, math.nan, math.nan, n, "bootstrap")
    lo, hi = np.quantile(finite, [(1 - level) / 2, (1 + level) / 2])
    return Estimate(value, float(lo), float(hi), n, "bootstrap")
