"""Physics of the agent model against closed forms (DESIGN section 2)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import quiet_single
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.sim.init import initial_state
from skyflock.sim.sensing import gps_step, initial_errors, stationary_covariance
from skyflock.sim.step import build_model
from skyflock.sim.vehicle import Vehicle, vehicle_step


def test_relaxation_to_desired_velocity_has_time_constant_tau():
    """No interactions, noise or delay: |v| relaxes to v_flock as (1 - dt/tau)^k."""
    sc = quiet_single(["swarm.speed=0.5", "vehicle.tau=2.0", "run.duration=10",
                       "run.record_interval=0.5"])  # fmt: skip
    traj = simulate(sc, metrics=False)
    speed = np.linalg.norm(traj.vel.values[:, 0], axis=-1)
    steps = traj.time.values / sc.run.dt
    v_flock = sc.controller.v_flock
    exact = v_flock - (v_flock - 0.5) * (1 - sc.run.dt / sc.vehicle.tau) ** steps
    np.testing.assert_allclose(speed, exact, rtol=1e-12)
    # and the continuous limit exp(-t / tau) to O(dt)
    continuous = v_flock - (v_flock - 0.5) * np.exp(-traj.time.values / sc.vehicle.tau)
    np.testing.assert_allclose(speed, continuous, atol=5e-3)


def test_acceleration_clamp_in_a_run():
    """Starting at rest with a fast target speed, |dv|/dt never exceeds a_max."""
    sc = quiet_single(["swarm.speed=0.01", "vehicle.tau=0.1", "vehicle.a_max=2.0",
                       "run.duration=3", "run.record_interval=0.01"])  # fmt: skip
    traj = simulate(sc, metrics=False)
    acc = np.linalg.norm(np.diff(traj.vel.values[:, 0], axis=0), axis=-1) / sc.run.dt
    assert acc.max() <= 2.0 * (1 + 1e-9)
    assert acc.max() >= 2.0 * (1 - 1e-9)  # the clamp is actually reached


@cache
def one_drone_3d():
    """The state of one drone in 3-D, to be filled in by a test."""
    sc = quiet_single(["run.dims=3"])
    return initial_state(sc, build_model(sc))


@settings(max_examples=200, deadline=None)
@given(
    vel=st.lists(st.floats(-20, 20), min_size=3, max_size=3),
    cmd=st.lists(st.floats(-30, 30), min_size=3, max_size=3),
    rate=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    tau=st.floats(0.01, 5.0),
    a_max=st.floats(0.1, 20.0),
)
def test_vehicle_step_respects_limits(vel, cmd, rate, tau, a_max):
    """Before noise, |v' - v| <= a_max dt and |v'| <= v_max, for any input (both: scaling v'
    onto the v_max ball is a projection, which cannot lengthen the step from v inside it),
    and v' is the plain reference a = (v_d - v - e)/tau cut to a_max, v' = v + a dt cut to
    v_max (DESIGN section 2, step 6)."""
    dt, v_max = 0.01, 12.0
    v = np.array([vel]) * min(1.0, v_max / max(np.linalg.norm(vel), 1e-12))
    state = one_drone_3d()
    state.vel[:], state.own_rate[:], state.command[:], state.integ[:] = v, [rate], [cmd], 0.0
    vehicle_step(Vehicle(dt=dt, tau=tau, a_max=a_max, v_max=v_max, k_i=0.0), state)
    out = state.new_vel
    assert np.linalg.norm(out - v) <= a_max * dt * (1 + 1e-9) + 1e-12
    assert np.linalg.norm(out) <= v_max * (1 + 1e-12)
    acc = (np.array(cmd) - v[0] - np.array(rate)) / tau
    acc *= min(1.0, a_max / max(np.linalg.norm(acc), 1e-300))
    ref = v[0] + acc * dt
    ref *= min(1.0, v_max / max(np.linalg.norm(ref), 1e-300))
    np.testing.assert_allclose(out[0], ref, rtol=1e-12, atol=1e-12)


def _free_diffusion(dt: float, dims: int = 2):
    """2000 drones with no interactions and a huge tau: velocity is pure outer noise."""
    return load_scenario("default", [
        "swarm.count=2000", 'swarm.placement="grid"', "swarm.extent=20000",
        'arena.shape="none"', "comms.range=0.001", "comms.delay=0", "sensing.gps_noise=0",
        "swarm.speed=0", "vehicle.tau=1e9", "noise.outer=0.2", f"run.dt={dt}",
        "sensing.refresh_period=0.2", "run.duration=2", "run.record_interval=0.5",
        f"run.dims={dims}", "mission.target=" + ("[0.0, 0.0]" if dims == 2 else "[0.0, 0.0, 0.0]"),
    ])  # fmt: skip


@pytest.mark.parametrize("dt", [0.01, 0.002])
def test_outer_noise_variance_grows_as_2_sigma_t(dt):
    """Var(v) per axis = 2 sigma_out t, whatever dt (noise scaled with sqrt(dt))."""
    sc = _free_diffusion(dt)
    traj = simulate(sc, metrics=False)
    for t in (1.0, 2.0):
        v = traj.vel.sel(time=t).values
        var = v.var(axis=0)  # per axis, over 2000 drones
        # sampling error of a variance from 2000 samples: sqrt(2/2000) = 3 %
        np.testing.assert_allclose(var, 2 * 0.2 * t, rtol=0.12)
    pooled = traj.vel.sel(time=2.0).values.var()
    assert abs(pooled / (2 * 0.2 * 2.0) - 1) < 0.08


def test_outer_noise_variance_in_3d():
    traj = simulate(_free_diffusion(0.01, dims=3), metrics=False)
    var = traj.vel.sel(time=2.0).values.var(axis=0)
    np.testing.assert_allclose(var, 0.8, rtol=0.12)


GPS = dict(h=0.2, damping=0.1, spring=0.005, noise=0.005)


def test_gps_discrete_stationary_covariance_is_fixed_point():
    from skyflock.sim.sensing import transition

    a, b = transition(*GPS.values())
    p = stationary_covariance(*GPS.values())
    np.testing.assert_allclose(a @ p @ a.T + np.outer(b, b), p, rtol=1e-10)


def test_gps_stationary_spread_close_to_continuous_limit():
    """Var(rate) -> sigma_gps and Var(err) -> sigma_gps / k as lambda t_s, k t_s^2 -> 0."""
    p = stationary_covariance(*GPS.values())
    assert p[1, 1] == pytest.approx(GPS["noise"], rel=0.03)
    assert p[0, 0] == pytest.approx(GPS["noise"] / GPS["spring"], rel=0.03)
    fine = stationary_covariance(0.002, 0.1, 0.005, 0.005)
    assert fine[1, 1] == pytest.approx(0.005, rel=1e-3)
    assert fine[0, 0] == pytest.approx(1.0, rel=1e-3)


def test_gps_process_reaches_documented_spread():
    """Stepping the process from zero gives the stationary (co)variance."""
    rng = np.random.default_rng(5)
    n = 4000
    err, rate = np.zeros((n, 2)), np.zeros((n, 2))
    gain = np.sqrt(2 * GPS["damping"] * GPS["noise"] * GPS["h"])
    # relaxation time ~ 1/(lambda/2) = 20 s of simulated time = 100 refreshes; run 1500
    for _ in range(1500):
        gps_step(err, rate, rng.standard_normal((n, 2)), GPS["h"], GPS["damping"],
                 GPS["spring"], gain)  # fmt: skip
    p = stationary_covariance(*GPS.values())
    assert err.var() == pytest.approx(p[0, 0], rel=0.06)
    assert rate.var() == pytest.approx(p[1, 1], rel=0.06)


def test_gps_initial_errors_are_stationary():
    rng = np.random.default_rng(7)
    err, rate = initial_errors(rng, (20000, 2), *GPS.values())
    p = stationary_covariance(*GPS.values())
    assert err.var() == pytest.approx(p[0, 0], rel=0.03)
    assert rate.var() == pytest.approx(p[1, 1], rel=0.03)
    assert np.mean(err * rate) == pytest.approx(p[0, 1], abs=0.03 * np.sqrt(p[0, 0] * p[1, 1]))


def test_positions_move_with_old_velocity():
    """x_{k+1} = x_k + v_k dt exactly (v_k from the start of the step)."""
    sc = quiet_single(["swarm.speed=0.5", "run.duration=1", "run.record_interval=0.01"])
    traj = simulate(sc, metrics=False)
    x, v = traj.pos.values[:, 0], traj.vel.values[:, 0]
    np.testing.assert_allclose(x[1:], x[:-1] + v[:-1] * sc.run.dt, rtol=0, atol=1e-12)


def test_head_on_pass_is_one_collision_event():
    """Two drones fly through each other (no interactions): one event, exact pair-steps."""
    from skyflock.record.recording import ACC_COLL_EVENTS, ACC_COLL_STEPS, ACC_SIZE
    from skyflock.sim import controllers
    from skyflock.sim.collisions import collision_candidates
    from skyflock.sim.init import arena_array, mission_array
    from skyflock.sim.loop import Loop

    sc = quiet_single(["swarm.count=2", "comms.range=0.001", 'swarm.placement="grid"',
                       "swarm.extent=40", "run.duration=10"])  # fmt: skip
    m = build_model(sc)
    st = initial_state(sc, m)
    st.pos[:] = [[-20.0, 0.3], [20.0, 0.0]]
    st.vel[:] = [[4.0, 0.0], [-4.0, 0.0]]
    st.command[:] = st.vel
    st.hist_vel[:] = st.vel
    acc = np.zeros(ACC_SIZE, np.int64)
    ii, jj = collision_candidates(m.collisions, st)
    params = controllers.agent_params(sc)
    n_steps = 1000
    loop = Loop(controllers.get(sc.controller.name), m, params, arena_array(sc))
    loop.steps(st, None, 0, n_steps, mission_array(sc), np.empty((0, 2, 2)),
               np.zeros((50, 2, 2, 2)), ii, jj, acc)  # fmt: skip
    # relative x after k steps: 40 - 8 * 0.01 * k; in contact while sqrt(dx^2 + 0.3^2) < 3
    k = np.arange(1, n_steps + 1)
    dx = 40.0 - 8.0 * sc.run.dt * k
    expected = int((np.hypot(dx, 0.3) < 3.0).sum())
    assert acc[ACC_COLL_EVENTS] == 1
    assert acc[ACC_COLL_STEPS] == expected
    assert expected > 50


def _crash_scene(n: int):
    """n drones at rest, crash mode, no interactions; (scenario, model, state)."""
    sc = quiet_single([f"swarm.count={n}", "comms.range=0.001", 'swarm.placement="grid"',
                       "swarm.extent=40", 'vehicle.collisions="crash"'])  # fmt: skip
    m = build_model(sc)
    return sc, m, initial_state(sc, m)


@settings(max_examples=40, deadline=None)
@given(xy=st.lists(st.tuples(st.floats(0, 8), st.floats(0, 8)), min_size=3, max_size=8),
       order=st.randoms(use_true_random=False))  # fmt: skip
def test_crashes_do_not_depend_on_the_order_of_the_candidate_list(xy, order):
    """Crash mode: every active drone within r_coll of another active drone leaves the flock
    (a brute-force check over all pairs), whatever order the Verlet list is visited in."""
    from skyflock.record.recording import ACC_COLL_EVENTS, ACC_COLL_STEPS, ACC_SIZE
    from skyflock.sim.collisions import collision_candidates, count_collisions
    from skyflock.sim.energy import CRASH

    sc, m, st0 = _crash_scene(len(xy))
    st0.pos[:] = xy
    st0.prev_pos[:] = [[100.0 * i, 0.0] for i in range(len(xy))]  # every contact is new
    ii, jj = collision_candidates(m.collisions, st0)
    perm = list(range(ii.size))
    order.shuffle(perm)
    d = np.linalg.norm(st0.pos[:, None] - st0.pos[None], axis=-1)
    touching = d < sc.vehicle.collision_distance
    np.fill_diagonal(touching, False)
    for rows in (np.arange(ii.size), np.array(perm, np.int64)):
        st1 = st0._replace(**{f: getattr(st0, f).copy() for f in ("active", "off_time",
                                                                    "off_cause", "vel",
                                                                    "new_vel")})  # fmt: skip
        acc = np.zeros(ACC_SIZE, np.int64)
        count_collisions(m.collisions, st1, ii[rows], jj[rows], acc, 1.0)
        assert acc[ACC_COLL_STEPS] == acc[ACC_COLL_EVENTS] == touching.sum() // 2
        np.testing.assert_array_equal(~st1.active, touching.any(axis=1))
        assert (st1.off_cause[~st1.active] == CRASH).all()


def test_the_collision_list_is_kept_while_the_swarm_moves_as_a_whole():
    """A list rebuilt inside the loop is kept while the swarm then translates rigidly: after
    99 more steps (further than skin / 2) the list and its build positions are those of the
    rebuild. (Inlined into the loop, numba 0.68 lost the write of the build positions, and
    the list was rebuilt at every step: 10x the cost of the collision stage.)"""
    from skyflock.record.recording import ACC_SIZE
    from skyflock.sim import controllers
    from skyflock.sim.collisions import collision_candidates
    from skyflock.sim.init import arena_array, mission_array
    from skyflock.sim.loop import Loop

    sc, m, state = _crash_scene(9)
    state.pos[:] = 6.0 * np.stack(np.meshgrid(np.arange(3), np.arange(3)), -1).reshape(9, 2)
    state.prev_pos[:] = state.pos
    state.hist_pos[:] = state.pos
    state.vel[:] = [4.0, 0.0]
    state.command[:] = state.vel
    state.hist_vel[:] = state.vel
    ii, jj = collision_candidates(m.collisions, state)
    state.built_pos[0] -= 10.0  # as if drone 0 had moved 10 m: the first step rebuilds
    loop = Loop(controllers.get(sc.controller.name), m, controllers.agent_params(sc),
                arena_array(sc))  # fmt: skip
    args = (mission_array(sc), np.empty((0, 9, 2)), np.zeros((50, 2, 9, 2)))
    acc = np.zeros(ACC_SIZE, np.int64)
    ii, jj, _ = loop.steps(state, None, 0, 1, *args, ii, jj, acc)
    assert ii.size == 20  # 6 m apart, within r_coll + skin = 9 m: sides and diagonals
    built = state.pos.copy()
    np.testing.assert_array_equal(state.built_pos, built)  # rebuilt at step 0
    got_ii, got_jj, _ = loop.steps(state, None, 1, 99, *args, ii, jj, acc)
    moved = state.pos - built
    np.testing.assert_allclose(moved, moved[[0] * 9], atol=1e-9)  # rigidly,
    assert np.linalg.norm(moved[0]) > 0.5 * m.collisions.skin  # further than skin / 2
    np.testing.assert_array_equal(state.built_pos, built)
    assert np.shares_memory(got_ii, ii) and np.shares_memory(got_jj, jj)
