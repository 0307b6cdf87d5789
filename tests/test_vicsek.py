"""Vicsek 1995 heading rule in the realistic agent model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import random_rotation, views
from skyflock.api import simulate
from skyflock.config.schema import Vicsek
from skyflock.sim.controllers.vicsek import desired_velocity, pack


def run_kernel(q, p, nq, nv, eta=0.8, refresh=3):
    prm = pack(Vicsek(eta=eta))
    prm[2], prm[3] = 12345.0, 7.0  # noise key and agent index
    mission = np.zeros(10)
    mission[9] = refresh
    out = np.empty(2)
    desired_velocity(q, p, nq, nv, prm, np.zeros(2), mission, out)
    return out


@settings(max_examples=150, deadline=None)
@given(views(2, 50, 4, 10), st.integers(0, 9999),
       st.tuples(st.floats(-100, 100), st.floats(-100, 100)))  # fmt: skip
def test_equivariance_and_speed(view, seed, shift):
    q, p, nq, nv = view
    assume(np.linalg.norm(p + nv.sum(axis=0) if len(nv) else p) > 1e-3)
    assume(np.linalg.norm(p) > 1e-6 and (len(nv) == 0 or np.linalg.norm(nv, axis=1).min() > 1e-6))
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
