"""Invariants of the Vásárhelyi controller and its response curves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import random_rotation, views
from skyflock.config.controllers import Vasarhelyi
from skyflock.geometry.shapes import braking_curve, smooth_cutoff
from skyflock.sim.controllers import REGISTRY
from skyflock.sim.controllers.vasarhelyi import desired_velocity, pack
from skyflock.testing import call

NO_ARENA = np.zeros(3)  # no walls, no obstacles
NO_MISSION = np.zeros(9)


def run_controller(own_p, own_v, nb_p, nb_v, cfg=None, arena=NO_ARENA, mission=NO_MISSION):
    params = pack(cfg or Vasarhelyi(v_max=50.0))
    return call(desired_velocity, own_p, own_v, nb_p, nb_v, params, arena, mission)


def separated(own_p, nb_p) -> bool:
    """Exclude coincident agents: the repulsion direction is undefined at r = 0."""
    return len(nb_p) == 0 or bool(np.linalg.norm(nb_p - own_p, axis=1).min() > 1e-3)


@settings(max_examples=200, deadline=None)
@given(views(2, 150, 8), arrays(np.float64, (2,), elements=st.floats(-1e3, 1e3)))
def test_translation_invariance(view, shift):
    own_p, own_v, nb_p, nb_v = view
    assume(separated(own_p, nb_p))
    a = run_controller(own_p, own_v, nb_p, nb_v)
    b = run_controller(own_p + shift, own_v, nb_p + shift, nb_v)
    np.testing.assert_allclose(a, b, atol=1e-7)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from([2, 3]).flatmap(lambda d: st.tuples(views(d, 150, 8), st.integers(0, 10_000)))
)
def test_rotation_equivariance(case):
    (own_p, own_v, nb_p, nb_v), seed = case
    assume(separated(own_p, nb_p))
    rot = random_rotation(seed, own_p.shape[0])
    a = run_controller(own_p, own_v, nb_p, nb_v)
    b = run_controller(rot @ own_p, rot @ own_v, nb_p @ rot.T, nb_v @ rot.T)
    np.testing.assert_allclose(rot @ a, b, atol=1e-8)


@settings(max_examples=200, deadline=None)
@given(views(2, 150, 8), st.randoms(use_true_random=False))
def test_permutation_invariance(view, rnd):
    own_p, own_v, nb_p, nb_v = view
    order = list(range(len(nb_p)))
    rnd.shuffle(order)
    a = run_controller(own_p, own_v, nb_p, nb_v)
    b = run_controller(own_p, own_v, nb_p[order], nb_v[order])
    np.testing.assert_allclose(a, b, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(views(2, 150, 8), arrays(np.float64, (2,), elements=st.floats(-1e3, 1e3)))
def test_target_seeking_translates_with_the_target(view, shift):
    own_p, own_v, nb_p, nb_v = view
    assume(separated(own_p, nb_p))
    mission = np.array([1.0, 10.0, 50.0, 40.0, -30.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    moved = mission.copy()
    moved[3:5] += shift
    a = run_controller(own_p, own_v, nb_p, nb_v, mission=mission)
    b = run_controller(own_p + shift, own_v, nb_p + shift, nb_v, mission=moved)
    np.testing.assert_allclose(a, b, atol=1e-7)


def test_square_arena_is_symmetric_under_quarter_turns():
    rng = np.random.default_rng(0)
    arena = np.array([1.0, 400.0, 0.0])
    quarter = np.array([[0.0, -1.0], [1.0, 0.0]])
    for _ in range(50):
        own_p, own_v = rng.uniform(-250, 250, 2), rng.normal(0, 4, 2)
        nb_p, nb_v = rng.uniform(-250, 250, (5, 2)), rng.normal(0, 4, (5, 2))
        a = run_controller(own_p, own_v, nb_p, nb_v, arena=arena)
        b = run_controller(quarter @ own_p, quarter @ own_v, nb_p @ quarter.T, nb_v @ quarter.T,
                           arena=arena)  # fmt: skip
        np.testing.assert_allclose(quarter @ a, b, atol=1e-9)


def test_walls_push_inwards():
    """A drone flying out through the +x wall is turned back; inside, far away, no effect."""
    arena = np.array([1.0, 200.0, 0.0])
    cfg = Vasarhelyi(v_max=50.0)
    none = np.empty((0, 2))
    outside = run_controller(np.array([105.0, 0.0]), np.array([4.0, 0.0]), none, none, cfg, arena)
    assert outside[0] < 0
    centre = run_controller(np.array([0.0, 0.0]), np.array([4.0, 0.0]), none, none, cfg, arena)
    np.testing.assert_allclose(centre, [4.0, 0.0])
    circle = np.array([2.0, 200.0])
    out_c = run_controller(np.array([0.0, 104.0]), np.array([0.0, 4.0]), none, none, cfg, circle)
    assert out_c[1] < 0


def test_speed_limit_modes():
    none = np.empty((0, 2))
    nb_p = np.array([[1.0, 0.0], [0.5, 0.5]])  # strong repulsion
    own = np.zeros(2), np.array([4.0, 0.0])
    capped = run_controller(*own, nb_p, np.zeros((2, 2)), Vasarhelyi(v_max=2.0))
    assert np.linalg.norm(capped) == pytest.approx(2.0)
    free = run_controller(*own, nb_p, np.zeros((2, 2)), Vasarhelyi(v_max=50.0))
    assert np.linalg.norm(free) > 2.0
    normal = run_controller(*own, none, none, Vasarhelyi(speed_limit="normalize", v_flock=3.0))
    assert np.linalg.norm(normal) == pytest.approx(3.0)


def test_repulsion_and_alignment_directions():
    cfg = Vasarhelyi(v_max=50.0, v_flock=1e-9)
    near = run_controller(np.zeros(2), np.array([1e-6, 0.0]), np.array([[10.0, 0.0]]),
                          np.array([[1e-6, 0.0]]), cfg)  # fmt: skip
    assert near[0] < 0  # pushed away from the neighbour at +x
    assert near[0] == pytest.approx(-cfg.p_rep * (cfg.r0_rep - 10.0), rel=1e-6)
    align = run_controller(np.zeros(2), np.array([1e-6, 0.0]), np.array([[50.0, 0.0]]),
                           np.array([[0.0, 5.0]]), cfg)  # fmt: skip
    assert align[1] > 0  # pulled towards the neighbour's velocity
    dv = 5.0
    assert align[1] == pytest.approx(cfg.c_frict * (dv - cfg.v_frict) * 5.0 / dv, rel=1e-4)


def test_smooth_cutoff_values_and_shape():
    R, d = 10.0, 40.0
    assert smooth_cutoff(R, R, d) == 0.0
    assert smooth_cutoff(R + d / 2, R, d) == pytest.approx(0.5)
    assert smooth_cutoff(R + d, R, d) == 1.0
    assert smooth_cutoff(0.0, R, d) == 0.0 and smooth_cutoff(1e6, R, d) == 1.0
    x = np.linspace(0, 80, 8001)
    s = np.array([smooth_cutoff(v, R, d) for v in x])
    assert np.all(np.diff(s) >= 0)
    # C^1: one-sided slopes match at both ends of the band (both 0)
    h = 1e-6
    for edge in (R, R + d):
        left = (smooth_cutoff(edge, R, d) - smooth_cutoff(edge - h, R, d)) / h
        right = (smooth_cutoff(edge + h, R, d) - smooth_cutoff(edge, R, d)) / h
        assert abs(left - right) < 1e-4


@pytest.mark.parametrize("a,p", [(4.16, 3.2), (3.02, 3.55), (1.0, 0.5)])
def test_braking_curve_continuous_and_c1_at_a_over_p2(a, p):
    r0 = a / p**2
    h = 1e-7
    assert braking_curve(r0 - h, a, p) == pytest.approx(braking_curve(r0 + h, a, p), abs=1e-5)
    assert braking_curve(r0, a, p) == pytest.approx(a / p)
    slope_left = (braking_curve(r0, a, p) - braking_curve(r0 - h, a, p)) / h
    slope_right = (braking_curve(r0 + h, a, p) - braking_curve(r0, a, p)) / h
    assert slope_left == pytest.approx(p, rel=1e-4)
    assert slope_right == pytest.approx(p, rel=1e-4)
    assert braking_curve(-1.0, a, p) == 0.0 and braking_curve(0.0, a, p) == 0.0
    r = np.linspace(0, 100, 1001)
    assert np.all(np.diff([braking_curve(v, a, p) for v in r]) > 0)


def test_every_registered_controller_is_dispatched_and_in_the_schema():
    from skyflock.config.controllers import CONTROLLERS
    from skyflock.plugins import BUILTIN
    from skyflock.sim.controllers.dispatch import BY_IDENT

    assert set(BUILTIN) <= set(REGISTRY)
    assert set(BUILTIN) == set(CONTROLLERS)
    assert len({spec.ident for spec in REGISTRY.values()}) == len(REGISTRY)
    for name, spec in REGISTRY.items():  # one mechanism: the registry's entry points
        assert spec.params.model_fields["name"].default == name
        assert BY_IDENT[spec.ident] is spec
        assert spec.advance.py_func.__module__ == "skyflock.sim.controllers.registry"
        assert spec.output == spec.params.output


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_registered_controller_is_equivariant(name):
    """Translation, rotation and permutation, with and without a target, 2-D and 3-D."""
    from skyflock.testing import check_equivariance

    spec = REGISTRY[name]
    cfg = spec.params()
    if spec.pack_agents is not None:  # roles: the uninformed row, and (target) an informed one
        params = spec.pack(cfg)
        check_equivariance(spec.kernel, params, target=False)
    else:
        check_equivariance(spec.kernel, spec.pack(cfg))


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_registered_controller_runs(name):
    from skyflock.api import simulate
    from skyflock.config import load_scenario

    sc = load_scenario("tiny", [f'controller.name="{name}"', "run.duration=2",
                                'mission.kind="target"', "mission.target=[50.0, 0.0]"])  # fmt: skip
    traj = simulate(sc)
    assert np.isfinite(traj.pos.values).all()
