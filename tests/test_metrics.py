"""Order parameters and fitness on synthetic trajectories with hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from skyflock.config import dump_toml, load_scenario
from skyflock.metrics import fitness, phi_coll, phi_corr, phi_vel, phi_wall, summary
from skyflock.metrics.summary import A_TOL, R_TOL, V_TOL


def synthetic(pos, vel, active=None, collision_steps=None, overrides=()):
    """A Trajectory-shaped Dataset of given arrays (time, agent, axis)."""
    sc = load_scenario("tiny", ["arena.size=200", *overrides])
    n_t, n, _ = pos.shape
    active = np.ones((n_t, n), bool) if active is None else active
    zeros = np.zeros(n_t, np.int64)
    return xr.Dataset(
        {
            "pos": (("time", "agent", "axis"), pos),
            "vel": (("time", "agent", "axis"), vel),
            "active": (("time", "agent"), active),
            "collision_steps": ("time", zeros if collision_steps is None else collision_steps),
            "collision_events": ("time", zeros),
            "neighbors_in_range": ("time", np.ones(n_t)),
            "link_success": ("time", np.ones(n_t)),
        },
        coords={"time": np.arange(n_t, dtype=float)},
        attrs={"scenario": dump_toml(sc), "steps_per_record": 100},
    )


def test_phi_corr_aligned_opposed_and_perpendicular():
    pos = np.zeros((3, 4, 2)) + np.arange(4)[None, :, None] * 10.0
    vel = np.zeros((3, 4, 2))
    vel[0] = [1.0, 0.0]  # all aligned -> 1
    vel[1] = [[1, 0], [-1, 0], [1, 0], [-1, 0]]  # 2 up, 2 down -> (0 - 4) / 12
    vel[2] = [[1, 0], [0, 1], [-1, 0], [0, -1]]  # sum 0 -> -4/12
    got = phi_corr(synthetic(pos, vel)).values
    np.testing.assert_allclose(got, [1.0, -1 / 3, -1 / 3])


def test_phi_corr_matches_pairwise_mean():
    rng = np.random.default_rng(2)
    vel = rng.normal(size=(1, 30, 2))
    u = vel[0] / np.linalg.norm(vel[0], axis=1, keepdims=True)
    cos = u @ u.T
    expected = (cos.sum() - 30) / (30 * 29)
    assert phi_corr(synthetic(rng.normal(size=(1, 30, 2)), vel)).values[0] == pytest.approx(
        expected
    )


def test_inactive_agents_do_not_count():
    vel = np.array([[[2.0, 0.0], [0.0, 4.0], [-9.0, 0.0]]])
    active = np.array([[True, True, False]])
    traj = synthetic(np.zeros((1, 3, 2)), vel, active)
    assert phi_vel(traj).values[0] == pytest.approx(3.0)
    assert phi_corr(traj).values[0] == pytest.approx(0.0)


def test_phi_wall_measures_distance_outside():
    pos = np.array([[[0.0, 0.0], [110.0, 0.0], [-103.0, 104.0]]])  # square of side 200
    traj = synthetic(pos, np.ones((1, 3, 2)))
    assert phi_wall(traj).values[0] == pytest.approx((0 + 10 + 5) / 3)


def test_phi_coll_normalisation():
    steps = np.array([0, 100, 50])  # colliding pairs summed over 100 steps
    traj = synthetic(np.zeros((3, 5, 2)), np.ones((3, 5, 2)), collision_steps=steps)
    np.testing.assert_allclose(phi_coll(traj).values, [0, 1 / 10, 0.5 / 10])


def test_phi_coll_stays_finite_when_the_last_pair_is_gone():
    """The last pair crashes (or every drone has landed): no pair left at the record."""
    active = np.array([[True] * 5, [False] * 5, [False] * 5])
    steps = np.array([0, 40, 0])
    traj = synthetic(np.zeros((3, 5, 2)), np.ones((3, 5, 2)), active, collision_steps=steps)
    np.testing.assert_allclose(phi_coll(traj).values, [0, 40 / 100, 0])
    assert np.isfinite(fitness(traj)["F_coll"])


def test_fitness_by_hand():
    n_t, n = 9, 6
    rng = np.random.default_rng(0)
    pos = rng.uniform(-20, 20, (n_t, n, 2))  # all within range: one cluster of 6
    vel = np.zeros((n_t, n, 2))
    vel[..., 0] = 3.0  # aligned, speed 3 m/s
    traj = synthetic(pos, vel, collision_steps=np.full(n_t, 3))
    parts = fitness(traj)
    sc = load_scenario("tiny")
    v_flock, fifth = sc.controller.v_flock, sc.swarm.count / 5
    # F1 rises as a half-cosine from v_flock - v_tol to v_flock
    x = (3.0 - (v_flock - V_TOL)) / V_TOL
    expected_speed = 0.5 * (1 - math.cos(math.pi * x)) if 0 < x < 1 else float(x >= 1)
    assert parts["F_speed"] == pytest.approx(expected_speed)
    coll = 3 / (100 * n * (n - 1) / 2)
    assert parts["F_coll"] == pytest.approx(A_TOL**2 / (coll + A_TOL) ** 2)
    assert parts["F_disc"] == pytest.approx(1.0)
    assert parts["F_wall"] == pytest.approx(1.0)
    assert parts["F_cluster"] == pytest.approx(1.0 if n >= fifth else 0.0)
    assert parts["F_corr"] == pytest.approx(1.0)
    product = math.prod(v for k, v in parts.items() if k != "fitness")
    assert parts["fitness"] == pytest.approx(product)
    assert R_TOL > 0


def test_fitness_penalises_disconnection_and_small_clusters():
    """Two far groups of 3 (of 12 planned): clusters smaller than N/5 lower F_cluster."""
    n_t = 6
    pos = np.zeros((n_t, 6, 2))
    pos[:, :3, 0] = [0.0, 10.0, 20.0]
    pos[:, 3:, 0] = [500.0, 510.0, 520.0]
    vel = np.zeros((n_t, 6, 2))
    vel[..., 0] = 4.0
    parts = fitness(synthetic(pos, vel))
    fifth = load_scenario("tiny").swarm.count / 5  # 2.4: min cluster 3 > N/5
    assert fifth < 3
    assert parts["F_cluster"] == pytest.approx(1.0)
    pos[:, 5, 0] = 5000.0  # one drone alone: disconnected, min cluster 1
    parts = fitness(synthetic(pos, vel))
    assert parts["F_disc"] == pytest.approx(fifth**2 / (1 + fifth) ** 2)
    x = (1 - 0.0) / fifth
    assert parts["F_cluster"] == pytest.approx(0.5 * (1 - math.cos(math.pi * x)))


def test_phi_corr_ignores_agents_without_heading():
    vel = np.zeros((1, 4, 2))
    vel[0, :2, 0] = 1.0  # two moving along +x, two at rest
    traj = synthetic(np.zeros((1, 4, 2)) + np.arange(4)[None, :, None], vel)
    assert phi_corr(traj).values[0] == pytest.approx(1.0)


def test_summary_uses_the_last_third():
    n_t = 10
    vel = np.zeros((n_t, 3, 2))
    vel[:, :, 0] = np.arange(n_t)[:, None]  # speed = time
    pos = np.zeros((n_t, 3, 2))
    pos[:, :, 0] = [0.0, 5.0, 9.0]
    traj = synthetic(pos, vel)
    s = summary(traj)
    assert s["steady_from_s"] == 6.0
    assert s["phi_vel"] == pytest.approx(np.mean([6, 7, 8, 9]))
