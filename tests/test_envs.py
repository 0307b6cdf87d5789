"""The learning environments (issue 15): the simulator's physics, stepped by refresh.

Small swarms, one scenario for the module: each compiled variant costs a cold compile.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test

from skyflock.config.loader import load_scenario
from skyflock.envs import BatchedSwarms, FlockingEnv, Swarm, SwarmEnv, SwarmVectorEnv
from skyflock.envs.rewards import RewardWeights, combine, reward_weights, terms
from skyflock.errors import ConfigError
from skyflock.geometry.layout import TARGET
from skyflock.sim.controllers import policy, vasarhelyi
from skyflock.sim.controllers.registry import agent_params
from skyflock.sim.run import run

N = 8  # drones; K = N - 1 slots hold every neighbour


@pytest.fixture(scope="module")
def scenario():
    # 1 s delay (the default preset's) and GPS noise: observations are delayed and noisy
    return load_scenario("tiny", [f"swarm.count={N}", "run.duration=4", "comms.delay=1.0"])


def vasarhelyi_commands(obs, sw, prm, dim=2):
    """Each flying drone's vasarhelyi command, computed from its observation alone (plus
    the scenario's arena and target, which the controller is also given)."""
    k_slots = (obs.shape[1] - (3 * dim + 3)) // (2 * dim + 2)
    blind = sw.mission.copy()
    blind[0] = 0.0
    cmd = np.zeros((obs.shape[0], dim))
    for i in np.flatnonzero(sw.st.active):
        own_pos, own_vel = obs[i, :dim].copy(), obs[i, dim : 2 * dim].copy()
        slots = obs[i, 3 * dim + 3 :].reshape(k_slots, 2 * dim + 2)
        got = slots[slots[:, 0] == 1.0]
        vasarhelyi.kernel(own_pos, own_vel, np.ascontiguousarray(own_pos + got[:, 1 : 1 + dim]),
                          got[:, 1 + dim : 1 + 2 * dim].copy(), got[:, -1].copy(), prm,
                          sw.arena, sw.mission if sw.st.informed[i] else blind,
                          np.zeros(3, np.int64), cmd[i])  # fmt: skip
    return cmd


