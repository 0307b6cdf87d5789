"""Speed of the learning environments (issue 15): env steps and agent-steps per second.

B x N = 1 x 100, 64 x 100, 1024 x 10 swarms of the ``default`` preset (0.2 s refresh,
dt = 0.01 s: one env step is 20 simulation steps of the whole model). The array API
(``envs.BatchedSwarms``: B swarms, their compiled steps on threads) against the PettingZoo
dict API (B ``FlockingEnv``s stepped one after the other with dict actions); every drone
holds its measured velocity (the cheapest policy: the cost measured is the environment's).
Best of ``--repeat`` timed windows of ``--seconds`` s each, after a warm-up step; one
"agent-step" is one drone for one env step (simulated agent-steps: 20 times more).

    .venv/bin/python benchmarks/bench_envs.py [--repeat 3] [--seconds 2]

VMAS (PyTorch) is not installed here, so it is not compared.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from skyflock.config.loader import load_scenario
from skyflock.envs import BatchedSwarms, FlockingEnv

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
        state["obs"] = env.step(state["obs"][:, :, dim : 2 * dim])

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
            obs[b] = env.step({a: o[dim : 2 * dim] for a, o in obs[b].items()})[0]

    step()
    return timed(step, seconds, repeat)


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
        cases = {"arrays, 2 threads": (array_api, 2), "arrays, 1 thread": (array_api, 1),
                 "PettingZoo dicts": (dict_api, None)}  # fmt: skip
        for name, (fn, threads) in cases.items():
            if threads is None:
                rate = fn(sc, batch, a.seconds, a.repeat)
            else:
                rate = fn(sc, batch, threads, a.seconds, a.repeat)
            row = {"batch": batch, "n": n, "api": name, "env_steps_per_s": rate,
                   "agent_steps_per_s": rate * batch * n,
                   "sim_agent_steps_per_s": rate * batch * n * sub}  # fmt: skip
            rows.append(row)
            print(f"| {batch} x {n} | {name} | {rate:.1f} | {row['agent_steps_per_s']:.3g} | "
                  f"{row['sim_agent_steps_per_s']:.3g} |", flush=True)  # fmt: skip
    a.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
