"""The environments' Gymnasium / PettingZoo semantics (issue 22): the seeding rule, strict
inputs, float32 spaces, render_mode, the registered ids, autoreset modes, recorded episodes.

Small swarms, one scenario for the module (each compiled variant costs a cold compile).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test
from typer.testing import CliRunner

from skyflock.cli import app
from skyflock.config.loader import load_scenario
from skyflock.envs import FlockingEnv, Swarm, SwarmEnv, SwarmVectorEnv
from skyflock.errors import ConfigError

N, K = 6, 3


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("tiny", [f"swarm.count={N}", "run.duration=4", "comms.delay=1.0"])


def first_obs(env, seed=None):
    out = env.reset(seed=seed)[0]
    return np.stack(list(out.values())) if isinstance(out, dict) else out


@pytest.mark.parametrize("make", [lambda sc: FlockingEnv(sc, K), lambda sc: SwarmEnv(sc, K),
                                  lambda sc: SwarmVectorEnv(sc, 1, K)])  # fmt: skip
def test_reset_continues_the_generator_and_a_seed_repeats(scenario, make):
    env = make(scenario)
    a, b = first_obs(env), first_obs(env)
    assert not np.array_equal(a, b)  # two resets without a seed: two episodes
    s1, s2, s3 = first_obs(env, 5), first_obs(env), first_obs(env, 5)
    np.testing.assert_array_equal(s1, s3)
    assert not np.array_equal(s1, s2)
    np.testing.assert_array_equal(first_obs(env), s2)  # and the continuation repeats too
    # the episode of seed 5 is the plain swarm of run.seed = 5
    sw = Swarm(scenario, K)
    want = env.flock.spaces.observe(sw.reset(5))
    np.testing.assert_array_equal(s1.reshape(want.shape), want)
    env.close()


def test_the_envs_share_one_rule(scenario):
    flock, single = FlockingEnv(scenario, K), SwarmEnv(scenario, K)
    vec = SwarmVectorEnv(scenario, 1, K)
    for seed in (3, None, None):
        a, b, c = first_obs(flock, seed), first_obs(single, seed), first_obs(vec, seed)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(b, c[0])
    assert single.np_random is single.flock.seeds.rngs[0]


@pytest.mark.parametrize(("actions", "match"), [
    ({"agent_5": [0.0, 0.0]}, "agent_5"), ({"robot_5": [0.0, 0.0]}, "robot_5"),
    ({"drone_05": [0.0, 0.0]}, "drone_05"), ({"drone_-1": [0.0, 0.0]}, "drone_-1"),
    ({5: [0.0, 0.0]}, "5"),
])  # fmt: skip
def test_unknown_agent_names_are_refused(scenario, actions, match):
    env = FlockingEnv(scenario, K)
    obs, _ = env.reset(seed=0)
    full = {a: np.zeros(2) for a in obs}
    with pytest.raises(ConfigError, match=rf"actions: got '?{match}'?; allowed: names of possible"):
        env.step({**full, **actions})


@pytest.mark.parametrize(("value", "match"), [
    (np.zeros(1), r"shape \(1,\)"), (0.5, r"shape \(\)"), (np.zeros(3), r"shape \(3,\)"),
    ([np.nan, 0.0], "NaN or infinite"), ([np.inf, 0.0], "NaN or infinite"),
    ([0.0, -np.inf], "NaN or infinite"), ("fast", "shape|array"),
])  # fmt: skip
def test_bad_actions_are_refused_naming_the_agent(scenario, value, match):
    env = FlockingEnv(scenario, K)
    obs, _ = env.reset(seed=0)
    actions = {a: np.zeros(2) for a in obs}
    actions["drone_2"] = value
    with pytest.raises(ConfigError, match=rf"actions\['drone_2'\]: got .*{match}") as err:
        env.step(actions)
    assert "\n" not in str(err.value)
    single = SwarmEnv(scenario, K)
    single.reset(seed=0)
    act = np.zeros((N, 2), dtype=object if isinstance(value, str) else float)
    if np.ndim(value) == 1 and np.shape(value) == (2,):
        act[2] = value
        with pytest.raises(ConfigError, match="NaN or infinite"):
            single.step(act)
    with pytest.raises(ConfigError, match=r"shape \(6, 2\) exactly"):
        single.step(np.zeros((N, 1)))
    with pytest.raises(ConfigError, match=r"shape \(6, 2\) exactly"):
        single.step(0.0)


def test_missing_agents_seeds_and_early_steps_are_refused(scenario):
    env = FlockingEnv(scenario, K)
    with pytest.raises(ConfigError, match=r"step: got 'called before reset\(\)'"):
        env.step({})
    obs, _ = env.reset(seed=0)
    del obs["drone_4"]
    with pytest.raises(ConfigError, match="no action for drone_4"):
        env.step({a: np.zeros(2) for a in obs})
    with pytest.raises(ConfigError, match="actions: got 'list'"):
        env.step([np.zeros(2)] * N)
    for bad in (1.5, -1, "1", True, [1, 2]):
        with pytest.raises(ConfigError, match=r"seed: got .*; allowed: None"):
            env.reset(seed=bad)
        with pytest.raises(ConfigError, match="seed"):
            SwarmEnv(scenario, K).reset(seed=bad)
    env.reset(seed=np.int64(3))  # numpy integers are integers
    single, vec = SwarmEnv(scenario, K), SwarmVectorEnv(scenario, 2, K)
    with pytest.raises(ConfigError, match=r"before reset\(\)"):
        single.step(np.zeros((N, 2)))
    with pytest.raises(ConfigError, match=r"before reset\(\)"):
        vec.step(np.zeros((2, N, 2)))
    with pytest.raises(ConfigError, match="autoreset_mode"):
        SwarmVectorEnv(scenario, 2, K, autoreset_mode="sometimes")
    for kw, match in (
        ({"neighbours": 0}, "neighbours"),
        ({"normalise": "yes"}, "normalise"),
        ({"render_mode": "human"}, "render_mode"),
        ({"swarms": 0}, "swarms"),
    ):
        with pytest.raises(ConfigError, match=match):
            FlockingEnv(scenario, **kw)


@pytest.mark.parametrize("normalise", [False, True])
def test_spaces_are_float32_finite_and_hold_what_the_env_returns(scenario, normalise):
    env = FlockingEnv(scenario, K, normalise=normalise)
    box, act = env.observation_space("drone_0"), env.action_space("drone_0")
    for space in (box, act, env.state_space):
        assert space.dtype == np.float32
        assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    if normalise:
        assert act.low.min() == -1 and act.high.max() == 1
        assert box.low.min() >= -1 and box.high.max() <= 1
    else:
        np.testing.assert_array_equal(act.high, [scenario.vehicle.v_max] * 2)
    obs, _ = env.reset(seed=2)
    plain = Swarm(scenario, K)  # the same swarm stepped with the SI commands
    plain.reset(2)
    act.seed(0)
    while env.agents:
        assert all(box.contains(o) for o in obs.values())
        assert env.state_space.contains(env.state())
        actions = {a: act.sample() * 3 for a in env.agents}  # some outside the Box
        obs, *_ = env.step(actions)
        si = np.clip(np.stack(list(actions.values())), act.low, act.high).astype(np.float64)
        si = si * scenario.vehicle.v_max if normalise else si  # the command, in m/s
        want = env.flock.spaces.observe(plain.step(si))
        np.testing.assert_array_equal(np.stack(list(obs.values())), want)


def test_checkers_pettingzoo_and_gymnasium_with_render(scenario):
    parallel_api_test(FlockingEnv(scenario, K, swarms=2, normalise=True), num_cycles=25)
    parallel_seed_test(lambda: FlockingEnv(scenario, K, swarms=2), num_cycles=10)
    env = gym.make("skyflock/Flocking-v0", scenario=scenario, neighbours=K,
                   render_mode="rgb_array").unwrapped  # fmt: skip
    check_env(env)  # with its render checks
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 2  # something is drawn
    assert SwarmEnv(scenario, K).render() is None
    assert FlockingEnv.metadata["render_modes"] == ["rgb_array"]


def test_registered_ids(scenario):
    env = gym.make("skyflock/Flocking-v0", scenario=scenario, neighbours=K,
                   render_mode="rgb_array")  # fmt: skip
    obs, _ = env.reset(seed=1)
    assert obs.shape == (N, 3 * 2 + 3 + K * 6) and obs.dtype == np.float32
    env.step(env.action_space.sample())
    assert env.render().shape[2] == 3
    vec = gym.make_vec("skyflock/FlockingVector-v0", num_envs=3, scenario=scenario, neighbours=K)
    assert isinstance(vec.unwrapped, SwarmVectorEnv)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (3, N, 3 * 2 + 3 + K * 6)
    vec.close()


@pytest.mark.parametrize("mode", ["same_step", "disabled"])
def test_autoreset_modes_are_gymnasiums(scenario, mode):
    ours = SwarmVectorEnv(scenario, 2, K, threads=2, autoreset_mode=mode)
    am = ours.autoreset_mode
    ref = gym.vector.SyncVectorEnv([lambda: SwarmEnv(scenario, K)] * 2, autoreset_mode=am)
    a, _ = ours.reset(seed=[4, 9])
    b, _ = ref.reset(seed=[4, 9])
    np.testing.assert_array_equal(a, b)
    ours.action_space.seed(1)
    ends = 0
    for _ in range(round(scenario.run.duration / scenario.sensing.refresh_period) + 3):
        act = ours.action_space.sample()
        got, want = ours.step(act), ref.step(act)
        for x, y in zip(got[:4], want[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        over = got[2] | got[3]
        if over.any():
            ends += 1
            if mode == "same_step":
                np.testing.assert_array_equal(got[4]["_final_obs"], want[4]["_final_obs"])
                for b_ in np.flatnonzero(over):
                    np.testing.assert_array_equal(got[4]["final_obs"][b_],
                                                  want[4]["final_obs"][b_])  # fmt: skip
            else:
                x, _ = ours.reset(options={"reset_mask": over})
                y, _ = ref.reset(options={"reset_mask": over})
                np.testing.assert_array_equal(x, y)
    assert ends == 1
    ours.close()


def test_a_recorded_episode_is_a_run_folder(scenario, tmp_path):
    env = FlockingEnv(scenario, K, record=tmp_path / "ep{episode}")
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, *_ = env.step({a: o[2:4] for a, o in obs.items()})
    final = env.swarm.st.pos.copy()
    obs, _ = env.reset()  # the second episode is recorded too ({episode})
    env.step({a: o[2:4] for a, o in obs.items()})
    env.close()  # written as it stands (incomplete)
    runner = CliRunner()
    for folder in ("ep0", "ep1"):
        assert (tmp_path / folder / "trajectory.nc").is_file()
    result = runner.invoke(app, ["animate", str(tmp_path / "ep0"), "--max-frames", "3"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["view", str(tmp_path / "ep0"), "--no-open"])
    assert result.exit_code == 0, result.output
    from skyflock.record import load_trajectory

    traj = load_trajectory(tmp_path / "ep0")
    steps = round(scenario.run.duration / scenario.sensing.refresh_period)
    assert traj.sizes["time"] == steps + 1 and traj.attrs["complete"] == 1
    assert load_trajectory(tmp_path / "ep1").attrs["complete"] == 0
    assert traj.attrs["seed"] == 0
    np.testing.assert_array_equal(traj.pos.values[-1], final)
    one = SwarmEnv(scenario, K)
    one.record(tmp_path / "single")
    one.reset(seed=0)
    while not one.flock.dones[0]:
        one.step(np.zeros((N, 2)))
    assert load_trajectory(tmp_path / "single").sizes["time"] == steps + 1
