"""Intervals from replicate seeds (analysis.stats) against closed forms and references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skyflock.analysis.stats import (
    Estimate,
    censored_contrast,
    contrast,
    difference,
    interaction,
    kaplan_meier,
    km_median,
    mean_interval,
    newcombe,
    verdict,
    wilson,
)


def test_wilson_interval_matches_the_closed_form_and_stays_in_0_1():
    est = wilson(8, 9)
    # Wilson score interval for 8/9 at z = 1.95996 (computed by hand from the formula)
    z = 1.959963984540054
    centre = (8 / 9 + z * z / 18) / (1 + z * z / 9)
    half = z * math.sqrt(8 / 81 / 9 + z * z / 324) / (1 + z * z / 9)
    assert est.value == pytest.approx(8 / 9)
    assert (est.lo, est.hi) == pytest.approx((centre - half, centre + half))
    zero, full = wilson(0, 5), wilson(5, 5)
    assert zero.lo == 0 and 0.4 < zero.hi < 0.45  # 0/5 is not "never"
    assert full.hi == pytest.approx(1.0) and full.lo < 0.6
    assert math.isnan(wilson(0, 0).value)
    for n in range(1, 61):  # the interval holds the share exactly (error bars never negative)
        for k in (0, n):
            est = wilson(k, n)
            assert est.lo <= est.value <= est.hi


def test_welch_contrast_matches_scipy():
    from scipy import stats

    a, b = [1.0, 2.0, 4.0, 3.5], [5.0, 7.5, 6.0]
    est = difference(a, b)
    ref = stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
    assert est.value == pytest.approx(np.mean(b) - np.mean(a))
    assert (est.lo, est.hi) == pytest.approx((ref.low, ref.high))
    one = mean_interval(a)
    ref = stats.ttest_1samp(a, 0).confidence_interval(0.95)
    assert (one.lo, one.hi) == pytest.approx((ref.low, ref.high))


def test_interaction_is_a_difference_of_differences_with_a_wider_interval():
    gen = np.random.default_rng(1)
    cells = [gen.normal(m, 1.0, 6) for m in (10.0, 12.0, 20.0, 29.0)]  # effect 2 at a, 9 at b
    est = interaction(*cells)
    means = [c.mean() for c in cells]
    assert est.value == pytest.approx((means[3] - means[2]) - (means[1] - means[0]))
    single = difference(cells[2], cells[3])
    assert est.hi - est.lo > single.hi - single.lo  # four groups of noise, not two
    assert verdict(est) == "reproduced"  # 7 s, with sd 1 on 6 runs per cell
    assert contrast([[1.0], [2.0, 3.0]], [1.0, -1.0]).method == "none"  # a lone run: no interval


def test_kaplan_meier_median_of_uncensored_runs_is_the_lower_median():
    assert km_median([5.0, 1.0, 3.0, 2.0], [True] * 4) == 2.0
    assert km_median([5.0, 1.0, 3.0], [True] * 3) == 3.0
    # censored at 600: S steps 1 -> 3/4 -> 1/2 at 400: the median is 400, never an average
    assert km_median([300.0, 400.0, 600.0, 600.0], [True, True, False, False]) == 400.0
    assert math.isnan(km_median([300.0, 600.0, 600.0], [True, False, False]))  # beyond the run
    times, surv = kaplan_meier([2.0, 4.0, 4.0, 9.0, 9.0], [True, True, False, True, False])
    # at 2: 4/5; at 4: one event of 4 at risk -> 4/5 * 3/4; at 9: one event of 2 -> * 1/2
    np.testing.assert_allclose(times, [2.0, 4.0, 9.0])
    np.testing.assert_allclose(surv, [0.8, 0.6, 0.3])


@given(st.lists(st.floats(1.0, 500.0), min_size=2, max_size=12))
def test_km_median_without_censoring_is_an_order_statistic(values):
    ordered = sorted(values)
    assert km_median(values, [True] * len(values)) == ordered[(len(values) - 1) // 2]


def test_censored_contrast_uses_means_without_censoring_and_medians_with_it():
    all_in = censored_contrast([([300.0, 310.0], [True, True]), ([400.0, 420.0], [True, True])],
                               [-1.0, 1.0])  # fmt: skip
    assert all_in.method == "t" and all_in.value == pytest.approx(105.0)
    fast, slow = ([300.0, 310.0, 305.0], [True] * 3), ([400.0, 420.0, 600.0], [True, True, False])
    some_out = censored_contrast([fast, slow], [-1.0, 1.0])
    assert some_out.method == "bootstrap"
    assert some_out.value == pytest.approx(420.0 - 305.0)  # medians, the cap not averaged
    assert some_out.lo <= some_out.value <= some_out.hi
    again = censored_contrast([fast, slow], [-1.0, 1.0])
    assert again == some_out  # a fixed bootstrap seed: the page reads the same twice
    lost = ([400.0, 600.0, 600.0], [True, False, False])
    beyond = censored_contrast([([300.0, 310.0], [True] * 2), lost], [-1.0, 1.0])
    assert beyond.method == "bootstrap, bound" and beyond.value == pytest.approx(600.0 - 300.0)
    assert "beyond the run" in beyond.text()


def test_newcombe_difference_and_verdicts():
    est = newcombe(1, 10, 9, 10)  # 90 % against 10 %
    assert est.value == pytest.approx(0.8) and 0.3 < est.lo < est.hi < 1.0
    assert newcombe(3, 10, 3, 10).shown is False
    assert verdict(Estimate(5.0, 1.0, 9.0, 6, "t")) == "reproduced"
    assert verdict(Estimate(5.0, 1.0, 9.0, 6, "t"), -1.0) == "refuted"
    assert verdict(Estimate(5.0, -1.0, 9.0, 6, "t")) == "not shown"
    assert verdict(Estimate(5.0, math.nan, math.nan, 1, "none")) == "not testable"
    assert "95 % CI +1 to +9" in Estimate(5.0, 1.0, 9.0, 6, "t").text()
