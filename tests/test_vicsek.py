"""Vicsek 1995 heading rule in the realistic agent model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import random_rotation, views
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.controllers import Vicsek
from skyflock.errors import ConfigError
from skyflock.sim.controllers.vicsek import desired_velocity, pack
from skyflock.testing import call


def run_kernel(q, p, nq, nv, eta=0.8, refresh=3):
    ctx = [refresh, 7, 12345]  # refresh index, agent index, noise key
    return call(desired_velocity, q, p, nq, nv, pack(Vicsek(eta=eta)), ctx=ctx)


@settings(max_examples=150, deadline=None)
@given(views(2, 50, 4, 10), st.integers(0, 9999),
       st.tuples(st.floats(-100, 100), st.floats(-100, 100)))  # fmt: skip
def test_equivariance_and_speed(view, seed, shift):
    q, p, nq, nv = view
    assume(np.linalg.norm(p) > 1e-6 and (len(nv) == 0 or np.linalg.norm(nv, axis=1).min() > 1e-6))
    heads = np.vstack([p, nv]) / np.linalg.norm(np.vstack([p, nv]), axis=1, keepdims=True)
    assume(np.linalg.norm(heads.sum(axis=0)) > 1e-3)  # the unit headings do not cancel
    rot, shift = random_rotation(seed, 2), np.array(shift)
    assume(np.linalg.det(rot) > 0)  # the noise turns one way: reflections flip it
    base = run_kernel(q, p, nq, nv)
    assert np.linalg.norm(base) == pytest.approx(Vicsek().v0)
    np.testing.assert_allclose(run_kernel(q + shift, p, nq + shift, nv), base, atol=1e-9)
    np.testing.assert_allclose(run_kernel(rot @ q, rot @ p, nq @ rot.T, nv @ rot.T),
                               rot @ base, atol=1e-7)  # fmt: skip
    order = np.random.default_rng(seed).permutation(len(nq))
    np.testing.assert_allclose(run_kernel(q, p, nq[order], nv[order]), base, atol=1e-9)


def test_noise_is_uniform_of_width_eta():
    """Over many refreshes the heading error is uniform on [-eta/2, eta/2]."""
    eta = 1.2
    angles = []
    for refresh in range(4000):
        out = run_kernel(np.zeros(2), np.array([1.0, 0.0]), np.empty((0, 2)), np.empty((0, 2)),
                         eta, refresh)  # fmt: skip
        angles.append(np.arctan2(out[1], out[0]))
    angles = np.array(angles)
    assert angles.min() >= -eta / 2 and angles.max() <= eta / 2
    assert angles.var() == pytest.approx(eta**2 / 12, rel=0.06)
    # E[cos] = sin(eta/2)/(eta/2) for uniform noise (the v_a bound of a perfectly aligned group)
    assert np.cos(angles).mean() == pytest.approx(np.sin(eta / 2) / (eta / 2), abs=0.005)


def _order(eta):
    base = ['controller.name="vicsek"', "swarm.count=60", "swarm.extent=60",
            "swarm.min_separation=3", 'arena.shape="none"', "run.duration=120",
            "comms.delay=0.2", "noise.outer=0", "sensing.gps_noise=0",
            "vehicle.collision_distance=0.5", f"controller.eta={eta}"]  # fmt: skip
    v = simulate("tiny", base, metrics=False).vel.values[-40:]
    u = v / np.linalg.norm(v, axis=2, keepdims=True)
    return float(np.linalg.norm(u.mean(axis=1), axis=1).mean())


@pytest.mark.slow
def test_order_falls_with_noise():
    order = [_order(eta) for eta in (0.0, 3.0, 2 * np.pi)]
    assert order[0] > 0.99  # noise-free runs align
    assert order[0] > order[1] > order[2]
    assert order[2] < 3 / np.sqrt(60)  # near the 1/sqrt(N) floor of random headings


def _classic(eta, *extra, seed=0):
    """The vicsek1995 preset (N = 400, density 4, periodic box) at noise width eta."""
    return simulate("vicsek1995", [f"controller.eta={eta}", f"run.seed={seed}", *extra])


def _steady(traj):
    v = traj.v_a.values[-67:]  # the last 670 of 2000 steps
    return v.mean(), v.std() / np.sqrt(v.size)


@pytest.mark.parametrize("seed", [0, 1])
def test_classic_noise_free_runs_align(seed):
    assert _steady(_classic(0.0, seed=seed))[0] > 0.99


def test_classic_order_decreases_with_noise_at_density_4():
    order = [_steady(_classic(eta))[0] for eta in (0.5, 2.0, 3.5, 5.0)]
    assert all(a > b + 0.05 for a, b in itertools.pairwise(order)), order


def test_classic_high_noise_sits_on_the_random_heading_floor():
    """eta = 2 pi: headings independent and uniform each step, E[v_a] = sqrt(pi / (4 N))."""
    traj = _classic(2 * np.pi)
    v = traj.v_a.values[1:]  # 200 independent snapshots
    n = traj.sizes["agent"]
    se = v.std() / np.sqrt(v.size)
    assert abs(v.mean() - np.sqrt(np.pi / (4 * n))) < 4 * se


@pytest.mark.parametrize("eta", [0.5, 1.0, 2.0, 3.0])
def test_classic_order_respects_the_noise_bound(eta):
    """v_a <= E[cos xi] = sin(eta/2)/(eta/2): noise added to any heading shrinks the mean
    by that factor; the bound holds up to the O(1/sqrt(N)) alignment with the noise itself."""
    mean, se = _steady(_classic(eta, 'swarm.heading="aligned"'))
    bound = np.sin(eta / 2) / (eta / 2)
    assert mean <= bound + 3 * se + 1 / 400
    if eta == 0.5:
        assert mean > bound - 0.01  # a dense flock nearly saturates it


def test_classic_mode_is_instantaneous_and_periodic():
    traj = simulate("vicsek1995", ["controller.eta=1.0", "run.duration=200",
                                   "run.record_interval=1"], metrics=False)  # fmt: skip
    speed = np.linalg.norm(traj.vel.values, axis=-1)
    np.testing.assert_allclose(speed[1:], 0.03, rtol=1e-12)  # v = v0 (cos, sin) at once
    pos = traj.pos.values
    assert pos.min() >= -5.0 and pos.max() < 5.0
    jump = np.abs(np.diff(pos, axis=0)).max(axis=(1, 2))
    assert jump.max() > 9.0  # someone wrapped around the box


@pytest.mark.parametrize(
    ("override", "field"),
    [("comms.delay=1", "comms.delay"), ("sensing.refresh_period=2", "sensing.refresh_period"),
     ("sensing.gps_noise=0.1", "sensing.gps_noise"), ("noise.outer=0.1", "noise.outer"),
     ('comms.link="lossy"', "comms.link")],
)  # fmt: skip
def test_classic_mode_rejects_delay_lag_and_noise(override, field):
    with pytest.raises(ConfigError, match=f"{field}.*classic"):
        load_scenario("vicsek1995", [override, "run.duration=2000"])


@pytest.mark.parametrize(
    ("overrides", "field"),
    [(["comms.range=5"], "comms.range"),
     (['mission.kind="target"', "mission.target=[1.0, 1.0]"], "mission.kind"),
     (["swarm.extent=11"], "arena.size")],
)  # fmt: skip
def test_periodic_box_checks(overrides, field):
    with pytest.raises(ConfigError, match=field):
        load_scenario("vicsek1995", overrides)
