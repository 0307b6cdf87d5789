"""Actuator faults (a_r = alpha_f + beta_f a_c) and their online least-squares estimation."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.errors import ConfigError

FLOCK = ["swarm.count=30", "noise.outer=0.001", "swarm.extent=150", "arena.size=200",
         "faults.agents=[0, 1, 2]"]  # fmt: skip


@pytest.mark.parametrize("estimator", ["batch", "rls"])
def test_estimators_recover_an_injected_fault(estimator):
    """The flock's manoeuvres vary the commands; tolerance 0.05 (noise: 0.45 m/s^2 per step)."""
    traj = simulate("default", [*FLOCK, "faults.additive=[0.5, -0.3]", "faults.multiplicative=0.7",
                                f'faults.estimator="{estimator}"', "run.duration=120"],
                    metrics=False)  # fmt: skip
    late = traj.fault_estimate.values[60:]  # the second minute
    assert np.isfinite(late[..., 0]).mean() > 0.5  # identifiable most of the time
    est = np.nanmedian(late, axis=0)  # straight cruising spells are reported as NaN
    np.testing.assert_allclose(est[:3], [[0.5, -0.3, 0.7]] * 3, atol=0.05)
    np.testing.assert_allclose(np.median(est[3:], axis=0), [0.0, 0.0, 1.0], atol=0.05)
    assert list(traj.param.values) == ["alpha_x", "alpha_y", "beta"]


@pytest.mark.parametrize("estimator", ["batch", "rls"])
def test_noise_free_estimates_are_exact(estimator):
    traj = simulate("default", [*FLOCK, "noise.outer=0", "faults.additive=[0.5, -0.3]",
                                "faults.multiplicative=0.7", f'faults.estimator="{estimator}"',
                                "run.duration=60"], metrics=False)  # fmt: skip
    np.testing.assert_allclose(traj.fault_estimate.values[-1, :3], [[0.5, -0.3, 0.7]] * 3,
                               atol=1e-6)  # fmt: skip


@pytest.mark.parametrize("estimator", ["batch", "rls"])
def test_a_constant_command_is_reported_as_not_identifiable(estimator):
    """A hovering drone commands a = 0 throughout: beta has nothing to scale. (With an
    additive fault it would drift, react, and the transient would make beta identifiable.)"""
    hover = ["swarm.count=1", 'arena.shape="none"', "swarm.speed=0", "swarm.extent=0.001",
             'mission.kind="target"', "mission.target=[0.0, 0.0]", "mission.radius=100000",
             "sensing.gps_noise=0", "noise.outer=0", "faults.agents=[0]",
             "faults.multiplicative=0.5", "run.duration=30",
             f'faults.estimator="{estimator}"', "vehicle.integral_gain=0"]  # fmt: skip
    traj = simulate("default", hover, metrics=False)
    assert np.isnan(traj.fault_estimate.values[1:]).all()


def test_compensation_reduces_the_tracking_error():
    """Faulty drones fly off the flock's velocity; compensated, they keep up (measured 2.52
    m/s without, 0.95 m/s with, against about 1.6 m/s for all drones before the fault)."""
    base = [*FLOCK, "faults.additive=[1.0, -0.6]", "faults.multiplicative=0.5",
            "faults.start=20", 'faults.estimator="rls"', "run.duration=200"]  # fmt: skip

    def deviation(compensate):
        v = simulate("default", [*base, f"faults.compensate={compensate}"], metrics=False)
        v = v.vel.values
        return np.linalg.norm(v[100:, :3] - v[100:, 3:].mean(axis=1, keepdims=True), axis=-1)

    assert deviation("true").mean() < 0.6 * deviation("false").mean()


def test_faults_switch_on_at_their_start_time():
    traj = simulate("default", [*FLOCK, "noise.outer=0", "faults.additive=[0.5, -0.3]",
                                "faults.start=30", 'faults.estimator="batch"',
                                "faults.window=5", "run.duration=60"], metrics=False)  # fmt: skip
    est = traj.fault_estimate.values[:, 0]
    for rows, want in ((est[6:31], [0.0, 0.0, 1.0]), (est[36:], [0.5, -0.3, 1.0])):
        valid = rows[np.isfinite(rows[:, 0])]  # windows ending before / starting after 30 s
        assert len(valid) > 5
        np.testing.assert_allclose(valid, [want] * len(valid), atol=1e-6)


@pytest.mark.parametrize(
    ("override", "field"),
    [("faults.agents=[30]", "faults.agents"),
     ("faults.additive=[1.0, 2.0, 3.0]", "faults.additive"),
     ("faults.compensate=true", "faults.compensate"),
     ("faults.multiplicative=0", "faults.multiplicative"),
     ("faults.forgetting=1.5", "faults.forgetting")],
)  # fmt: skip
def test_bad_fault_input_is_a_config_error(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_scenario("default", ["swarm.count=30", "faults.agents=[0]", override])
