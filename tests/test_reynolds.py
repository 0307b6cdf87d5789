"""Reynolds boids baseline: invariants and separation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import random_rotation, views
from skyflock.api import simulate
from skyflock.config.controllers import Reynolds
from skyflock.metrics import summary
from skyflock.sim.controllers.reynolds import desired_velocity, pack
from skyflock.testing import call


def run_kernel(q, p, nq, nv, target=None):
    mission = np.zeros(10)
    if target is not None:
        mission[:3] = [1.0, 5.0, 20.0]
        mission[3 : 3 + len(target)] = target
    return call(desired_velocity, q, p, nq, nv, pack(Reynolds()), np.zeros(3), mission)


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from([2, 3]).flatmap(lambda d: st.tuples(views(d, 30, 4, 10), st.integers(0, 9999))),
    arrays(np.float64, (3,), elements=st.floats(-100, 100)),
)
def test_equivariance(case, shift):
    (q, p, nq, nv), seed = case
    assume(len(nq) == 0 or np.linalg.norm(nq - q, axis=1).min() > 1e-6)
    assume(np.linalg.norm(p) > 1e-3)
    dim = len(q)
    shift = shift[:dim]
    rot = random_rotation(seed, dim)
    target = np.full(dim, 50.0)
    base = run_kernel(q, p, nq, nv, target)
    np.testing.assert_allclose(run_kernel(q + shift, p, nq + shift, nv, target + shift), base,
                               atol=1e-7)  # fmt: skip
    np.testing.assert_allclose(run_kernel(rot @ q, rot @ p, nq @ rot.T, nv @ rot.T, rot @ target),
                               rot @ base, atol=1e-8)  # fmt: skip
    order = np.random.default_rng(seed).permutation(len(nq))
    np.testing.assert_allclose(run_kernel(q, p, nq[order], nv[order], target), base, atol=1e-9)


def test_speed_stays_within_its_limits():
    rng = np.random.default_rng(1)
    cfg = Reynolds()
    for _ in range(200):
        q, p = rng.uniform(-20, 20, 2), rng.normal(0, 3, 2)
        out = run_kernel(q, p, rng.uniform(-20, 20, (6, 2)), rng.normal(0, 3, (6, 2)))
        assert cfg.v_min - 1e-9 <= np.linalg.norm(out) <= cfg.v_max + 1e-9


@pytest.mark.slow
def test_separation_keeps_agents_apart():
    base = ['controller.name="reynolds"', "run.duration=120", "swarm.count=30",
            "swarm.extent=100", 'arena.shape="none"']  # fmt: skip
    kept = summary(simulate("tiny", base))
    crowded = summary(simulate("tiny", [*base, "controller.k_sep=0"]))
    assert kept["collision_events_total"] == 0
    assert kept["min_distance_run"] > 3.0
    assert crowded["collision_events_total"] > 0
