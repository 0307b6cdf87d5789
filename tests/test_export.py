"""export_policy (issue 22): a torch MLP or SB3 policy flies in ``skyflock run`` through the
``policy`` controller's compiled kernel, which computes torch's action (to 1e-6, drawn
observations and networks) and, on the env's own observations, the same flight as the env.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn
from typer.testing import CliRunner

from skyflock.cli import app
from skyflock.config.controllers import load_weights
from skyflock.config.loader import load_scenario
from skyflock.envs import FlockingVecEnv, Swarm, export_policy
from skyflock.envs.spaces import drone_spaces
from skyflock.errors import ConfigError
from skyflock.sim.controllers import policy
from skyflock.sim.controllers.registry import agent_params
from skyflock.sim.run import run

N, K = 8, 4


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("tiny", [f"swarm.count={N}", "run.duration=4", "comms.delay=1.0"])


def mlp(widths: list[int], acts: list[str], seed: int, scale: float = 1.0) -> nn.Sequential:
    torch.manual_seed(seed)
    layers = []
    for i in range(len(widths) - 1):
        lin = nn.Linear(widths[i], widths[i + 1])
        with torch.no_grad():
            lin.weight.mul_(scale)
        layers.append(lin)
        if acts[i] != "none":
            layers.append(nn.Tanh() if acts[i] == "tanh" else nn.ReLU())
    return nn.Sequential(*layers)


def reference(model, sp, obs, tau):
    """What the env + torch (in float64) make of a raw observation (S,): the action, m/s."""
    x = np.clip(obs * (1 / sp.obs_scale if sp.normalise else 1.0), sp.obs_low, sp.obs_high)
    with torch.no_grad():
        y = model.double()(torch.from_numpy(x)).numpy()
    u = np.clip(y, -1, 1) * sp.limit if sp.normalise else np.clip(y, -sp.limit, sp.limit)
    return obs[sp.dim : 2 * sp.dim] + tau * u if sp.action == "acceleration" else u


@settings(max_examples=40, deadline=None)
@given(hidden=st.lists(st.integers(1, 64), min_size=0, max_size=3),
       acts=st.lists(st.sampled_from(["tanh", "relu", "none"]), min_size=4, max_size=4),
       normalise=st.booleans(), accel=st.booleans(), seed=st.integers(0, 2**31 - 1),
       scale=st.sampled_from([0.1, 1.0, 5.0]))  # fmt: skip
def test_kernel_actions_equal_torchs(scenario, tmp_path_factory, hidden, acts, normalise, accel,
                                     seed, scale):  # fmt: skip
    sp = drone_spaces(scenario, K, "acceleration" if accel else "velocity", normalise)
    model = mlp([sp.obs_size, *hidden, 2], acts, seed, scale)
    path = export_policy(model, tmp_path_factory.mktemp("w") / "p.npz", sp)
    prm = policy.pack_mlp(policy.Params(), load_weights(path), scenario.vehicle.tau)
    rng = np.random.default_rng(seed)
    feat, out = np.empty((6, 2)), np.empty(2)
    for _ in range(20):  # observations inside and beyond the Box (clipped)
        obs = rng.normal(0, 1, sp.obs_size) * sp.obs_scale * rng.choice([0.1, 1.0, 3.0])
        policy.act(obs, 2, prm, 1.0, feat, out)
        np.testing.assert_allclose(out, reference(model, sp, obs, scenario.vehicle.tau),
                                   rtol=0, atol=1e-6)  # fmt: skip


def test_an_exported_policy_flies_in_skyflock_run_as_in_the_env(scenario, tmp_path):
    sp = drone_spaces(scenario, K, "velocity", True)
    model = mlp([sp.obs_size, 32, 32, 2], ["tanh", "relu", "none"], 1, 2.0)
    path = export_policy(model, tmp_path / "mlp.npz", sp)
    sc = load_scenario("tiny", [f"swarm.count={N}", "run.duration=4", "comms.delay=1.0",
                                f"controller={{name = 'policy', weights = '{path}'}}"])  # fmt: skip
    rec = run(sc)
    sw = Swarm(sc, K)  # the env's swarm, each drone given the kernel's action on its obs
    obs = sw.reset()
    prm, out = agent_params(sc)[0], np.zeros((N, 2))
    while not sw.done:
        policy.act_all(obs, 2, prm, sw.arena[0], sw.st.active, out)
        obs = sw.step(out)
    np.testing.assert_array_equal(sw.st.pos, rec.pos[-1])
    assert np.abs(rec.pos[-1] - rec.pos[0]).max() > 1.0  # it flies
    # from the command line, at another N (per-drone observations: any N)
    flies = f"controller={{name = 'policy', weights = '{path}'}}"
    result = CliRunner().invoke(app, ["run", "tiny", "--quiet", "--out", str(tmp_path / "r"),
                                      "--set", "swarm.count=20", "--set", flies])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert (tmp_path / "r" / "trajectory.nc").is_file()


def test_an_sb3_policy_with_vecnormalize_exports(scenario, tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    env = VecNormalize(FlockingVecEnv(scenario, 1, K), norm_reward=False)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=0)
    model.learn(32)  # running statistics and weights off their initial values
    path = export_policy(model, tmp_path / "ppo.npz", env)
    w = load_weights(path)
    assert w["layers"] == 3 and w["act"].tolist() == [1, 1, 0]
    assert not np.allclose(w["obs_mean"], 0)
    prm = policy.pack_mlp(policy.Params(), w, scenario.vehicle.tau)
    sw = Swarm(scenario, K)
    raw = sw.reset(3)
    sp = env.venv.flock.spaces
    act, _ = model.predict(env.normalize_obs(sp.observe(raw)), deterministic=True)
    feat, out = np.empty((6, 2)), np.empty(2)
    for i in range(N):
        policy.act(raw[i], 2, prm, 1.0, feat, out)
        np.testing.assert_allclose(out, act[i] * sp.limit, atol=1e-4)  # SB3 in float32


def test_bad_models_and_files_are_refused(scenario, tmp_path):
    sp = drone_spaces(scenario, K, "velocity", True)
    with pytest.raises(ConfigError, match=r"model: got '5 inputs"):
        export_policy(mlp([5, 2], ["none"], 0), tmp_path / "a.npz", sp)
    with pytest.raises(ConfigError, match="Conv1d"):
        export_policy(nn.Sequential(nn.Conv1d(1, 1, 3)), tmp_path / "b.npz", sp)
    with pytest.raises(ConfigError, match="env"):
        export_policy(mlp([sp.obs_size, 2], ["none"], 0), tmp_path / "c.npz", object())
    path = export_policy(mlp([sp.obs_size, 2], ["none"], 0), tmp_path / "d.npz", sp)
    with pytest.raises(ConfigError, match=r"controller\.neighbours: got 8; allowed: 4"):
        sc = load_scenario("tiny", [f"controller={{name = 'policy', weights = '{path}', "
                                    "neighbours = 8}"])  # fmt: skip
        agent_params(sc)
    bad = dict(np.load(path))
    bad["W0"] = bad["W0"][:, :-1]
    np.savez(tmp_path / "e.npz", **bad)
    with pytest.raises(ConfigError, match=r"controller\.weights: .*layer 0 takes"):
        load_scenario("tiny", [f"controller={{name = 'policy', weights = '{tmp_path / 'e.npz'}'}}"])
