"""Speed of the learning environments (issue 15): env steps and agent-steps per second.

B x N = 1 x 100, 64 x 100, 1024 x 10 swarms of the ``default`` preset (0.2 s refresh,
dt = 0.01 s: one env step is 20 simulation steps of the whole model). The array API
(``envs.BatchedSwarms``: B swarms, their compiled steps on threads; no rewards), the
Gymnasium vector env over it (``envs.SwarmVectorEnv``: rewards, terminations, autoreset)
and the PettingZoo dict API (B ``FlockingEnv``s stepped one after the other with dict
actions, rewards included); every drone holds its measured velocity (the cheapest policy:
the cost measured is the environment's).
Best of ``--repeat`` timed windows of ``--seconds`` s each, after a warm-up step; one
"agent-step" is one drone for one env step (simulated agent-steps: 20 times more). An
episode is the preset's 600 s (3000 env steps); the resets at its end are timed too.

    .venv/bin/python benchmarks/bench_envs.py [--repeat 3] [--seconds 2]

Where VMAS is importable (an interpreter with torch, vmas and skyflock installed, e.g.
``python -m venv vmasenv; vmasenv/bin/pip install torch==2.13.0 vmas -e ".[dev]"``),
VMAS's own ``flocking`` scenario (as shipped: 5 obstacles, 12 lidar rays, dt 0.1 s, 5 physics
substeps per step, PyTorch on the CPU with 2 threads) runs at the same B x N, every agent
sending a zero action. Rows "dt = 0.05 s" rerun the arrays at 64 x 100 with 4 simulation
steps per refresh instead of 20: a coarser integration, not the preset's physics.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from skyflock.config.loader import load_scenario
from skyflock.envs import BatchedSwarms, FlockingEnv, SwarmVectorEnv
from skyflock.envs.sb3 import FlockingVecEnv

SIZES = [(1, 100), (64, 100), (1024, 10)]


def timed(step, seconds: float, repeat: int) -> float:
    """Best steps per second over ``repeat`` windows."""
    best = 0.0
    for _ in range(repeat):
        n, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            step()
            n += 1
        best = max(best, n / elapsed)
    return best


def array_api(sc, batch: int, threads: int, seconds: float, repeat: int) -> float:
    env = BatchedSwarms(sc, batch, root_seed=0, threads=threads)
    obs = env.reset()
    dim = sc.run.dims
    state = {"obs": obs}

    def step():
        state["obs"] = env.reset() if env.done else env.step(state["obs"][:, :, dim : 2 * dim])

    step()
    rate = timed(step, seconds, repeat)
    env.close()
    return rate


def vector_api(sc, batch: int, seconds: float, repeat: int) -> float:
    """Env steps per second of ``SwarmVectorEnv`` (rewards, terminations, autoreset)."""
    env = SwarmVectorEnv(sc, batch, threads=2)
    obs, _ = env.reset(seed=0)
    dim = sc.run.dims
    state = {"obs": obs}

    def step():
        state["obs"] = env.step(state["obs"][:, :, dim : 2 * dim])[0]

    step()
    rate = timed(step, seconds, repeat)
    env.close()
    return rate


def batched_dict_api(sc, batch: int, seconds: float, repeat: int) -> float:
    """Env steps per second of one ``FlockingEnv(swarms=B)``: B N agents in dicts."""
    env = FlockingEnv(sc, swarms=batch, threads=2)
    dim = sc.run.dims
    state = {"obs": env.reset(seed=0)[0]}

    def step():
        if not env.agents:
            state["obs"] = env.reset()[0]
        else:
            state["obs"] = env.step({a: o[dim : 2 * dim] for a, o in state["obs"].items()})[0]

    step()
    rate = timed(step, seconds, repeat)
    env.close()
    return rate


def sb3_api(sc, batch: int, seconds: float, repeat: int) -> float:
    """Env steps per second of the SB3 ``FlockingVecEnv`` (B N rows, rewards, autoreset);
    raw SI units (normalise=False), so the action is the observed own velocity."""
    env = FlockingVecEnv(sc, batch, threads=2, normalise=False)
    dim = sc.run.dims
    state = {"obs": env.reset()}

    def step():
        env.step_async(state["obs"][:, dim : 2 * dim])
        state["obs"] = env.step_wait()[0]

    step()
    rate = timed(step, seconds, repeat)
    env.close()
    return rate


def dict_api(sc, batch: int, seconds: float, repeat: int) -> float:
    envs = [FlockingEnv(sc) for _ in range(batch)]
    dim = sc.run.dims
    obs = [env.reset(seed=b)[0] for b, env in enumerate(envs)]

    def step():
        for b, env in enumerate(envs):
            if env.swarm.done:  # the episode is over (run.duration): a new one
                obs[b] = env.reset(seed=b)[0]
            else:
                obs[b] = env.step({a: o[dim : 2 * dim] for a, o in obs[b].items()})[0]

    step()
    return timed(step, seconds, repeat)


def vmas_api(batch: int, n: int, seconds: float, repeat: int) -> float:
    """Env steps per second of VMAS's flocking scenario (B envs of N agents, CPU)."""
    import torch
    import vmas

    torch.set_num_threads(2)
    env = vmas.make_env("flocking", num_envs=batch, device="cpu", continuous_actions=True,
                        seed=0, n_agents=n)  # fmt: skip
    env.reset()
    zeros = [torch.zeros(batch, 2) for _ in env.agents]

    def step():
        env.step(zeros)

    step()
    return timed(step, seconds, repeat)


