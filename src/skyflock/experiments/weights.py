"""``weights``: the paper's PSO over alpha, beta in [0, 1], read as the alignment and tracking
weights of the proposed ``viragh_ctt`` (DESIGN section 1), against random search at the same
budget, with the best points re-evaluated on fresh seeds.

PSO (nevergrad, as the paper) tunes ``controller.alignment_weight`` (alpha, the friction
term) and ``controller.tracking_weight`` (beta, the tracking term, whose speed far from the
target is beta v_flock = beta 4 m/s) on the fig2 flight: the ``paper`` preset, 100 drones,
1 s delay, outer noise 1 m^2/s^3, a static target 500 m away, collisions counted. The fitness
(maximised, in s) is

    600 - (time to reach the target) - 10 s per collision event - 100 s per extra cluster,

averaged over the replicate seeds (the same seeds for every candidate); a run that never
arrives scores as failed (``skyflock.optimize.FAILED``). Three searches, each of ``budget``
evaluations on the same replicate seeds:

- ``pso``: a swarm of ``population`` particles over ``budget / population`` generations;
- ``random``: nevergrad's random search (the baseline a PSO must beat at equal budget);
- ``pso, v_max = v0``: the same PSO with the desired speed capped at Table 1's v0 = 2 m/s
  (``controller.v_max``), so that beta cannot buy speed: above beta = 0.5 it only makes the
  tracking term outweigh repulsion and friction inside the cap (the cap binds the sum of the
  terms; below 0.5 the flock still cruises slower).

Then the best point of each search, and the paper's alpha = beta = 0.5 (with and without the
cap), fly ``fresh`` new seeds, the same for every point (paired): their mean fitness, arrival,
collisions and clusters with 95 % intervals, and the difference best minus paper per seed.
The optimisations live in OUT/sweeps/weights_* and resume after an interruption.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis.stats import mean_interval
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    write_table,
)
from skyflock.experiments.framework import sweep_dir as opt_dir
from skyflock.metrics.quality import add_status, is_flock, tally
from skyflock.optimize import FAILED, Param, Problem, evaluate_points, optimize
from skyflock.sweep.spec import task_seed
from skyflock.viz.style import styled

FLIGHT = ("mission.target=[400.0, 300.0]", "mission.radius=30", "mission.slowdown=4",
          "vehicle.collisions=count", "run.record_interval=2", "comms.delay=1.0")  # fmt: skip
CAP = ("controller.v_max=2.0",)
FITNESS = "600 - centroid_arrival_s - 10 * collision_events_total - 100 * (n_clusters - 1)"
ALPHA, BETA = "controller.alignment_weight", "controller.tracking_weight"
PARAMS = (Param(ALPHA, 0.0, 1.0), Param(BETA, 0.0, 1.0))
SEARCHES = {"pso": ("pso", ()), "random": ("random", ()), "pso, v_max = v0": ("pso", CAP)}
FULL = {"budget": 48, "population": 8, "replicates": 2, "duration": 600.0, "fresh": 10}
QUICK = {"budget": 6, "population": 2, "replicates": 1, "duration": 600.0, "fresh": 2}
KEEP = ("centroid_arrival_s", "collision_events_total", "n_clusters", "phi_vel",
        "link_success")  # fmt: skip
FRESH_ROOT = 2020  # root of the fresh seeds (not the optimisation's replicate seeds)
REACH_M = 500.0 - 34.0  # m from the start to the arrival circle R + d (FLIGHT's target)


def problem(s: dict, search: str) -> Problem:
    optimizer, extra = SEARCHES[search]
    population = s["population"] if optimizer == "pso" else None
    return Problem("paper", (*FLIGHT, *extra, f"run.duration={s['duration']}"), PARAMS, FITNESS,
                   optimizer, s["budget"], s["replicates"], 0, 2, population)  # fmt: skip


def key(search: str) -> str:
    return "weights_" + search.replace(", v_max = v0", "_capped")


def search_table(prob: Problem, directory: Path, search: str) -> pd.DataFrame:
    """The recorded evaluations of one search: index, generation, alpha, beta, fitness."""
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
    size = prob.population or 1
    return pd.DataFrame([{"search": search, "evaluation": r["index"],
                          "generation": r["index"] // size if prob.population else np.nan,
                          "alpha": r["params"][ALPHA], "beta": r["params"][BETA],
                          "fitness": r["fitness"],
                          "failed_seeds": sum(v <= FAILED / 2 for v in r["values"])}
                         for r in records])  # fmt: skip


def run_search(out: Path, quick: bool, s: dict, search: str, workers, scheduler) -> pd.DataFrame:
    prob = problem(s, search)
    directory = opt_dir(out, key(search), quick)
    spec = directory / "optimize.json"
    if spec.exists() and json.loads(spec.read_text()) != json.loads(json.dumps(prob.to_dict())):
        shutil.rmtree(directory)  # a different (older) definition: start again
    optimize(prob, directory, workers, scheduler)
    return search_table(prob, directory, search)


def fresh_points(evaluations: pd.DataFrame) -> dict[str, tuple[dict, str]]:
    """label -> (params, search whose flight it uses): each search's best and the paper's."""
    points = {
        "paper (0.5, 0.5)": ({ALPHA: 0.5, BETA: 0.5}, "pso"),
        "paper (0.5, 0.5), v_max = v0": ({ALPHA: 0.5, BETA: 0.5}, "pso, v_max = v0"),
    }
    for search, part in evaluations.groupby("search", sort=False):
        best = part.loc[part.fitness.idxmax()]
        points[f"best of {search}"] = ({ALPHA: float(best.alpha), BETA: float(best.beta)},
                                       search)  # fmt: skip
    return points


def reevaluate(out: Path, quick: bool, s: dict, evaluations: pd.DataFrame, workers,
               scheduler) -> pd.DataFrame:  # fmt: skip
    """Every point of ``fresh_points`` on ``fresh`` new seeds (the same for every point)."""
    seeds = [task_seed(FRESH_ROOT, f"fresh {k}") for k in range(s["fresh"])]
    points = fresh_points(evaluations)
    records = []
    for search in SEARCHES:  # one call per flight (the cap or not)
        mine = {label: params for label, (params, flight) in points.items() if flight == search}
        if mine:
            records += evaluate_points(problem(s, search), mine, seeds,
                                       opt_dir(out, "weights_fresh", quick), workers, scheduler,
                                       KEEP)  # fmt: skip
    rows = []
    for r in sorted(records, key=lambda r: (list(points).index(r["label"]), r["seed_index"])):
        if r["error"]:
            raise RuntimeError(f"re-evaluation {r['label']}, seed {r['seed']} failed: "
                               f"{r['error']}")  # fmt: skip
        params, search = points[r["label"]]
        m = r["metrics"]
        rows.append({"point": r["label"], "search": search, "alpha": params[ALPHA],
                     "beta": params[BETA], "v_max_m_s": 2.0 if SEARCHES[search][1] else 4.0,
                     "seed_index": r["seed_index"], "fitness": r["fitness"],
                     "arrival_s": m["centroid_arrival_s"],
                     "collision_events": m["collision_events_total"],
                     "n_clusters": m["n_clusters"], "phi_vel": m["phi_vel"],
                     "link_success": m["link_success"]})  # fmt: skip
    return add_status(pd.DataFrame(rows), 100)


def scored(fitness: pd.Series) -> pd.Series:
    """The fitness with a failed run (never arrived) as 0 s instead of FAILED."""
    return fitness.where(fitness > FAILED / 2, 0.0)


@styled
def plot(evaluations: pd.DataFrame, fresh: pd.DataFrame):
    """Convergence (fitness per evaluation and best so far, per search), the particle spread
    per generation, the candidates in the (alpha, beta) plane, and the fresh-seed fitness."""
    fig, axes = figure(14.0, 9.5, 2, 2)
    conv, spread, plane, check = axes[0][0], axes[0][1], axes[1][0], axes[1][1]
    ok = evaluations[evaluations.fitness > FAILED / 2]
    floor = ok.fitness.min() - 20 if len(ok) else 0.0
    for k, (search, part) in enumerate(evaluations.groupby("search", sort=False)):
        color = f"C{k}"
        shown = part.fitness.where(part.fitness > FAILED / 2)
        conv.plot(part.evaluation, shown, "o", ms=3, alpha=0.5, color=color)
        best = shown.fillna(-np.inf).cummax().replace(-np.inf, np.nan)
        conv.plot(part.evaluation, best, "-", lw=2, color=color, label=f"{search}: best so far")
        lost = part[shown.isna()]
        if len(lost):
            conv.plot(lost.evaluation, np.full(len(lost), floor), "x", color=color)
        if part.generation.notna().any():
            final = part.loc[part.fitness.idxmax()]
            dist = np.hypot(part.alpha - final.alpha, part.beta - final.beta)
            by_gen = part.assign(dist=dist).groupby("generation")
            spread.plot(by_gen.alpha.std() + by_gen.beta.std(), "-o", color=color,
                        label=f"{search}: spread (sd α + sd β)")  # fmt: skip
            spread.plot(by_gen.dist.mean(), "--s", color=color, ms=4,
                        label=f"{search}: mean distance to its best")  # fmt: skip
        good = part[part.fitness > FAILED / 2]
        plane.scatter(good.alpha, good.beta, s=16, color=color, alpha=0.6, label=search)
        best_row = part.loc[part.fitness.idxmax()]
        plane.plot(best_row.alpha, best_row.beta, "*", color=color, ms=14, mec="k")
    if (evaluations.fitness <= FAILED / 2).any():
        conv.plot([], [], "kx", label="never arrived (drawn at the bottom)")
    conv.set_xlabel("evaluation")
    conv.set_ylabel("fitness (s)")
    conv.set_title("convergence: each evaluation (dots) and the best so far")
    spread.set_xlabel("generation")
    spread.set_ylabel("α, β units")
    spread.set_title("PSO particles per generation")
    plane.plot(0.5, 0.5, "P", color="k", ms=10, label="paper (0.5, 0.5)")
    plane.plot([], [], "*", color="0.5", mec="k", ms=12, label="best of each search")
    plane.set_xlabel("alpha (alignment weight)")
    plane.set_ylabel("beta (tracking weight)")
    plane.set_xlim(0, 1)
    plane.set_ylim(0, 1)
    plane.set_title("candidates (failed runs left out)")
    labels = list(fresh.point.unique())
    for k, label in enumerate(labels):
        est = mean_interval(scored(fresh[fresh.point == label].fitness))
        err = est.hi - est.value if np.isfinite(est.hi) else 0.0
        check.errorbar([est.value], [k], xerr=[[err], [err]], fmt="o", capsize=3, color="k")
    check.set_yticks(range(len(labels)), labels, fontsize=8)
    check.set_xlabel("fitness on fresh seeds (s; failed runs as 0), mean and 95 % CI")
    check.set_ylabel("evaluated point")
    check.set_title(f"re-evaluated on {fresh.seed_index.nunique()} fresh seeds")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    for ax in (conv, spread, plane):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


@experiment("weights", "PSO over the alignment and tracking weights alpha, beta of viragh_ctt, "
                       "against random search, re-evaluated on fresh seeds")  # fmt: skip
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    evaluations = pd.concat([run_search(out, quick, s, search, workers, scheduler)
                             for search in SEARCHES], ignore_index=True)  # fmt: skip
    fresh = reevaluate(out, quick, s, evaluations, workers, scheduler)
    first = write_table(out, "weights", "evaluations", evaluations)
    second = write_table(out, "weights", "fresh", fresh)
    save_figure(Result("weights"), out, plot(pd.read_csv(first), pd.read_csv(second)))
    return report(out, quick)


def _search_text(part: pd.DataFrame) -> str:
    search = part.search.iloc[0]
    best = part.loc[part.fitness.idxmax()]
    failed = int((part.failed_seeds > 0).sum())
    text = (f"{search} ({len(part)} evaluations): best alpha = {best.alpha:.2f}, beta = "
            f"{best.beta:.2f}, fitness {best.fitness:.0f} s; {failed} evaluations with a run "
            "that never arrived")  # fmt: skip
    if part.generation.notna().any():
        dist = np.hypot(part.alpha - best.alpha, part.beta - best.beta)
        by_gen = part.assign(dist=dist).groupby("generation").dist.mean()
        gens = len(by_gen)
        text += (
            f"; {gens} generations of {int(len(part) / gens)}: the mean distance of a "
            f"generation's particles to the best point is {by_gen.iloc[0]:.2f} in generation 0 "
            f"(random) and {by_gen.iloc[-1]:.2f} in generation {gens - 1} "
            f"({'closer' if by_gen.iloc[-1] < by_gen.iloc[0] else 'not closer'})"
        )
    return text


def _fresh_text(fresh: pd.DataFrame) -> str:
    parts = []
    for label, rows in fresh.groupby("point", sort=False):
        fit = mean_interval(scored(rows.fitness))
        arrived = rows.arrival_s.notna()
        parts.append(f"{label} (α = {rows.alpha.iloc[0]:.2f}, β = {rows.beta.iloc[0]:.2f}, "
                     f"v_max = {rows.v_max_m_s.iloc[0]:g} m/s): fitness {fit.text('{:.0f}', 's')}"
                     f", arrived {int(arrived.sum())}/{len(rows)} (median "
                     f"{rows.arrival_s.median():.0f} s, the centroid at "
                     f"{REACH_M / rows.arrival_s.median():.2f} m/s), {tally(rows.status)}, "
                     f"collision events {int(rows.collision_events.max())} at most, clusters "
                     f"{rows.n_clusters.max():.2f} at most")  # fmt: skip
    return "; ".join(parts)


def _paired(fresh: pd.DataFrame, a: str, b: str) -> str:
    """b minus a on the same fresh seeds (fitness, failed runs as 0), paired interval."""
    x = scored(fresh[fresh.point == a].set_index("seed_index").fitness)
    y = scored(fresh[fresh.point == b].set_index("seed_index").fitness)
    est = mean_interval((y - x).dropna())
    word = "better" if est.lo > 0 else "worse" if est.hi < 0 else "no difference shown"
    return f"{b} minus {a}: {est.text('{:+.0f}', 's')}, {word}"


def finding(evaluations: pd.DataFrame, fresh: pd.DataFrame) -> str:
    searches = "; ".join(_search_text(part) for _, part in
                         evaluations.groupby("search", sort=False))  # fmt: skip
    flock = is_flock(fresh.status)
    pairs = [
        _paired(fresh, "paper (0.5, 0.5)", "best of pso"),
        _paired(fresh, "best of random", "best of pso"),
        _paired(fresh, "paper (0.5, 0.5), v_max = v0", "best of pso, v_max = v0"),
    ]
    return (
        "Fitness: 600 s minus the arrival time, 10 s per collision event and 100 s per extra "
        "cluster, mean over the replicate seeds (the same for every candidate); beta scales "
        "the cruise speed beta v_flock, so an uncapped larger beta arrives sooner unless it "
        f"costs collisions. Searches: {searches}. On {fresh.seed_index.nunique()} fresh seeds "
        f"(the same for every point; {int((~flock).sum())} of {len(fresh)} runs without a "
        f"flock; a run that never arrived scores 0): {_fresh_text(fresh)}. Paired on the "
        f"fresh seeds: {'; '.join(pairs)}."
    )


@reporter("weights")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "weights", ("evaluations", "fresh"))
    result.finding = finding(tables["evaluations"], tables["fresh"])
    return result
