"""Train a small shared flocking policy with CMA-ES (nevergrad) under a 1 s delay.

Every drone runs the same policy (``controller.name = "policy"``: a rotation-equivariant
tiny MLP on the drone's observation, ``skyflock.sim.controllers.policy``). A candidate's
score is the Vásárhelyi et al. 2018 fitness (``skyflock.metrics.summary``) averaged over
``--seeds`` runs of the training scenario (the same seeds for every candidate), each run
the full realistic model: 1 s delay, 0.2 s refresh, inertia, GPS noise, as in the
``default`` preset, with ``--drones`` drones for ``--duration`` s. Then the best policy
and ``vasarhelyi`` (the preset's tuned parameters) are evaluated on ``--test-seeds``
fresh seeds of the preset at ``--test-drones`` drones for ``--test-duration`` s (the
whole ``default`` scenario by default), and every column of the summary is printed. docs/learning.md
reports a run:

    .venv/bin/python examples/train_flocking.py --budget 600 --out runs/policy

Writes OUT/policy.npz (the weights) and OUT/results.json; run the policy with

    skyflock run default --set 'controller={name = "policy", weights = "OUT/policy.npz"}'
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import nevergrad as ng
import numpy as np

from skyflock.config.loader import load_scenario
from skyflock.sim.controllers import policy

COLUMNS = ("fitness", "F_speed", "F_coll", "F_disc", "F_wall", "F_cluster", "F_corr",
           "phi_vel", "phi_corr", "phi_coll", "phi_wall", "n_clusters",
           "collision_events_total")  # fmt: skip


def scenario(preset: str, drones: int, duration: float, seed: int, weights: str | None,
             hidden: int):  # fmt: skip
    """The training scenario: the preset, smaller and shorter; hidden < 0: vasarhelyi."""
    over = [f"swarm.count={drones}", f"run.duration={duration}", f"run.seed={seed}",
            "comms.delay=1.0"]  # fmt: skip
    if hidden >= 0:
        over.append(f"controller={{name = 'policy', weights = '{weights}'}}")
    return load_scenario(preset, over)


def evaluate(args: tuple) -> list[dict[str, float]]:
    """The summaries of one controller over some seeds (a worker process)."""
    from skyflock.api import simulate
    from skyflock.metrics.summary import summary

    preset, drones, duration, seeds, weights, hidden = args
    out = []
    for seed in seeds:
        row = summary(simulate(scenario(preset, drones, duration, seed, weights, hidden)))
        out.append({c: float(row[c]) for c in COLUMNS})
    return out


def save(theta: np.ndarray, hidden: int, path: Path) -> str:
    np.savez(path, **policy.unflatten(theta, hidden))
    return str(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", type=int, default=600, help="candidates evaluated")
    ap.add_argument("--preset", default="default", help="the scenario trained and tested on")
    ap.add_argument("--drones", type=int, default=30)
    ap.add_argument("--duration", type=float, default=120.0, help="s per training run")
    ap.add_argument("--seeds", type=int, default=2, help="training runs per candidate")
    ap.add_argument("--test-seeds", type=int, default=5)
    ap.add_argument("--test-drones", type=int, default=100, help="drones of the test runs")
    ap.add_argument("--test-duration", type=float, default=600.0, help="s per test run")
    ap.add_argument("--hidden", type=int, default=2, help="hidden units (0: linear)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("runs/policy"))
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "candidates").mkdir(exist_ok=True)
    theta0 = np.concatenate([v.ravel() for v in policy.default_weights(a.hidden).values()])
    param = ng.p.Array(init=theta0).set_mutation(sigma=0.5)
    opt = ng.optimizers.CMA(parametrization=param, budget=a.budget, num_workers=a.workers)
    opt.parametrization.random_state = np.random.RandomState(0)
    train_seeds = list(range(1000, 1000 + a.seeds))
    best, best_theta, start = -np.inf, theta0, time.perf_counter()
    with ProcessPoolExecutor(a.workers) as pool:
        for batch_start in range(0, a.budget, a.workers):
            cands = [opt.ask() for _ in range(min(a.workers, a.budget - batch_start))]
            files = [save(c.value, a.hidden, a.out / "candidates" / f"{batch_start + j}.npz")
                     for j, c in enumerate(cands)]  # fmt: skip
            jobs = [(a.preset, a.drones, a.duration, train_seeds, f, a.hidden) for f in files]
            for cand, rows in zip(cands, pool.map(evaluate, jobs), strict=True):
                score = float(np.nan_to_num(np.mean([r["fitness"] for r in rows])))
                opt.tell(cand, -score)
                if score > best:
                    best, best_theta = score, cand.value.copy()
            print(f"{batch_start + len(cands):4d} evaluations, best fitness {best:.3f}, "
                  f"{time.perf_counter() - start:.0f} s", flush=True)  # fmt: skip
        train_time = time.perf_counter() - start
        weights = save(best_theta, a.hidden, a.out / "policy.npz")
        test = list(range(a.test_seeds))
        rows = dict(zip(("policy", "vasarhelyi"), pool.map(evaluate, [
            (a.preset, a.test_drones, a.test_duration, test, weights, a.hidden),
            (a.preset, a.test_drones, a.test_duration, test, None, -1)]), strict=True))  # fmt: skip
    means = {name: {c: float(np.mean([r[c] for r in rs])) for c in COLUMNS}
             for name, rs in rows.items()}  # fmt: skip
    print(
        f"training: {train_time:.0f} s, {a.budget} candidates x {a.seeds} runs of "
        f"{a.drones} drones x {a.duration:g} s; test: {a.test_seeds} fresh seeds"
    )
    print(f"{'':12s}" + "".join(f"{c[:10]:>11s}" for c in COLUMNS))
    for name, m in means.items():
        print(f"{name:12s}" + "".join(f"{m[c]:11.3g}" for c in COLUMNS))
    result = {"args": {k: str(v) for k, v in vars(a).items()}, "train_seconds": train_time,
              "best_train_fitness": best, "test": rows, "test_mean": means}  # fmt: skip
    (a.out / "results.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