def has_vmas() -> bool:
    try:
        import vmas  # noqa: F401
    except ImportError:
        return False
    return True


def row(batch: int, n: int, sub: int, api: str, rate: float) -> dict:
    out = {
        "batch": batch,
        "n": n,
        "api": api,
        "env_steps_per_s": rate,
        "agent_steps_per_s": rate * batch * n,
        "sim_agent_steps_per_s": rate * batch * n * sub,
    }
    print(f"| {batch} x {n} | {api} | {rate:.2f} | {out['agent_steps_per_s']:.3g} | "
          f"{out['sim_agent_steps_per_s']:.3g} |", flush=True)  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "envs.json")
    a = ap.parse_args()
    rows = []
    print("| B x N | API | env steps/s | agent-steps/s | simulated agent-steps/s |")
    print("|---|---|---:|---:|---:|")
    for batch, n in SIZES:
        sc = load_scenario("default", [f"swarm.count={n}"])
        sub = round(sc.sensing.refresh_period / sc.run.dt)
        for threads in (2, 1):
            rate = array_api(sc, batch, threads, a.seconds, a.repeat)
            rows.append(row(batch, n, sub, f"arrays, {threads} thread(s)", rate))
        rate = vector_api(sc, batch, a.seconds, a.repeat)
        rows.append(row(batch, n, sub, "Gymnasium VectorEnv, 2 threads, with rewards", rate))
        rate = sb3_api(sc, batch, a.seconds, a.repeat)
        rows.append(row(batch, n, sub, "SB3 VecEnv (FlockingVecEnv), 2 threads", rate))
        rate = batched_dict_api(sc, batch, a.seconds, a.repeat)
        rows.append(row(batch, n, sub, "PettingZoo dicts, FlockingEnv(swarms=B)", rate))
        rows.append(
            row(batch, n, sub, "PettingZoo dicts, B FlockingEnvs in turn",
                dict_api(sc, batch, a.seconds, a.repeat))
        )  # fmt: skip
        if has_vmas():
            rate = vmas_api(batch, n, a.seconds, a.repeat)
            rows.append(row(batch, n, 5, "VMAS flocking (torch CPU)", rate))
    coarse = load_scenario("default", ["swarm.count=100", "run.dt=0.05"])
    rate = array_api(coarse, 64, 2, a.seconds, a.repeat)
    rows.append(row(64, 100, 4, "arrays, 2 thread(s), dt = 0.05 s", rate))
    a.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
