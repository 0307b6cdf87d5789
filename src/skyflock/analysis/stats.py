"""Uncertainty from replicate seeds: intervals for shares, means, contrasts and censored times.

Every effect the experiments state carries a 95 % interval computed here:

- a share of runs (collapsed, arrived, off target): the Wilson score interval;
- a difference of means, or a difference of differences (an interaction), over independent
  groups of seeds: the contrast sum_k w_k mean_k with Welch's standard error
  sqrt(sum_k w_k^2 s_k^2 / n_k) and Welch-Satterthwaite degrees of freedom (Student t);
- a time that some runs never reach (arrival, censored at the run's duration): the
  Kaplan-Meier median, and a percentile bootstrap interval over the runs for a contrast of
  such medians (``censored_contrast``; a median beyond the run counts as the run's duration,
  a bound, and is marked so). A censored run is never averaged in as its cap;
- a difference of two shares: Newcombe's hybrid score interval.

All functions are pure; the bootstrap takes its generator from a fixed seed, so a page built
twice from the same data reads the same.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

LEVEL = 0.95
BOOTSTRAP = 2000  # resamples for a contrast of Kaplan-Meier medians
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
        bound = "; a median beyond the run counted at its end" if "bound" in self.method else ""
        return (f"{fmt.format(self.value)}{unit} (95 % CI {fmt.format(self.lo)} to "
                f"{fmt.format(self.hi)}{bound})")  # fmt: skip


def wilson(k: int, n: int, level: float = LEVEL) -> Estimate:
    """The share k/n with its Wilson score interval (NaN for n = 0); the interval holds k/n
    exactly (at k = 0 or n the formula misses it by an ulp)."""
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, 0, "wilson")
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + level / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    return Estimate(p, min(lo, p), max(hi, p), n, "wilson")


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


def km_median(times: Sequence[float], arrived: Sequence[bool], cap: float | None = None) -> float:
    """The Kaplan-Meier median: the first event time with S <= 1/2. When more than half of
    the runs never arrive the median lies beyond the censoring time: NaN, or ``cap`` if given
    (a lower bound of the median)."""
    events, survival = kaplan_meier(times, arrived)
    below = np.flatnonzero(survival <= 0.5 + 1e-12)
    if below.size:
        return float(events[below[0]])
    return math.nan if cap is None else float(cap)


def censored_contrast(groups: Sequence[tuple[Sequence[float], Sequence[bool]]],
                      weights: Sequence[float], level: float = LEVEL) -> Estimate:  # fmt: skip
    """sum_k w_k T_k over groups of runs that may not all arrive: ``groups`` are (times,
    arrived) pairs as for ``kaplan_meier``, a run that never arrived carrying its duration.

    When every run of every weighted group arrived, T_k is the mean arrival time and the
    interval Welch's (``contrast``). Otherwise T_k is the Kaplan-Meier median and the interval
    a percentile bootstrap over the runs of each group; a median beyond the run (more than half
    of a group or a resample never arrived) counts as the run's duration, a lower bound, and
    the estimate's method then says "bound" (NaN interval with fewer than two runs in a group).
    """
    pairs = [(np.asarray(t, float), np.asarray(e, bool)) for t, e in groups]
    used = [(t, e) for (t, e), w in zip(pairs, weights, strict=True) if w]
    if any(t.size == 0 for t, _ in used):
        return Estimate(math.nan, math.nan, math.nan, int(sum(t.size for t, _ in used)), "none")
    if all(e.all() for _, e in used):
        return contrast([t for t, _ in pairs], weights, level)
    w = [x for x in weights if x]
    caps = [float(t.max()) for t, _ in used]
    medians = [km_median(t, e) for t, e in used]
    bound = any(math.isnan(m) for m in medians)
    value = float(sum(x * (c if math.isnan(m) else m)
                      for m, c, x in zip(medians, caps, w, strict=True)))  # fmt: skip
    n = int(sum(t.size for t, _ in used))
    method = "bootstrap, bound" if bound else "bootstrap"
    if any(t.size < 2 for t, _ in used):
        return Estimate(value, math.nan, math.nan, n, "none")
    gen = np.random.default_rng(BOOTSTRAP_SEED)
    draws = np.empty(BOOTSTRAP)
    for b in range(BOOTSTRAP):
        total = 0.0
        for (t, e), x, c in zip(used, w, caps, strict=True):
            k = gen.integers(0, t.size, t.size)
            total += x * km_median(t[k], e[k], cap=c)
        draws[b] = total
    lo, hi = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    return Estimate(value, float(lo), float(hi), n, method)


def newcombe(k1: int, n1: int, k2: int, n2: int, level: float = LEVEL) -> Estimate:
    """k2/n2 - k1/n1 with Newcombe's hybrid score interval (from the two Wilson intervals)."""
    a, b = wilson(k1, n1, level), wilson(k2, n2, level)
    if not (n1 and n2):
        return Estimate(math.nan, math.nan, math.nan, n1 + n2, "newcombe")
    d = b.value - a.value
    lo = d - math.sqrt((b.value - b.lo) ** 2 + (a.hi - a.value) ** 2)
    hi = d + math.sqrt((b.hi - b.value) ** 2 + (a.value - a.lo) ** 2)
    return Estimate(d, lo, hi, n1 + n2, "newcombe")


def verdict(est: Estimate, sign: float = 1.0) -> str:
    """What an effect says about a claim that it has the sign ``sign``: "reproduced" (the
    interval excludes 0 on the claimed side), "refuted" (it excludes 0 on the other side),
    "not shown" (it includes 0), "not testable" (no estimate or no interval)."""
    if not (math.isfinite(est.value) and math.isfinite(est.lo) and math.isfinite(est.hi)):
        return "not testable"
    if (est.lo > 0 and sign > 0) or (est.hi < 0 and sign < 0):
        return "reproduced"
    if est.shown:
        return "refuted"
    return "not shown"
