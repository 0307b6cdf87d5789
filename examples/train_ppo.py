"""Train a shared flocking policy with Stable-Baselines3 PPO under a 1 s delay, export it, and
evaluate it with ``skyflock run`` against ``vasarhelyi``.

Training: ``envs.FlockingVecEnv`` of ``--swarms`` swarms of the ``default`` preset (1 s delay,
0.2 s refresh, inertia, GPS and outer noise, the 460 m walled arena) shrunk to ``--drones``
drones for ``--duration`` s, one row per drone (parameter sharing), normalised spaces, the
default reward (the product form, docs/learning.md), for ``--minutes`` of wall-clock time.
Writes OUT/curve.png (the mean reward per drone and step of the episodes, against the
samples), OUT/policy.npz (``export_policy``), OUT/results.json, and prints two tables:

- the reward per drone and step, on ``--test-seeds`` fresh seeds of the training scenario, of
  the learned policy, ``vasarhelyi`` (its kernel on each drone's observation), "everyone flies
  +x at v_flock", "... at v_max" and "hover" (zero velocity): what the reward ranks;
- the Vásárhelyi fitness and every order parameter of ``skyflock run default`` (100 drones,
  600 s) on fresh seeds with the policy and with ``vasarhelyi``.

    .venv/bin/python examples/train_ppo.py --minutes 12 --out runs/ppo

Then ``skyflock run default --set 'controller={name = "policy", weights = "OUT/policy.npz"}'``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from skyflock.config.loader import load_scenario
from skyflock.envs import FlockingVecEnv, export_policy

COLUMNS = ("fitness", "F_speed", "F_coll", "F_disc", "F_wall", "F_cluster", "F_corr",
           "phi_vel", "phi_corr", "phi_coll", "phi_wall", "n_clusters", "n_disconnected",
           "collision_events_total", "min_distance_run")  # fmt: skip


def training_scenario(drones: int, duration: float):
    return load_scenario("default", [f"swarm.count={drones}", f"run.duration={duration}",
                                     "comms.delay=1.0"])  # fmt: skip


def vasarhelyi_actions(env, raw_obs) -> np.ndarray:
    """vasarhelyi's command (normalised action) for every drone, from its observation."""
    from skyflock.sim.controllers import vasarhelyi
    from skyflock.sim.controllers.registry import agent_params

    fl = env.flock
    sc = load_scenario("default")
    prm = agent_params(sc)[0]
    dim, k = fl.dim, fl.spaces.neighbours
    out = np.zeros((fl.count * fl.n, dim))
    for b, sw in enumerate(fl.batch.swarms):
        blind = sw.mission.copy()
        blind[0] = 0.0
        for i in np.flatnonzero(sw.st.active):
            o = raw_obs[b, i]
            slots = o[3 * dim + 3 :].reshape(k, 2 * dim + 2)
            got = slots[slots[:, 0] == 1.0]
            vasarhelyi.kernel(o[:dim].copy(), o[dim : 2 * dim].copy(),
                              np.ascontiguousarray(o[:dim] + got[:, 1 : 1 + dim]),
                              got[:, 1 + dim : 1 + 2 * dim].copy(), got[:, -1].copy(), prm,
                              sw.arena, sw.mission if sw.st.informed[i] else blind,
                              np.zeros(3, np.int64), out[b * fl.n + i])  # fmt: skip
    return np.clip(out / fl.spaces.limit, -1, 1)


def reward_of(act_fn, sc, swarms: int, seeds: list[int]) -> float:
    """Mean reward per drone and step over one episode of each seed (a batch per seed)."""
    total, steps = 0.0, 0
    for seed in seeds:
        env = FlockingVecEnv(sc, swarms, threads=2)
        env.seed(seed)
        obs = env.reset()
        while True:
            raw = np.stack([sw.observations() for sw in env.flock.batch.swarms])
            env.step_async(act_fn(env, obs, raw).astype(np.float32))
            obs, r, d, _ = env.step_wait()
            total, steps = total + float(r.mean()), steps + 1
            if d.all():
                break
        env.close()
    return total / steps


def evaluate_run(weights: Path | None, seed: int, out: Path, over: list[str]) -> dict:
    """``skyflock run default`` with the policy (or vasarhelyi): its summary (metrics.json)."""
    args = [sys.executable, "-m", "skyflock.cli", "run", "default", "--quiet", "--out", str(out),
            "--set", f"run.seed={seed}"]  # fmt: skip
    for item in over:
        args += ["--set", item]
    if weights is not None:
        args += ["--set", f"controller={{name = 'policy', weights = '{weights}'}}"]
    subprocess.run(args, check=True, capture_output=True)
    summary = json.loads((out / "metrics.json").read_text())["summary"]
    return {c: float(summary[c]) for c in COLUMNS}


