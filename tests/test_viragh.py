"""Virágh et al. 2014 flocking (``viragh2014``) and collective target tracking (``viragh_ctt``):
equivariance, each term against a plain-Python reference, response curves, behaviour runs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import random_rotation, views
from skyflock.api import simulate
from skyflock.config.controllers import Viragh2014, ViraghCTT
from skyflock.metrics import summary
from skyflock.sim.controllers import viragh2014, viragh_ctt
from skyflock.testing import call

NO_ARENA = np.zeros(3)
CONTROLLERS = {"viragh2014": (viragh2014, Viragh2014), "viragh_ctt": (viragh_ctt, ViraghCTT)}
CFG = {"viragh2014": Viragh2014(v_max=50.0, r_frict_offset=3.0),
       "viragh_ctt": ViraghCTT(v_max=50.0, v_shape=1.5, r_shape=20.0, tracking_weight=0.7,
                               alignment_weight=0.6)}  # fmt: skip


def mission(target=None, radius=30.0, width=20.0) -> np.ndarray:
    out = np.zeros(9)
    if target is not None:
        out[:3] = [1.0, radius, width]
        out[3 : 3 + len(target)] = target
    return out


def run(name, own_p, own_v, nb_p, nb_v, cfg=None, arena=NO_ARENA, miss=None):
    module, _ = CONTROLLERS[name]
    prm = module.pack(cfg or CFG[name])
    return call(module.kernel, own_p, own_v, nb_p, nb_v, prm, arena,
                mission() if miss is None else miss)  # fmt: skip


# --- plain-Python reference of every term (DESIGN section 3) ------------------------------


def s_ref(x, radius, width):
    """Eq. 8 with the corrected phase."""
    if x <= radius:
        return 0.0
    if x >= radius + width:
        return 1.0
    return 0.5 * (1 - np.cos(np.pi * (x - radius) / width))


def repulsion_ref(q, nq, cfg):
    out = np.zeros_like(q)
    for x in nq:
        r = np.linalg.norm(x - q)
        if 0 < r < cfg.r0_rep:
            out += cfg.p_rep * min(cfg.r0_rep - r, cfg.r_rep_max) * (q - x) / r
    return out


def friction_ref(q, p, nq, nv, cfg):
    out = np.zeros_like(q)
    for x, v in zip(nq, nv, strict=True):
        r = np.linalg.norm(x - q)
        gap = max(cfg.r_frict_min, r - cfg.r_frict_offset)
        out += cfg.alignment_weight * cfg.c_frict * (v - p) / gap**2
    return out


def wall_ref(q, p, speed, cfg, arena):
    rho = np.hypot(q[0], q[1])
    if arena[0] not in (1.0, 2.0) or rho == 0:
        return np.zeros_like(q)
    delta = np.abs(q[:2]).max() if arena[0] == 1.0 else rho
    s = s_ref(delta, arena[1] / 2 - cfg.wall_width, cfg.wall_width)
    if s == 0:
        return np.zeros_like(q)
    inward = np.zeros_like(q)
    inward[:2] = -q[:2] / rho
    return cfg.wall_gain * s * (speed * inward - p)


def toward_ref(start, end, speed, radius, width):
    gap = end - start
    dist = np.linalg.norm(gap)
    return speed * s_ref(dist, radius, width) * gap / dist if dist > 0 else 0 * gap


def cap_ref(v, limit):
    speed = np.linalg.norm(v)
    return v * limit / speed if speed > limit else v


def flocking_ref(q, p, nq, nv, cfg, arena, miss):
    if miss[0] == 1.0:
        prop = toward_ref(q, miss[3 : 3 + len(q)], cfg.v_flock, miss[1], miss[2])
        if np.linalg.norm(miss[3 : 3 + len(q)] - q) <= 1e-9:
            prop = 0 * q
    else:
        prop = cfg.v_flock * p / np.linalg.norm(p) if np.linalg.norm(p) > 1e-9 else 0 * p
    total = (prop + repulsion_ref(q, nq, cfg) + friction_ref(q, p, nq, nv, cfg)
             + wall_ref(q, p, cfg.v_flock, cfg, arena))  # fmt: skip
    return cap_ref(total, cfg.v_max)


def tracking_ref(q, p, nq, nv, cfg, arena, miss):
    centre = (q + nq.sum(axis=0)) / (len(nq) + 1)
    total = repulsion_ref(q, nq, cfg) + friction_ref(q, p, nq, nv, cfg)
    if miss[0] == 1.0:
        total = total + toward_ref(centre, miss[3 : 3 + len(q)],
                                   cfg.tracking_weight * cfg.v_flock, miss[1], miss[2])  # fmt: skip
    total = total + toward_ref(q, centre, cfg.v_shape, cfg.r_shape, cfg.shape_width)
    total = total + wall_ref(q, p, cfg.v_flock, cfg, arena)
    return cap_ref(total, cfg.v_max)


REFERENCE = {"viragh2014": flocking_ref, "viragh_ctt": tracking_ref}
ARENAS = [NO_ARENA, np.array([1.0, 300.0, 0.0]), np.array([2.0, 300.0, 0.0])]


def separated(q, nq) -> bool:
    return len(nq) == 0 or bool(np.linalg.norm(nq - q, axis=1).min() > 1e-3)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from([2, 3]).flatmap(lambda d: views(d, 160, 6)),
    st.integers(0, 2),
    st.one_of(st.none(), arrays(np.float64, (3,), elements=st.floats(-200, 200))),
)
def test_kernel_matches_the_plain_python_reference(name, view, arena, target):
    q, p, nq, nv = view
    assume(separated(q, nq))
    miss = mission(None if target is None else target[: len(q)])
    got = run(name, q, p, nq, nv, arena=ARENAS[arena], miss=miss)
    want = REFERENCE[name](q, p, nq, nv, CFG[name], ARENAS[arena], miss)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from([2, 3]).flatmap(
        lambda d: st.tuples(views(d, 150, 6), st.integers(0, 10_000),
                            arrays(np.float64, (d,), elements=st.floats(-500, 500)))),
)  # fmt: skip
def test_translation_rotation_and_permutation_equivariance(name, case):
    (q, p, nq, nv), seed, shift = case
    assume(separated(q, nq))
    assume(np.linalg.norm(p) > 1e-3)
    target = np.full(len(q), 40.0)
    base = run(name, q, p, nq, nv, miss=mission(target))
    moved = run(name, q + shift, p, nq + shift, nv, miss=mission(target + shift))
    np.testing.assert_allclose(moved, base, atol=1e-7)
    rot = random_rotation(seed, len(q))
    turned = run(name, rot @ q, rot @ p, nq @ rot.T, nv @ rot.T, miss=mission(rot @ target))
    np.testing.assert_allclose(turned, rot @ base, atol=1e-8)
    order = np.random.default_rng(seed).permutation(len(nq))
    np.testing.assert_allclose(run(name, q, p, nq[order], nv[order], miss=mission(target)), base,
                               atol=1e-9)  # fmt: skip


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_walls_are_symmetric_under_quarter_turns(name):
    rng = np.random.default_rng(0)
    arena = np.array([1.0, 300.0, 0.0])
    quarter = np.array([[0.0, -1.0], [1.0, 0.0]])
    for _ in range(50):
        q, p = rng.uniform(-170, 170, 2), rng.normal(0, 3, 2)
        nq, nv = q + rng.uniform(-60, 60, (5, 2)), rng.normal(0, 3, (5, 2))
        a = run(name, q, p, nq, nv, arena=arena)
        b = run(name, quarter @ q, quarter @ p, nq @ quarter.T, nv @ quarter.T, arena=arena)
        np.testing.assert_allclose(quarter @ a, b, atol=1e-9)


# --- response curves ------------------------------------------------------------------------


def pair(name, r, v_other=(0.0, 0.0), cfg=None, miss=None):
    """Desired velocity of an agent at rest at the origin with one neighbour at (r, 0)."""
    cfg = cfg or (Viragh2014 if name == "viragh2014" else ViraghCTT)(v_flock=1e-9, v_max=50.0)
    return run(name, np.zeros(2), np.zeros(2), np.array([[r, 0.0]]), np.array([v_other]), cfg,
               miss=miss)  # fmt: skip


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_repulsion_is_a_capped_linear_half_spring(name):
    model = Viragh2014 if name == "viragh2014" else ViraghCTT
    cfg = model(v_flock=1e-9, v_max=50.0, r0_rep=30.0, p_rep=0.25, r_rep_max=12.0, c_frict=0.0)
    r = np.linspace(0.5, 40.0, 400)
    push = np.array([-pair(name, x, cfg=cfg)[0] for x in r])
    expected = np.where(r < 30.0, 0.25 * np.minimum(30.0 - r, 12.0), 0.0)
    np.testing.assert_allclose(push, expected, atol=1e-12)
    assert push.max() == pytest.approx(0.25 * 12.0)  # the cap
    assert np.all(np.diff(push) <= 1e-12)  # never grows with the distance


def test_friction_falls_as_the_inverse_square_beyond_r_min():
    cfg = Viragh2014(v_flock=1e-9, v_max=50.0, r0_rep=1.0, c_frict=400.0, r_frict_min=10.0)
    pull = {r: pair("viragh2014", r, (0.0, 2.0), cfg)[1] for r in (2.0, 5.0, 10.0, 20.0, 40.0)}
    assert pull[2.0] == pull[5.0] == pytest.approx(400.0 * 2.0 / 100.0)  # flat below r_min
    assert pull[20.0] == pytest.approx(pull[10.0] / 4)
    assert pull[40.0] == pytest.approx(pull[20.0] / 4)
    half = Viragh2014(v_flock=1e-9, v_max=50.0, r0_rep=1.0, c_frict=400.0, r_frict_min=10.0,
                      alignment_weight=0.5)  # fmt: skip
    assert pair("viragh2014", 20.0, (0.0, 2.0), half)[1] == pytest.approx(pull[20.0] / 2)


def test_wall_acts_only_in_the_band_and_turns_the_agent_back():
    cfg = Viragh2014(wall_width=50.0, wall_gain=1.0, v_flock=4.0, v_max=50.0)
    arena = np.array([1.0, 400.0, 0.0])  # walls at +-200 m, the band from 150 m
    none = np.empty((0, 2))
    out = [run("viragh2014", np.array([x, 0.0]), np.array([4.0, 0.0]), none, none, cfg, arena)
           for x in (0.0 + 1e-9, 100.0, 150.0, 175.0, 200.0, 230.0)]  # fmt: skip
    np.testing.assert_allclose(out[1], [4.0, 0.0])  # inside: self-propulsion only
    np.testing.assert_allclose(out[2], [4.0, 0.0])
    assert out[3][0] == pytest.approx(4.0 + 0.5 * (-4.0 - 4.0))  # s = 1/2 mid-band
    np.testing.assert_allclose(out[4], [-4.0, 0.0])  # at the wall: v_flock inwards
    np.testing.assert_allclose(out[5], [-4.0, 0.0])


def test_tracking_speed_follows_the_cut_off_of_the_centre_estimate():
    """An agent alone at distance x from the target moves at beta v0 s(x, R, d)."""
    cfg = ViraghCTT(v_flock=2.0, tracking_weight=0.5, v_max=50.0)
    none = np.empty((0, 2))
    for x in (0.0, 10.0, 30.0, 35.0, 40.0, 49.0, 50.0, 500.0):
        out = run("viragh_ctt", np.array([-x, 0.0]), np.zeros(2), none, none, cfg,
                  miss=mission(np.zeros(2), radius=30.0, width=20.0))  # fmt: skip
        assert out[0] == pytest.approx(0.5 * 2.0 * s_ref(x, 30.0, 20.0), abs=1e-12)
        assert out[1] == 0.0


def test_tracking_steers_the_centre_estimate_not_the_agent():
    """Two agents on either side of the target's line: both move parallel, along the
    centre-to-target direction, not each towards the target."""
    cfg = ViraghCTT(v_flock=2.0, v_max=50.0, r0_rep=1.0, c_frict=0.0)
    miss = mission(np.array([100.0, 0.0]), radius=1.0, width=1.0)
    up = run("viragh_ctt", np.array([0.0, 20.0]), np.zeros(2), np.array([[0.0, -20.0]]),
             np.zeros((1, 2)), cfg, miss=miss)  # fmt: skip
    np.testing.assert_allclose(up, [2.0, 0.0])


def test_an_uninformed_agent_has_no_tracking_term():
    cfg = ViraghCTT(v_flock=2.0, v_max=50.0)
    none = np.empty((0, 2))
    out = run("viragh_ctt", np.zeros(2), np.zeros(2), none, none, cfg, miss=mission())
    np.testing.assert_allclose(out, [0.0, 0.0])


# --- behaviour runs (fixed seeds; docs/model.md section 9b) ----------------------------------

TRACK = ['controller.name="viragh_ctt"', 'arena.shape="none"', "controller.v_flock=4",
         "controller.tracking_weight=0.5"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_viragh2014_preset_flocks_in_the_default_arena(seed):
    """The shipped tuning: ordered, one cluster, no collision, inside the walls."""
    s = summary(simulate("viragh2014", [f"run.seed={seed}"]))
    assert s["phi_corr"] > 0.9
    assert s["phi_vel"] > 3.0  # m/s, of v_flock = 4
    assert s["n_clusters"] == pytest.approx(1.0)
    assert s["collision_events_total"] == 0
    assert s["phi_wall"] < 0.5  # m


@pytest.mark.slow
def test_viragh_ctt_brings_the_flock_500_m_to_a_static_target_and_holds_it():
    target = np.array([400.0, 300.0])
    traj = simulate("free", [*TRACK, "mission.target=[400.0, 300.0]", "mission.radius=30",
                             "mission.slowdown=20"])  # fmt: skip
    s = summary(traj)
    assert s["centroid_arrival_s"] < 400.0  # 500 m at 2 m/s is 250 s
    assert s["tracking_error_m"] < 30.0  # centroid within R of the target over the last third
    assert s["collision_events_total"] == 0
    assert s["n_clusters"] == pytest.approx(1.0)
    assert s["active_end"] == 100
    late = traj.pos.isel(time=slice(-100, None)).mean("agent").values
    assert np.linalg.norm(late - target, axis=1).max() < 40.0  # holds, does not pass through


@pytest.mark.slow
def test_viragh_ctt_follows_a_random_waypoint_target():
    rwp = ['mission.kind="random_waypoint"', "mission.region_low=[-300.0, -300.0]",
           "mission.region_high=[300.0, 300.0]", "mission.speed_min=0.5",
           "mission.speed_max=1.5", "mission.radius=20", "mission.slowdown=20"]  # fmt: skip
    s = summary(simulate("free", [*TRACK, *rwp, "controller.tracking_weight=1"]))
    assert s["target_path_m"] > 300.0  # the target did move
    # it follows at the distance where the cut-off balances the target's speed (R + d = 40 m),
    # farther than a static hold: measured 40 m (seed 0)
    assert s["tracking_error_m"] < 50.0
    assert s["collision_events_total"] == 0
    assert s["n_clusters"] == pytest.approx(1.0)
    idle = summary(simulate("free", [*TRACK, *rwp, "controller.tracking_weight=0"]))
    assert idle["tracking_error_m"] > 3 * s["tracking_error_m"]  # not luck: tracking does it