def test_vasarhelyi_on_observations_reproduces_the_simulator(scenario):
    rec = run(scenario)
    sw = Swarm(scenario, neighbours=N - 1)
    obs = sw.reset()
    prm = agent_params(scenario)[0]
    every = round(scenario.run.record_interval / scenario.run.dt)
    checked = 0
    while not sw.done:
        obs = sw.step(vasarhelyi_commands(obs, sw, prm))
        if sw.k % every == 0:
            np.testing.assert_array_equal(sw.st.pos, rec.pos[sw.k // every])
            np.testing.assert_array_equal(sw.st.vel, rec.vel[sw.k // every])
            checked += 1
    assert checked == rec.pos.shape[0] - 1
    # the observations are what a controller sees: delayed by 1 s, so ages = 1 s
    ages = obs[:, 3 * 2 + 3 :].reshape(N, N - 1, 6)[..., -1]
    assert set(np.unique(ages)) <= {0.0, 1.0} and (ages == 1.0).any()


def test_policy_controller_sees_the_environments_observation(scenario):
    sc = scenario.model_copy(update={"controller": policy.Params(neighbours=3)})
    rec = run(sc)
    sw = Swarm(sc, neighbours=3)
    obs = sw.reset()
    prm = agent_params(sc)[0]
    out = np.zeros((N, 2))
    while not sw.done:
        policy.act_all(obs, 2, prm, sw.arena[0], sw.st.active, out)
        obs = sw.step(out)
    np.testing.assert_array_equal(sw.st.pos, rec.pos[-1])
    assert not np.allclose(rec.pos[-1], rec.pos[0])  # it flies


def test_pettingzoo_api_and_seed(scenario):
    parallel_api_test(FlockingEnv(scenario, neighbours=3), num_cycles=25)
    parallel_seed_test(lambda: FlockingEnv(scenario, neighbours=3), num_cycles=10)


def test_gymnasium_check_env(scenario):
    env = SwarmEnv(scenario, neighbours=3)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape == (N, policy.obs_size(3, 2))


@pytest.mark.parametrize("accel", [False, True])
def test_batch_swarm_b_is_the_run_of_its_seed(scenario, accel):
    batch = BatchedSwarms(scenario, 3, root_seed=7, neighbours=3, accel=accel, threads=2)
    obs = batch.reset()
    assert len(set(batch.seeds)) == 3
    assert batch.seeds == BatchedSwarms(scenario, 3, root_seed=7).seeds
    ones = [Swarm(scenario, neighbours=3, accel=accel) for _ in range(3)]
    for b, one in enumerate(ones):
        np.testing.assert_array_equal(obs[b], one.reset(batch.seeds[b]))
    rng = np.random.default_rng(1)
    for _ in range(4):  # commands that differ by drone and swarm
        cmd = obs[:, :, 2:4] + rng.uniform(-1, 1, obs[:, :, 2:4].shape)
        obs = batch.step(cmd)
        for b, one in enumerate(ones):
            np.testing.assert_array_equal(obs[b], one.step(cmd[b]))
            np.testing.assert_array_equal(batch.swarms[b].st.pos, one.st.pos)
    rewards = batch.rewards()  # one compiled pass for the batch, as swarm by swarm
    for b, one in enumerate(ones):
        st, v_flock = one.st, batch.weights.preferred_speed
        parts = terms(scenario, st.pos, st.vel, st.active, one.mission, one.arena, v_flock)
        np.testing.assert_array_equal(rewards[b], combine(batch.weights, parts, st.active))
    before, k = obs.copy(), batch.ks.copy()  # a skipped swarm is left as it is
    obs = batch.step(cmd, skip=[True, False, True])
    np.testing.assert_array_equal(obs[[0, 2]], before[[0, 2]])
    np.testing.assert_array_equal(obs[1], ones[1].step(cmd[1]))
    assert (batch.ks - k).tolist() == [0, ones[1].refresh_steps, 0]
    with pytest.raises(ConfigError, match="command"):
        batch.step(np.full_like(cmd, np.nan))
    with pytest.raises(ConfigError, match=r"shape \(3, 8, 2\)"):
        batch.step(cmd[:2])
    batch.close()


def test_vector_env_is_gymnasiums_sync_vector_env_of_swarm_envs(scenario):
    import gymnasium as gym

    seeds = [11, 12]
    ours = SwarmVectorEnv(scenario, 2, neighbours=3, threads=2)
    ref = gym.vector.SyncVectorEnv([lambda: SwarmEnv(scenario, neighbours=3)] * 2)
    assert ours.observation_space == ref.observation_space
    assert ours.action_space == ref.action_space
    a, _ = ours.reset(seed=seeds)
    b, _ = ref.reset(seed=seeds)
    np.testing.assert_array_equal(a, b)
    ours.action_space.seed(3)
    steps = round(scenario.run.duration / scenario.sensing.refresh_period)
    ends = 0
    for _ in range(steps + 3):  # through the truncation and the autoreset after it
        act = ours.action_space.sample()
        got, want = ours.step(act), ref.step(act)
        for x, y in zip(got[:4], want[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        ends += int(got[3].all())
    assert ends == 1
    ours.close()
    with pytest.raises(ConfigError, match="seed"):
        ours.reset(seed=[1, 2, 3])
    with pytest.raises(ConfigError, match="action"):
        SwarmVectorEnv(scenario, 2, action="accel")


def reference_terms(sc, pos, vel, active, mission, arena, v_flock):
    """The reward terms by dense NumPy arrays over all pairs (the slow reference)."""
    n = pos.shape[0]
    diff = pos[:, None, :] - pos[None, :, :]
    if sc.arena.period > 0:
        diff[..., :2] -= sc.arena.period * np.round(diff[..., :2] / sc.arena.period)
    dist = np.sqrt((diff**2).sum(-1))
    pair = active[:, None] & active[None, :] & ~np.eye(n, dtype=bool)
    near = pair & (dist <= sc.comms.range)
    speed = np.linalg.norm(vel, axis=1)
    unit = vel / np.maximum(speed, 1e-12)[:, None]
    count = near.sum(1)
    half = 0.5 * arena[1]
    edge = {1.0: np.abs(pos[:, :2]).max(axis=1), 2.0: np.linalg.norm(pos[:, :2], axis=1)}
    out = {
        "speed": -np.abs(speed - v_flock) / v_flock,
        "collisions": -(pair & (dist < sc.vehicle.collision_distance)).sum(1).astype(float),
        "disconnection": -(count == 0).astype(float),
        "walls": -np.maximum(0.0, edge[arena[0]] - half) if arena[0] in edge else np.zeros(n),
        "correlation": np.where(
            count > 0, ((unit @ unit.T) * near).sum(1) / np.maximum(count, 1), 0.0
        ),
        "target_distance": np.zeros(n),
        "arrival": np.zeros(n),
    }
    if mission[0] == TARGET:
        to_target = np.linalg.norm(pos - mission[3 : 3 + pos.shape[1]], axis=1)
        out["target_distance"] = -to_target / sc.arena.size
        out["arrival"] = (to_target <= mission[1]).astype(float)
    return {name: np.where(active, value, 0.0) for name, value in out.items()}


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 30), dim=st.sampled_from([2, 3]), shape=st.sampled_from([0.0, 1.0, 2.0]),
       periodic=st.booleans(), target=st.booleans(), seed=st.integers(0, 2**32 - 1))  # fmt: skip
def test_reward_terms_match_the_dense_reference(scenario, n, dim, shape, periodic, target, seed):
    rng = np.random.default_rng(seed)
    over = ["arena.shape='periodic'", "arena.size=200", "comms.range=60"] if periodic else []
    sc = load_scenario("tiny", [f"swarm.count={N}", *over])
    pos = rng.uniform(-150, 150, (n, dim))  # some outside a 200 m arena, pairs at all ranges
    pos[: n // 2] = rng.uniform(-3, 3, (n // 2, dim))  # and a dense clump that collides
    vel = rng.normal(0, 3, (n, dim))
    vel[0] = 0.0  # a drone at rest
    active = rng.random(n) < 0.8
    mission = np.zeros(9)
    if target:
        mission[[0, 1]] = TARGET, 20.0
        mission[3 : 3 + dim] = rng.uniform(-50, 50, dim)
    arena = np.array([0.0 if periodic else shape, 200.0, 0.0])
    got = terms(sc, pos, vel, active, mission, arena, 4.0)
    want = reference_terms(sc, pos, vel, active, mission, arena, 4.0)
    for name in want:
        np.testing.assert_allclose(got[name], want[name], rtol=1e-12, atol=1e-12, err_msg=name)


def test_reward_terms_on_a_placed_state(scenario):
    pos = np.array([[0.0, 0.0], [0.5, 0.0], [300.0, 0.0]])  # a touching pair, one outside
    vel = np.array([[4.0, 0.0], [-4.0, 0.0], [0.0, 2.0]])
    active = np.ones(3, bool)
    arena = np.array([1.0, 200.0, 0.0])  # a 200 m square
    parts = terms(scenario, pos, vel, active, np.zeros(9), arena, 4.0)
    np.testing.assert_allclose(parts["collisions"], [-1, -1, 0])
    np.testing.assert_allclose(parts["disconnection"], [0, 0, -1])
    np.testing.assert_allclose(parts["walls"], [0, 0, -200.0])
    np.testing.assert_allclose(parts["correlation"], [-1, -1, 0])
    np.testing.assert_allclose(parts["speed"], [0, 0, -0.5])
    team = combine(RewardWeights(shared=1.0), parts, active)
    assert np.ptp(team) == 0.0
    # the product form: f_speed f_coll f_disc f_wall f_corr (the default)
    np.testing.assert_allclose(combine(RewardWeights(), parts, active), [0, 0, 0])
    w = RewardWeights(collisions=2.0, disconnection=0.0, correlation=0.0, walls=0.001)
    np.testing.assert_allclose(combine(w, parts, active), [0.25, 0.25, 0.5 * np.exp(-0.4)])
    summed = combine(RewardWeights(form="sum", walls=0.1), parts, active)
    np.testing.assert_allclose(summed, [-1 - 1, -1 - 1, -0.5 - 1 - 20])
    with pytest.raises(ConfigError, match=r"reward\.speed: got -1.0; allowed: >= 0 with"):
        reward_weights({"speed": -1.0}, scenario)


def test_reward_weights_come_from_the_scenario(scenario):
    sc = load_scenario("tiny", [f"swarm.count={N}", "reward.shared=1.0", "reward.walls=2.5"])
    assert FlockingEnv(sc).weights == sc.reward
    mixed = reward_weights({"walls": 0.0}, sc)  # a table replaces only its own fields
    assert (mixed.shared, mixed.walls, mixed.speed) == (1.0, 0.0, 1.0)
    assert reward_weights(None, scenario) == RewardWeights()
    with pytest.raises(ConfigError, match=r"reward\.shared"):
        load_scenario("tiny", ["reward.shared=2.0"])


def test_bad_reward_and_weights_name_the_field(scenario, tmp_path):
    with pytest.raises(ConfigError, match=r"reward\.shared"):
        reward_weights({"shared": 2.0}, scenario)
    with pytest.raises(ConfigError, match=r"reward\.speeed"):
        reward_weights({"speeed": 1.0}, scenario)
    bad = tmp_path / "w.npz"
    np.savez(bad, w1=np.zeros((2, 3)))
    with pytest.raises(ConfigError, match=r"controller\.weights"):
        load_scenario("tiny", [f"controller={{name = 'policy', weights = '{bad}'}}"])


def test_train_flocking_example_smoke(tmp_path):
    example = Path(__file__).resolve().parents[1] / "examples" / "train_flocking.py"
    small = {"--preset": "tiny", "--budget": 2, "--drones": 6, "--duration": 4, "--seeds": 1,
             "--test-seeds": 1, "--test-drones": 6, "--test-duration": 4, "--workers": 1,
             "--hidden": 1, "--out": tmp_path}  # fmt: skip
    args = [str(v) for item in small.items() for v in item]
    subprocess.run([sys.executable, str(example), *args], check=True, capture_output=True)
    result = json.loads((tmp_path / "results.json").read_text())
    assert set(result["test_mean"]) == {"policy", "vasarhelyi"}
    assert policy.load_weights(tmp_path / "policy.npz")["b1"].shape == (1,)


def test_crashed_drones_terminate(scenario):
    sc = scenario.model_copy(
        update={"vehicle": scenario.vehicle.model_copy(update={"collisions": "crash"})}
    )
    env = FlockingEnv(sc, neighbours=3)
    obs, _ = env.reset(seed=1)
    ended = set()
    for _ in range(100):  # everyone flies to the centre at 8 m/s
        actions = {a: -8.0 * o[:2] / max(np.linalg.norm(o[:2]), 1e-9) for a, o in obs.items()}
        obs, _, term, _, _ = env.step(actions)
        ended |= {a for a, t in term.items() if t}
        assert not ended & set(env.agents)  # a terminated drone leaves the agents
        if not env.agents:
            break
    assert ended and not env.swarm.st.active[[int(a[6:]) for a in ended]].any()
