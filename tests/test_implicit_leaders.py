"""Multiple implicit leaders (Su, Wang and Lin 2009): roles, and the flock they lead."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import random_rotation, views
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.controllers import ImplicitLeaders
from skyflock.errors import ConfigError
from skyflock.metrics.olfati import relative_connectivity, velocity_mismatch
from skyflock.sim.controllers import agent_params
from skyflock.sim.controllers.implicit_leaders import (
    INFORMED,
    USE_MISSION,
    acceleration,
    informed_agents,
    pack,
)
from skyflock.testing import call

TARGET = np.array([150.0, 100.0])


def test_roles_count_selection_and_groups():
    sc = load_scenario("implicit_leaders")
    rows = agent_params(sc)
    informed = np.flatnonzero(rows[:, INFORMED] > 0.0)
    assert len(informed) == 10
    np.testing.assert_array_equal(informed, informed_agents(sc))
    # no leader_targets: the informed agents follow the mission's target, read at run time
    assert np.all(rows[informed, INFORMED] == USE_MISSION)
    assert np.all(rows[:, INFORMED + 1 :] == 0.0)
    other = informed_agents(load_scenario("implicit_leaders", ["run.seed=1"]))
    assert not np.array_equal(informed, other)
    by_index = load_scenario("implicit_leaders", ['controller.selection="index"',
                                                   "controller.informed_count=4"])  # fmt: skip
    np.testing.assert_array_equal(informed_agents(by_index), np.arange(4))
    groups = load_scenario(
        "implicit_leaders",
        ["controller.informed_count=6", "controller.leader_targets=[[10.0, 0.0], [0.0, 20.0]]"],
    )
    group_rows = agent_params(groups)[informed_agents(groups)]
    assert np.all(group_rows[:, INFORMED] == 1.0)
    targets = group_rows[:, INFORMED + 1 : INFORMED + 3]
    np.testing.assert_allclose(targets[::2], [[10.0, 0.0]] * 3)
    np.testing.assert_allclose(targets[1::2], [[0.0, 20.0]] * 3)


@pytest.mark.parametrize(
    "overrides, field",
    [
        (['mission.kind="none"'], "controller.leader_targets"),
        (["controller.informed_count=101"], "controller.informed_count"),
        (["controller.leader_targets=[[1.0, 2.0, 3.0]]"], "controller.leader_targets"),
    ],
)
def test_bad_roles_are_config_errors(overrides, field):
    with pytest.raises(ConfigError) as info:
        load_scenario("implicit_leaders", overrides)
    assert info.value.field == field


@pytest.mark.slow
def test_ten_percent_informed_lead_everyone_to_the_target():
    traj = simulate("implicit_leaders", ["run.duration=600"], metrics=False)
    assert relative_connectivity(traj).values[-1] == pytest.approx(1.0)
    assert velocity_mismatch(traj).values[-1] < 1e-4
    centroid = traj.pos.isel(time=-1).mean("agent").values
    assert np.linalg.norm(centroid - TARGET) < 15.0
    speed = np.linalg.norm(traj.vel.isel(time=-1).values, axis=-1)
    assert speed.max() < 0.05  # everyone has the leaders' (zero) final velocity


@pytest.mark.slow
def test_without_informed_agents_the_flock_does_not_reach_the_target():
    traj = simulate("implicit_leaders", ["controller.informed_count=0", "run.duration=200"],
                    metrics=False)  # fmt: skip
    centroid = traj.pos.mean("agent").values
    start, end = (np.linalg.norm(c - TARGET) for c in (centroid[0], centroid[-1]))
    assert end > 0.95 * start


@settings(max_examples=100, deadline=None)
@given(views(2, 10, 3, 10), st.integers(0, 9999), st.sampled_from([0.0, 1.0, 2.0]),
       st.tuples(st.floats(-100, 100), st.floats(-100, 100)))  # fmt: skip
def test_equivariance_for_every_role(view, seed, role, shift):
    """Uninformed (0), group target (1) or mission target (2): translation, rotation, order."""
    q, p, nq, nv = view
    assume(len(nq) == 0 or np.linalg.norm(nq - q, axis=1).min() > 1e-6)
    rot, shift = random_rotation(seed, 2), np.array(shift)
    target = np.array([20.0, -5.0])

    def u(q, p, nq, nv, target):
        prm = pack(ImplicitLeaders())
        prm[INFORMED] = role
        prm[INFORMED + 1 : INFORMED + 3] = target
        mission = np.zeros(10)
        mission[0], mission[3:5] = 1.0, target
        return call(acceleration, q, p, nq, nv, prm, np.zeros(3), mission)

    base = u(q, p, nq, nv, target)
    np.testing.assert_allclose(u(q + shift, p, nq + shift, nv, target + shift), base, atol=1e-7)
    np.testing.assert_allclose(u(rot @ q, rot @ p, nq @ rot.T, nv @ rot.T, rot @ target),
                               rot @ base, atol=1e-8)  # fmt: skip
    order = np.random.default_rng(seed).permutation(len(nq))
    np.testing.assert_allclose(u(q, p, nq[order], nv[order], target), base, atol=1e-9)
