"""The delayed pair with inertia and delayed friction (analysis/stability.py,
docs/stability.md): the closed-form boundary against numerical roots and direct integration,
its limits, and the friction_margin experiment."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skyflock.analysis import stability

PLACEMENTS = stability.PLACEMENTS


@settings(max_examples=60, deadline=None)
@given(friction=st.floats(0.0, 3.0), inertia=st.floats(0.2, 3.0), delay=st.floats(0.05, 2.0),
       placement=st.sampled_from(PLACEMENTS))  # fmt: skip
def test_critical_spring_is_where_the_rightmost_root_crosses(friction, inertia, delay, placement):
    """At k* a numerical root (Chebyshev collocation + Newton, no closed form) sits on the
    imaginary axis at the closed-form frequency; 5 % below all roots are left, 5 % above one
    is right. Where k* = 0 (whole-state, c > 1, T >= T_c) no spring is stable."""
    k = float(stability.critical_spring(delay, friction, inertia, placement))
    if k == 0.0:
        assert placement == "whole-state" and friction > 1
        assert delay >= stability.friction_delay_limit(friction, inertia)
        for spring in (1e-3, 0.1, 1.0, 10.0):
            assert stability.rightmost_root(spring, friction, inertia, delay, placement).real > 0
        return
    root = stability.rightmost_root(k, friction, inertia, delay, placement)
    assert abs(root.real) < 1e-7 * max(1.0, abs(root))
    omega = stability.crossing_frequency(k, friction, inertia, placement)
    assert root.imag == pytest.approx(omega, rel=1e-6)
    assert stability.critical_delay(k, friction, inertia, placement) == pytest.approx(delay)
    assert stability.rightmost_root(0.95 * k, friction, inertia, delay, placement).real < 0
    assert stability.rightmost_root(1.05 * k, friction, inertia, delay, placement).real > 0


@pytest.mark.parametrize("placement", PLACEMENTS)
def test_characteristic_function_is_the_determinant_of_the_matrix_form(placement):
    now, delayed = stability.pair_matrices(2.0, 0.7, 1.3, placement)
    for s in (0.3 + 1.1j, -0.5 + 2.0j, 1.7 - 0.2j):
        det = np.linalg.det(s * np.eye(2) - now - delayed * np.exp(-s * 0.4))
        assert stability.characteristic(s, 2.0, 0.7, 1.3, 0.4, placement) == pytest.approx(det)


@pytest.mark.parametrize("placement", PLACEMENTS)
def test_boundary_solves_the_real_and_imaginary_parts(placement):
    """The closed forms of docs/stability.md: on the boundary cos(wT) and sin(wT) (sin > 0,
    so the first crossing has 0 < wT < pi) and the characteristic function vanishes."""
    omega = np.geomspace(0.05, 30, 50)
    for c, tau in ((0.0, 1.0), (0.5, 0.4), (1.0, 1.0), (2.0, 2.0)):
        w = omega[omega > stability.lowest_frequency(c, tau, placement)]
        k, delay = stability.boundary(w, c, tau, placement)
        norm = k * k + c * c * w * w
        if placement == "whole-state":
            cos, sin = w * w * (tau * k - c) / norm, w * (k + c * tau * w * w) / norm
        else:
            cos = (tau**4 * w**4 - (1 + c) ** 2 - c * (2 + c) * tau**2 * w * w) / (tau**2 * norm)
            sin = 2 * w * (1 + c) * (tau**2 * w * w + 1) / (tau * norm)
        np.testing.assert_allclose(np.cos(w * delay), cos, atol=1e-12)
        np.testing.assert_allclose(np.sin(w * delay), sin, atol=1e-12)
        assert (sin > 0).all()
        value = stability.characteristic(1j * w, k, c, tau, delay, placement)
        assert np.abs(value).max() < 1e-9 * (1 + k.max())


@pytest.mark.parametrize("placement", PLACEMENTS)
def test_no_stability_switch_at_longer_delays(placement):
    """For a fixed spring every crossing is destabilising: stable below T*(k), unstable at
    every longer delay (Cooke and van den Driessche 1986)."""
    for c, k in ((0.0, 2.0), (0.5, 4.0), (2.0, 8.0)):
        limit = float(stability.critical_delay(k, c, 1.0, placement))
        assert stability.rightmost_root(k, c, 1.0, 0.98 * limit, placement).real < 0
        for factor in (1.02, 1.5, 2.5, 4.0):
            root = stability.rightmost_root(k, c, 1.0, factor * limit, placement, nodes=80)
            assert root.real > 0


@pytest.mark.parametrize("placement", PLACEMENTS)
def test_without_delay_every_spring_is_stable(placement):
    assert stability.critical_spring(0.0, 0.5, 1.0, placement) == math.inf
    for k in (0.01, 1.0, 100.0):  # tau s^2 + (1 + c) s + k: both roots left
        assert stability.rightmost_root(k, 0.5, 1.0, 0.0, placement).real < 0


def test_frictionless_whole_state_boundary_in_closed_form():
    """c = 0: k = w sqrt(tau^2 w^2 + 1), w T = atan(1/(tau w)); tau -> 0 and T -> inf give
    the first-order consensus margin k T = pi/2 (Olfati-Saber and Murray 2004)."""
    for inertia in (0.3, 1.0, 2.5):
        omega = np.geomspace(0.05, 50, 40)
        k = omega * np.sqrt(inertia**2 * omega**2 + 1)
        delay = np.arctan(1 / (inertia * omega)) / omega
        np.testing.assert_allclose(stability.critical_spring(delay, 0.0, inertia), k, rtol=1e-9)
    assert stability.critical_spring(1.0, 0.0, 1e-6) == pytest.approx(math.pi / 2, rel=1e-5)
    assert stability.critical_spring(1e4, 0.0, 1.0) * 1e4 == pytest.approx(math.pi / 2, rel=1e-3)


@pytest.mark.parametrize("friction", [0.0, 0.5, 1.0, 2.0])
def test_small_delay_limit(friction):
    """k* T -> 1 + c (whole-state) and 2 (1 + c) (neighbour-only) as T -> 0."""
    for placement, factor in zip(PLACEMENTS, (1.0, 2.0), strict=True):
        k = stability.critical_spring(1e-5, friction, 1.0, placement)
        assert k * 1e-5 == pytest.approx(factor * (1 + friction), rel=1e-3)


def test_large_delay_limits():
    """Whole-state: k* T -> sqrt(1 - c^2)(pi/2 + asin c) for c < 1, k* T^2 -> tau pi^2 at
    c = 1, no stable spring beyond T_c for c > 1; neighbour-only: k* -> (1 + c)/tau."""
    for c in (0.0, 0.3, 0.8):
        limit = math.sqrt(1 - c * c) * (math.pi / 2 + math.asin(c))
        assert stability.critical_spring(1e5, c, 1.0) * 1e5 == pytest.approx(limit, rel=1e-3)
    assert stability.critical_spring(1e4, 1.0, 2.0) * 1e8 == pytest.approx(2 * math.pi**2,
                                                                          rel=1e-3)  # fmt: skip
    for c, inertia in ((1.5, 1.0), (2.0, 1.0), (3.0, 0.5)):
        limit = float(stability.friction_delay_limit(c, inertia))
        assert stability.critical_spring(limit * 1.001, c, inertia) == 0.0
        assert stability.critical_spring(limit * 0.999, c, inertia) > 0.0
        # at the limit the friction factor tau s + 1 + c e^{-sT} has a root on the axis
        w = math.sqrt(c * c - 1) / inertia
        assert abs(inertia * 1j * w + 1 + c * np.exp(-1j * w * limit)) < 1e-12
    for c, inertia in ((0.0, 1.0), (1.0, 0.5), (2.0, 2.0)):
        floor = float(stability.delay_free_spring(c, inertia))
        assert stability.critical_spring(1e6, c, inertia, "neighbour-only") == pytest.approx(
            floor, rel=1e-4)  # fmt: skip
        assert stability.critical_delay(0.99 * floor, c, inertia, "neighbour-only") == math.inf
        assert stability.rightmost_root(0.9 * floor, c, inertia, 10.0, "neighbour-only",
                                        nodes=80).real < 0  # fmt: skip


@pytest.mark.parametrize("placement", PLACEMENTS)
def test_critical_spring_falls_with_the_delay(placement):
    delays = np.linspace(0.01, 20, 2000)
    for c in (0.0, 0.25, 0.5, 1.0, 2.0, 3.0):
        k = stability.critical_spring(delays, c, 1.0, placement)
        assert (np.diff(k) <= 0).all() and (np.diff(k[k > 0]) < 0).all()


def test_friction_widens_the_neighbour_only_range_at_every_delay():
    frictions = np.linspace(0, 3, 61)
    for delay in (0.01, 0.1, 0.5, 1.0, 2.0, 10.0):
        k = stability.critical_spring(delay, frictions, 1.0, "neighbour-only")
        assert (np.diff(k) > 0).all()


def test_whole_state_friction_widens_then_narrows():
    """At T = 1 s (tau = 1 s) k* rises with c up to c = 1.13 and falls beyond; c = 2 is
    narrower than no friction. At small delays the widening is the factor 1 + c."""
    frictions = np.linspace(0, 3, 301)
    k = stability.critical_spring(1.0, frictions, 1.0)
    best = int(np.argmax(k))
    assert frictions[best] == pytest.approx(1.13, abs=0.015)
    falling = k[best:]
    assert (np.diff(k[: best + 1]) > 0).all() and (np.diff(falling[falling > 0]) < 0).all()
    assert (np.diff(falling) <= 0).all() and k[-1] == 0  # c = 3: T_c = 0.68 s < 1 s
    assert stability.critical_spring(1.0, 2.0, 1.0) < stability.critical_spring(1.0, 0.0, 1.0)
    ratio = stability.critical_spring(1e-3, 2.0, 1.0) / stability.critical_spring(1e-3, 0.0, 1.0)
    assert ratio == pytest.approx(3.0, rel=2e-3)


@pytest.mark.parametrize(("placement", "friction", "inertia", "delay"), [
    ("whole-state", 0.0, 1.0, 1.0), ("whole-state", 0.5, 0.5, 0.3),
    ("whole-state", 2.0, 1.0, 0.8), ("neighbour-only", 0.0, 1.0, 1.0),
    ("neighbour-only", 1.0, 2.0, 0.5), ("neighbour-only", 2.0, 1.0, 1.5)])  # fmt: skip
def test_integrated_pair_grows_at_the_rightmost_root(placement, friction, inertia, delay):
    """The delay equation integrated directly (Runge-Kutta with the delayed history) decays
    at 0.8 k* and grows at 1.2 k*, at the rate of the rightmost root."""
    k_star = float(stability.critical_spring(delay, friction, inertia, placement))
    for factor in (0.8, 1.2):
        t, z = stability.integrate_pair(factor * k_star, friction, inertia, delay, placement,
                                        60.0)  # fmt: skip
        rate = stability.envelope_rate(t, z, start=15.0)
        root = stability.rightmost_root(factor * k_star, friction, inertia, delay, placement)
        assert (rate < 0) == (factor < 1) and (root.real < 0) == (factor < 1)
        assert rate == pytest.approx(root.real, abs=2e-4)


def test_integrator_converges_to_fourth_order():
    """Halving the step cuts the error against a fine reference about 16-fold."""
    args = (2.0, 0.5, 1.0, 0.7, "neighbour-only", 7.0)  # ten delays: a common end
    ref = stability.integrate_pair(*args, step=0.7 / 400)[1][-1]
    err = [abs(stability.integrate_pair(*args, step=0.7 / n)[1][-1] - ref) for n in (10, 20)]
    assert 10 < err[0] / err[1] < 24


def test_euler_root_tends_to_the_continuous_root_at_first_order():
    now, delayed = stability.pair_matrices(4.0, 0.5, 1.0, "neighbour-only")
    root = stability.rightmost_root(4.0, 0.5, 1.0, 1.0, "neighbour-only")
    gaps = [abs(stability.euler_root(now, delayed, 1.0, h, root) - root) for h in (2e-3, 1e-3)]
    assert gaps[1] < 1e-2 and gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.05)


def test_skyflock_pair_gains_and_growth_follow_the_equation():
    """The olfati2006 pair with c1 = 0, c2 = 1/tau flies the neighbour-only equation: its
    linearised gains give the requested k and c, and its envelope decays at 0.8 k* and grows
    at 1.2 k* at the rate of the root of its own Euler scheme."""
    from skyflock.experiments import friction as exp
    from skyflock.experiments.delay import simulate_pair

    inertia, c, delay = 1.0, 1.0, 1.0
    k_star = float(stability.critical_spring(delay, c, inertia, "neighbour-only"))
    for factor in (0.8, 1.2):
        extra, k_p, k_v = exp.pair_overrides(factor * k_star, c, inertia)
        assert 2 * inertia * k_p == pytest.approx(factor * k_star, rel=1e-6)
        assert 2 * inertia * k_v == pytest.approx(c, rel=1e-12)
        t, gap = simulate_pair(delay, 30.0, exp.START_GAP, tuple(extra))
        rate = stability.envelope_rate(t, gap, exp.FIT_START, exp.LINEAR_LIMIT)
        now, delayed = stability.pair_matrices(factor * k_star, c, inertia, "neighbour-only")
        root = stability.rightmost_root(factor * k_star, c, inertia, delay, "neighbour-only")
        discrete = stability.euler_root(now, delayed, delay, exp.STEP, root)
        assert (rate < 0) == (factor < 1)
        assert rate == pytest.approx(discrete.real, abs=2e-4)
        assert abs(discrete.real - root.real) < 2e-3  # 1 ms steps stay close to the equation


def test_friction_margin_experiment(tmp_path):
    from skyflock.experiments import REGISTRY

    result = REGISTRY["friction_margin"].run(tmp_path, quick=True)
    runs = pd.read_csv(result.data["runs"])
    assert set(runs.source) == {"linear delay equation", "skyflock olfati_saber pair"}
    assert (runs.decays == runs.inside).all() and runs.inside.any() and (~runs.inside).any()
    assert ((runs.fitted_rate_per_s < 0) == runs.inside).all()
    np.testing.assert_allclose(runs.fitted_rate_per_s, runs.expected_rate_per_s, atol=5e-4)
    chart = pd.read_csv(result.data["chart"])
    assert set(chart.placement) == set(PLACEMENTS) and chart.friction.nunique() == 5
    margins = pd.read_csv(result.data["margins"]).set_index(["placement", "friction"])
    assert margins.loc[("neighbour-only", 2.0), "widening_1s"] > 2.5
    assert margins.loc[("whole-state", 2.0), "widening_1s"] < 1
    assert "no spring is stable beyond T = 1.21 s" in result.finding
    assert all(p.exists() for p in result.figures) and len(result.figures) == 2
