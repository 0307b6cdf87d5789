"""The environments in the RL libraries people use (issue 22): Stable-Baselines3 (its own
VecEnv and SuperSuit's route), TorchRL (PettingZooWrapper, GymWrapper on the single and
vector envs), each through the library's checks and a short training that must improve the
return of the deterministic policy on fresh seeds. Needs the rl extra (torch==2.13.0 CPU).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from skyflock.config.loader import load_scenario
from skyflock.envs import FlockingEnv, SwarmEnv, SwarmVectorEnv
from skyflock.envs.sb3 import FlockingVecEnv, supersuit_vec_env

N, K = 6, 3


@pytest.fixture(scope="module")
def scenario():
    torch.set_num_threads(1)
    return load_scenario("tiny", [f"swarm.count={N}", "run.duration=6"])


def test_sb3_vec_env_is_supersuits_route_row_for_row(scenario):
    from stable_baselines3.common.vec_env import VecCheckNan

    ours = VecCheckNan(FlockingVecEnv(scenario, 2, K), raise_exception=True)
    theirs = supersuit_vec_env(FlockingEnv(scenario, K, swarms=2, normalise=True))
    assert ours.num_envs == theirs.num_envs == 2 * N
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    ours.seed(7)
    theirs.seed(7)
    a, b = ours.reset(), theirs.reset()
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(2 * 30 + 3):  # through two episode ends and the resets after them
        act = rng.uniform(-1, 1, (2 * N, 2)).astype(np.float32)
        ours.step_async(act)
        theirs.step_async(act)
        (x, r, d, info), (y, s, e, _) = ours.step_wait(), theirs.step_wait()
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(r, s)
        np.testing.assert_array_equal(d, e)
        if d.all():
            ends += 1
            assert all(i["TimeLimit.truncated"] for i in info)
            assert info[0]["terminal_observation"].shape == x.shape[1:]
    assert ends == 2


def test_sb3_checker_on_the_single_env(scenario):
    from stable_baselines3.common.env_checker import check_env

    check_env(SwarmEnv(scenario, K, normalise=True), warn=True)


def deterministic_return(model, scenario, seed=100, episodes=2):
    """The mean episode return (summed per step over the drones' mean) on fresh seeds."""
    env = FlockingVecEnv(scenario, 2, K)
    env.seed(seed)
    obs, total, ended = env.reset(), 0.0, 0
    while ended < episodes:
        act, _ = model.predict(obs, deterministic=True)
        obs, r, d, _ = env.step(act)
        total += float(r.mean())
        ended += int(d.all())
    return total / episodes


@pytest.mark.parametrize("route", ["FlockingVecEnv", "SuperSuit"])
def test_sb3_ppo_smoke_training_improves_the_return(scenario, route):
    from stable_baselines3 import PPO

    env = FlockingVecEnv(scenario, 2, K) if route == "FlockingVecEnv" else \
        supersuit_vec_env(FlockingEnv(scenario, K, swarms=2, normalise=True))  # fmt: skip
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=128, n_epochs=5, learning_rate=1e-3,
                seed=0, policy_kwargs={"net_arch": [32, 32]})  # fmt: skip
    before = deterministic_return(model, scenario)
    model.learn(6000)
    after = deterministic_return(model, scenario)
    assert after > before + 5.0, (before, after)  # of at most 30 (30 steps, rewards <= 1)


def torchrl_envs(scenario):
    from torchrl.envs.libs.gym import GymWrapper
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    return {
        "PettingZooWrapper": lambda: PettingZooWrapper(FlockingEnv(scenario, K, normalise=True)),
        "GymWrapper(SwarmEnv)": lambda: GymWrapper(SwarmEnv(scenario, K, normalise=True)),
        "GymWrapper(SwarmVectorEnv)": lambda: GymWrapper(
            SwarmVectorEnv(scenario, 2, K, normalise=True, autoreset_mode="disabled")),
    }  # fmt: skip


def test_torchrl_check_env_specs(scenario):
    from torchrl.envs.utils import check_env_specs

    for name, make in torchrl_envs(scenario).items():
        env = make()
        check_env_specs(env, seed=0)
        key = ("drone", "observation") if name == "PettingZooWrapper" else "observation"
        a, b = env.reset()[key], env.reset()[key]
        assert not torch.equal(a, b), name  # two resets, two episodes
        env.set_seed(3)
        a = env.reset()[key]
        env.set_seed(3)
        assert torch.equal(a, env.reset()[key]), name
        env.close()


def test_torchrl_ppo_smoke_training_improves_the_return(scenario):
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.envs.utils import ExplorationType, set_exploration_type
    from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

    torch.manual_seed(0)
    make = torchrl_envs(scenario)["GymWrapper(SwarmVectorEnv)"]
    env = make()
    S, D = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    net = nn.Sequential(nn.Linear(S, 32), nn.Tanh(), nn.Linear(32, 2 * D), NormalParamExtractor())
    actor = ProbabilisticActor(TensorDictModule(net, ["observation"], ["loc", "scale"]),
                               in_keys=["loc", "scale"], spec=env.action_spec,
                               distribution_class=TanhNormal, return_log_prob=True,
                               distribution_kwargs={"low": -1.0, "high": 1.0,
                                                    "event_dims": 2})  # fmt: skip

    class SwarmValue(nn.Module):  # one value per swarm: the drones' mean
        def __init__(self):
            super().__init__()
            self.f = nn.Sequential(nn.Linear(S, 32), nn.Tanh(), nn.Linear(32, 1))

        def forward(self, x):
            return self.f(x).mean(-2)

    value = ValueOperator(SwarmValue(), in_keys=["observation"])

    def deterministic():
        e = make()
        e.set_seed(100)
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            return e.rollout(30, actor)["next", "reward"].sum().item() / 2

    before = deterministic()
    collector = Collector(make, actor, frames_per_batch=2 * 64, total_frames=2 * 64 * 30)
    collector.set_seed(0)  # the training episodes' seeds (else fresh entropy)
    advantage = GAE(gamma=0.95, lmbda=0.9, value_network=value)
    loss = ClipPPOLoss(actor, value, entropy_coeff=0.0)
    opt = torch.optim.Adam(loss.parameters(), 3e-3)
    for data in collector:
        for _ in range(8):
            with torch.no_grad():
                advantage(data)
            out = loss(data.reshape(-1))
            total = out["loss_objective"] + out["loss_critic"]
            opt.zero_grad()
            total.backward()
            opt.step()
    collector.shutdown()
    after = deterministic()
    assert after > before + 2.0, (before, after)  # of at most 30


def test_train_ppo_example_smoke(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "train_ppo.py"
    args = ["--minutes", "0.05", "--drones", "6", "--duration", "4", "--swarms", "2",
            "--test-seeds", "1", "--run-seeds", "1", "--run-set", "swarm.count=8",
            "--run-set", "run.duration=10", "--out", str(tmp_path)]  # fmt: skip
    subprocess.run([sys.executable, str(example), *args], check=True, capture_output=True)
    result = json.loads((tmp_path / "results.json").read_text())
    assert set(result["runs_mean"]) == {"policy", "vasarhelyi"}
    assert set(result["rewards"]) >= {"policy (PPO)", "vasarhelyi", "hover (0 m/s)"}
    assert (tmp_path / "curve.png").is_file() and (tmp_path / "policy.npz").is_file()