def curve(points: list[tuple[int, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y = np.array(points).T if points else (np.zeros(0), np.zeros(0))
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(x, y, ".", ms=3, alpha=0.4, label="episodes")
    if len(y) >= 10:
        k = max(len(y) // 20, 5)
        ax.plot(x[k - 1 :], np.convolve(y, np.ones(k) / k, "valid"), label=f"mean of {k}")
    ax.set_xlabel("samples (drone-steps)")
    ax.set_ylabel("reward per drone and step")
    ax.set_title("PPO, shared policy, 1 s delay")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=12.0, help="wall-clock training budget")
    ap.add_argument("--drones", type=int, default=20)
    ap.add_argument("--duration", type=float, default=120.0, help="s per training episode")
    ap.add_argument("--swarms", type=int, default=8)
    ap.add_argument("--gamma", type=float, default=0.98)
    ap.add_argument("--test-seeds", type=int, default=5)
    ap.add_argument("--run-seeds", type=int, default=5, help="skyflock run default seeds")
    ap.add_argument("--run-set", action="append", default=[],
                    help="an override of the evaluation runs (default: the whole preset)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"))
    a = ap.parse_args()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor

    torch.set_num_threads(1)  # the env's two threads and one torch thread on 2 cores
    a.out.mkdir(parents=True, exist_ok=True)
    sc = training_scenario(a.drones, a.duration)
    env = VecMonitor(FlockingVecEnv(sc, a.swarms, threads=2))
    steps = round(a.duration / sc.sensing.refresh_period)
    points: list[tuple[int, float]] = []

    class Budget(BaseCallback):
        def _on_step(self) -> bool:
            ended = [info["episode"]["r"] for info in self.locals["infos"] if "episode" in info]
            if ended:  # the swarms' episodes that ended at this step: their drones' mean
                points.append((self.num_timesteps, float(np.mean(ended)) / steps))
            return time.perf_counter() - start < 60 * a.minutes

    model = PPO("MlpPolicy", env, n_steps=64, batch_size=1024, n_epochs=5, learning_rate=3e-4,
                gamma=a.gamma, gae_lambda=0.95, ent_coef=0.0, seed=a.seed,
                policy_kwargs={"net_arch": [64, 64]})  # fmt: skip
    start = time.perf_counter()
    model.learn(10**9, callback=Budget())
    train_s, samples = time.perf_counter() - start, model.num_timesteps
    load = os.getloadavg()
    curve(points, a.out / "curve.png")
    weights = export_policy(model, a.out / "policy.npz", env)
    print(f"training: {train_s:.0f} s, {samples} samples ({samples / train_s:.0f}/s), "
          f"load {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}", flush=True)  # fmt: skip

    def learned(env_, obs, raw):
        return model.predict(obs, deterministic=True)[0]

    def straight(speed):
        def fn(env_, obs, raw):
            out = np.zeros((obs.shape[0], 2))
            out[:, 0] = speed / env_.flock.spaces.limit
            return out

        return fn

    test = list(range(10_000, 10_000 + a.test_seeds))
    rewards = {
        "policy (PPO)": reward_of(learned, sc, 1, test),
        "vasarhelyi": reward_of(lambda e, o, r: vasarhelyi_actions(e, r), sc, 1, test),
        "straight +x at v_flock (4 m/s)": reward_of(straight(4.0), sc, 1, test),
        "straight +x at v_max (12 m/s)": reward_of(straight(12.0), sc, 1, test),
        "hover (0 m/s)": reward_of(straight(0.0), sc, 1, test),
    }
    print("\nreward per drone and step, training scenario, fresh seeds")
    for name, r in rewards.items():
        print(f"  {name:34s} {r:.3f}")
    runs = {"policy": weights, "vasarhelyi": None}
    table = {name: [evaluate_run(w, s, a.out / "eval" / f"{name}-{s}", a.run_set) for s in
                    range(a.run_seeds)] for name, w in runs.items()}  # fmt: skip
    means = {n: {c: float(np.mean([r[c] for r in rs])) for c in COLUMNS} for n, rs in table.items()}
    print(f"\nskyflock run default (100 drones, 600 s), seeds 0..{a.run_seeds - 1}, means")
    print(f"{'':12s}" + "".join(f"{c[:10]:>11s}" for c in COLUMNS))
    for name, m in means.items():
        print(f"{name:12s}" + "".join(f"{m[c]:11.3g}" for c in COLUMNS))
    result = {"args": {k: str(v) for k, v in vars(a).items()}, "train_seconds": train_s,
              "samples": samples, "load": load, "curve": points, "rewards": rewards,
              "runs": table, "runs_mean": means}  # fmt: skip
    (a.out / "results.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
