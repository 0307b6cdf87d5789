"""``weights``: the paper's PSO over alpha, beta in [0, 1], read as the alignment and tracking
weights of the proposed ``viragh_ctt`` (DESIGN section 1).

PSO (nevergrad, as the paper) tunes ``controller.alignment_weight`` (alpha, the friction
term) and ``controller.tracking_weight`` (beta, the tracking term, whose speed far from the
target is beta v_flock = beta 4 m/s) on the fig2 flight: the ``paper`` preset, 100 drones,
1 s delay, outer noise 1 m^2/s^3, a static target 500 m away, collisions counted. The fitness
(maximised, in s) is

    600 - (time to reach the target) - 10 s per collision event - 100 s per extra cluster,

averaged over the replicate seeds (the same seeds for every candidate); a run that never
arrives scores as failed (``skyflock.optimize.FAILED``). The paper's alpha = beta = 0.5 is
evaluated on the same seeds for comparison. The optimisation lives in OUT/sweeps/weights and
resumes after an interruption.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.experiments.framework import Result, experiment, figure, save_figure, save_table
from skyflock.experiments.framework import sweep_dir as opt_dir
from skyflock.optimize import Param, Problem, optimize, score
from skyflock.sweep.spec import task_seed
from skyflock.viz.style import styled

FLIGHT = ("mission.target=[400.0, 300.0]", "mission.radius=30", "mission.slowdown=4",
          "vehicle.collisions=count", "run.record_interval=2", "comms.delay=1.0")  # fmt: skip
FITNESS = "600 - centroid_arrival_s - 10 * collision_events_total - 100 * (n_clusters - 1)"
PARAMS = (Param("controller.alignment_weight", 0.0, 1.0),
          Param("controller.tracking_weight", 0.0, 1.0))  # fmt: skip
FULL = {"budget": 40, "replicates": 2, "duration": 600.0}
QUICK = {"budget": 4, "replicates": 1, "duration": 600.0}


def problem(s: dict) -> Problem:
    return Problem("paper", (*FLIGHT, f"run.duration={s['duration']}"), PARAMS, FITNESS,
                   "pso", s["budget"], s["replicates"], 0, 2)  # fmt: skip


def paper_point(prob: Problem) -> dict:
    """The fitness of alpha = beta = 0.5 on the optimisation's own replicate seeds."""
    from skyflock import simulate
    from skyflock.metrics import summary

    values = []
    for r in range(prob.replicates):
        seed = task_seed(prob.seed, f"replicate {r}")
        values.append(score(prob.fitness, summary(simulate(prob.base, [
            *prob.overrides, "controller.alignment_weight=0.5", "controller.tracking_weight=0.5",
            f"run.seed={seed}"]))))  # fmt: skip
    return {"alpha": 0.5, "beta": 0.5, "fitness": float(np.mean(values))}


@styled
def plot(table: pd.DataFrame, paper: dict):
    fig, axes = figure(12.0, 4.5, 1, 2)
    conv, plane = axes[0]
    shown = table.fitness.where(table.fitness > -1e8)  # failed runs: crosses at the bottom
    conv.plot(table.index, shown, "o", ms=4, alpha=0.6, label="evaluation")
    best_so_far = shown.fillna(-np.inf).cummax().replace(-np.inf, np.nan)
    conv.plot(table.index, best_so_far, "-", lw=2, label="best so far")
    floor = min(shown.min(), paper["fitness"]) - 20 if shown.notna().any() else 0.0
    lost = table.index[shown.isna()]
    conv.plot(lost, np.full(len(lost), floor), "x", color="C3", label="never arrived")
    conv.axhline(paper["fitness"], color="k", ls="--", label="paper: alpha = beta = 0.5")
    conv.set_xlabel("evaluation")
    conv.set_ylabel("fitness (s)")
    conv.set_title("PSO convergence")
    ok = table[table.fitness > -1e8]
    points = plane.scatter(ok.alpha, ok.beta, c=ok.fitness, cmap="viridis", s=30)
    fig.colorbar(points, ax=plane, label="fitness (s)")
    failed = table[table.fitness <= -1e8]
    plane.plot(failed.alpha, failed.beta, "x", color="C3", label="never arrived")
    best = table.loc[table.fitness.idxmax()]
    plane.plot(best.alpha, best.beta, "*", color="C3", ms=14, label="best")
    plane.plot(0.5, 0.5, "P", color="k", ms=10, label="paper")
    plane.set_xlabel("alpha (alignment weight)")
    plane.set_ylabel("beta (tracking weight)")
    plane.set_xlim(0, 1)
    plane.set_ylim(0, 1)
    plane.set_title("candidates")
    for ax in (conv, plane):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


@experiment("weights", "PSO over the alignment and tracking weights alpha, beta of viragh_ctt")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    prob = problem(s)
    directory = opt_dir(out, "weights", quick)
    spec = directory / "optimize.json"
    if spec.exists() and json.loads(spec.read_text()) != json.loads(json.dumps(prob.to_dict())):
        import shutil

        shutil.rmtree(directory)  # a different (older) definition: start again
    optimize(prob, directory, workers, scheduler)
    files = sorted((directory / "evaluations").glob("*.json"))
    records = [json.loads(p.read_text()) for p in files]
    broken = [(p, r) for p, r in zip(files, records, strict=True) if r["errors"]]
    if broken:  # retried next time, as failed sweep runs are
        for path, _ in broken:
            path.unlink()
        raise RuntimeError(f"{len(broken)} of {len(records)} evaluations in {directory} failed "
                           f"(first: {broken[0][1]['errors'][0]}); fix, and run the experiment "
                           "again to retry them")  # fmt: skip
    records.sort(key=lambda r: r["index"])
    table = pd.DataFrame([{"evaluation": r["index"],
                           "alpha": r["params"]["controller.alignment_weight"],
                           "beta": r["params"]["controller.tracking_weight"],
                           "fitness": r["fitness"]} for r in records])  # fmt: skip
    table = table.set_index("evaluation")
    paper = paper_point(prob)
    result = Result("weights")
    save_table(result, out, "evaluations", table.reset_index())
    save_table(result, out, "paper_point", pd.DataFrame([paper]))
    save_figure(result, out, plot(table, paper))
    best = table.loc[table.fitness.idxmax()]
    failed = int((table.fitness <= -1e8).sum())
    result.finding = (
        f"PSO ({len(table)} evaluations x {prob.replicates} seeds) finds alpha = "
        f"{best.alpha:.2f}, beta = {best.beta:.2f} with fitness {best.fitness:.0f} s against "
        f"{paper['fitness']:.0f} s for the paper's alpha = beta = 0.5 on the same seeds "
        f"({failed} of them never reached the target). The fitness is 600 s minus the "
        "arrival time, 10 s per collision event and 100 s per extra cluster; beta scales the "
        "cruise speed beta v_flock, so a larger beta arrives sooner unless it costs collisions."
    )
    return result
