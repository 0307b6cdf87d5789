"""Parameter optimisation: PSO (as the paper), CMA-ES (as Vásárhelyi et al. 2018) or random
search (the baseline either must beat) from nevergrad, evaluated in parallel through the sweep
executor, resumable.

PSO and CMA-ES work in generations of ``population`` candidates (``population()``: PSO
defaults to nevergrad's 40 particles). A budget of fewer than ``MIN_GENERATIONS``
generations is refused: PSO's first ``population`` evaluations are its random initial
particles, so such a run is a random search under another name.

Each evaluation runs ``replicates`` simulations of the candidate. The replicate seeds are
the same for every candidate (common random numbers: differences between candidates are
not masked by different noise). The fitness is maximised: ``"vasarhelyi"`` (the summary's
Vásárhelyi 2018 fitness) or an expression over the summary's metrics, e.g.
``"phi_corr - 10 * phi_coll"``, averaged over the replicates.

    DIR/optimize.json            the problem
    DIR/evaluations/<k>.json     evaluation k: parameters, fitness, per-replicate values,
                                 the code that computed them (``codes``)
    DIR/best.toml                the best parameters as a ready-to-use scenario
    DIR/convergence.png          fitness per evaluation and the best so far

Resuming replays the recorded evaluations into a freshly seeded optimizer (same asks, same
tells, in the same order) and evaluates only the candidates that have no record.
"""

from __future__ import annotations

import ast
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from skyflock.errors import ConfigError
from skyflock.sweep.execute import connect, execute
from skyflock.sweep.spec import Sweep, Task, task_seed

OPTIMIZERS = {"pso": "PSO", "cma": "CMA", "random": "RandomSearch"}
MIN_GENERATIONS = 3  # PSO and CMA-ES: the budget must hold this many populations
FUNCTIONS = {"abs": abs, "min": min, "max": max, "sqrt": math.sqrt, "log": math.log,
             "exp": math.exp}  # fmt: skip
FAILED = -1e9  # fitness told for an evaluation whose simulation raised


@dataclass(frozen=True)
class Param:
    """One tuned config path with its bounds (log: search log-uniformly, low > 0)."""

    path: str
    low: float
    high: float
    log: bool = False


def parse_param(text: str, log: bool = False) -> Param:
    """``path=low:high``."""
    flag = "--log-param" if log else "--param"
    path, _, spec = text.partition("=")
    try:
        low, high = (float(v) for v in spec.split(":"))
    except ValueError:
        raise ConfigError(
            f"{flag} {path}", spec, "numeric bounds low:high, e.g. 0.05:0.5"
        ) from None
    if not low < high or (log and low <= 0):
        raise ConfigError(f"{flag} {path}", spec, "low < high (and low > 0 on a log scale)")
    return Param(path.strip(), low, high, log)


@dataclass(frozen=True)
class Problem:
    """What to tune and how to score it."""

    base: str
    overrides: tuple[str, ...]
    params: tuple[Param, ...]
    fitness: str = "vasarhelyi"
    optimizer: str = "cma"
    budget: int = 20
    replicates: int = 1
    seed: int = 0
    parallel: int = 2  # candidates asked (and evaluated) at once
    population: int | None = None  # PSO particles / CMA-ES offspring (None: the default)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self) | {"params": [asdict(p) for p in self.params]}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Problem:
        return cls(**(d | {"params": tuple(Param(**p) for p in d["params"]),
                           "overrides": tuple(d["overrides"])}))  # fmt: skip


def check_fitness(expression: str) -> None:
    """Reject anything but arithmetic over metric names and a few functions."""
    if expression == "vasarhelyi":
        return
    try:
        tree = ast.parse(expression, mode="eval")
    except SyntaxError:
        raise ConfigError(
            "--fitness",
            expression,
            "'vasarhelyi' or an arithmetic expression "
            "over metric names, e.g. 'phi_corr - 10 * phi_coll'",
        ) from None
    allowed = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Constant, ast.Name, ast.Load,
               ast.Call, ast.operator, ast.unaryop)  # fmt: skip
    for node in ast.walk(tree):
        if not isinstance(node, allowed) or (isinstance(node, ast.Call) and not (
                isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS)):  # fmt: skip
            raise ConfigError(
                "--fitness", expression, f"arithmetic over metric names and {', '.join(FUNCTIONS)}"
            )


def check_fitness_defined(expression: str, sc) -> None:
    """Refuse, before any run, a fitness that the scenario's controller leaves undefined
    (the Vásárhelyi fitness without a preferred speed): optimising NaN optimises nothing."""
    from skyflock.metrics.summary import fitness_note

    note = fitness_note(sc)
    names = {"fitness", "F_speed"}
    uses = expression == "vasarhelyi" or any(
        isinstance(node, ast.Name) and node.id in names
        for node in ast.walk(ast.parse(expression, mode="eval")))  # fmt: skip
    if note and uses:
        raise ConfigError("--fitness", expression, f"an expression over other summary metrics, "
                          f"e.g. 'phi_corr - 10 * phi_coll' ({note})")  # fmt: skip


def score(expression: str, summary: dict[str, Any]) -> float:
    """The fitness of one run's summary; NaN (a metric the run left undefined, such as the
    arrival time of a flock that never arrived) scores as a failed run (``FAILED``)."""
    if expression == "vasarhelyi":
        value = float(summary["fitness"])
        return value if math.isfinite(value) else FAILED
    names = {k: v for k, v in summary.items() if isinstance(v, int | float)}
    try:
        value = float(eval(compile(expression, "<fitness>", "eval"),
                           {"__builtins__": {}, **FUNCTIONS}, names))  # fmt: skip
    except NameError as exc:
        raise ConfigError("--fitness", expression, f"known metric names ({exc})") from None
    return value if math.isfinite(value) else FAILED


def _parametrization(problem: Problem):
    import nevergrad as ng

    space = {}
    for p in problem.params:
        cls = ng.p.Log if p.log else ng.p.Scalar
        space[p.path] = cls(lower=p.low, upper=p.high)
    param = ng.p.Dict(**space)
    param.random_state.seed(problem.seed)
    return param


def population(problem: Problem) -> int | None:
    """Candidates per generation: the problem's ``population``, or nevergrad's default (PSO:
    max(40, parallel) particles; CMA-ES, which nevergrad runs as its bounded variant on
    skyflock's bounded parameters: max(4 + floor(ln dimension), parallel + 1)); None for
    random search and for a one-parameter CMA-ES, which nevergrad flies as a (1+1) search."""
    if problem.optimizer == "random":
        return None
    if problem.optimizer == "pso":
        return max(problem.population or 40, problem.parallel)
    if problem.population is not None:
        return max(problem.population, problem.parallel + 1)
    if len(problem.params) == 1:
        return None
    return max(4 + int(math.log(len(problem.params))), problem.parallel + 1)


def check_budget(problem: Problem) -> None:
    """Refuse a PSO or CMA-ES budget below MIN_GENERATIONS generations, in one line."""
    if problem.optimizer not in OPTIMIZERS:
        raise ConfigError("--optimizer", problem.optimizer, f"one of {', '.join(OPTIMIZERS)}")
    if problem.population is not None and problem.population < 2:
        raise ConfigError("--population", problem.population, ">= 2")
    if problem.population is not None and problem.optimizer == "cma" and len(problem.params) < 2:
        raise ConfigError(
            "--population",
            problem.population,
            "CMA-ES with at least two parameters (one is a (1+1) search)",
        )
    size = population(problem)
    if size is not None and problem.budget < MIN_GENERATIONS * size:
        raise ConfigError(
            "--budget", problem.budget,
            f">= {MIN_GENERATIONS} generations of {size} = {MIN_GENERATIONS * size} for "
            f"{problem.optimizer} (fewer are little more than its random first generation); "
            "raise --budget or lower --population",
        )  # fmt: skip


def _optimizer(problem: Problem):
    import nevergrad as ng

    check_budget(problem)
    if problem.optimizer == "pso":
        family = ng.optimizers.ConfPSO(popsize=population(problem))
    elif problem.optimizer == "cma" and problem.population is not None:
        # nevergrad's CMAbounded (what its CMA picks for bounded parameters), resized
        family = ng.optimizers.ParametrizedCMA(scale=1.5884, popsize=problem.population,
                                               elitist=True, diagonal=True)  # fmt: skip
    else:
        family = getattr(ng.optimizers, OPTIMIZERS[problem.optimizer])
    return family(parametrization=_parametrization(problem), budget=problem.budget,
                  num_workers=problem.parallel)  # fmt: skip


def _record_path(directory: Path, index: int) -> Path:
    return directory / "evaluations" / f"{index:05d}.json"


def optimize(problem: Problem, directory: str | Path, workers: int | None = None,
             scheduler: str | None = None, progress=None) -> dict[str, Any]:  # fmt: skip
    """Run (or continue) an optimisation; returns the best evaluation."""
    from skyflock.config import load_scenario

    directory = Path(directory)
    check_fitness(problem.fitness)
    check_budget(problem)
    sc = load_scenario(
        problem.base, [*problem.overrides, *(f"{p.path}={p.low}" for p in problem.params)]
    )  # fmt: skip  (bad paths fail here)
    check_fitness_defined(problem.fitness, sc)
    (directory / "evaluations").mkdir(parents=True, exist_ok=True)
    spec_file = directory / "optimize.json"
    same = json.loads(json.dumps(problem.to_dict())) | {"budget": None}  # may be raised
    if spec_file.exists() and json.loads(spec_file.read_text()) | {"budget": None} != same:
        raise ConfigError("--out", str(directory), "a new directory, or --resume for this one")
    spec = json.dumps(problem.to_dict(), indent=1)
    if not spec_file.exists() or spec_file.read_text() != spec:  # a resume rewrites nothing
        spec_file.write_text(spec)
    opt = _optimizer(problem)
    sweep = Sweep(problem.base, problem.overrides)
    seeds = [task_seed(problem.seed, f"replicate {r}") for r in range(problem.replicates)]
    records: list[dict[str, Any]] = []
    with connect(scheduler, workers) as client:
        index = 0
        while index < problem.budget:
            batch = [opt.ask() for _ in range(min(problem.parallel, problem.budget - index))]
            fresh = []
            for k, cand in enumerate(batch):
                path = _record_path(directory, index + k)
                if path.exists():
                    rec = json.loads(path.read_text())
                    values = [cand.value[p.path] for p in problem.params]
                    if not np.allclose(values, [rec["params"][p.path] for p in problem.params]):
                        raise ConfigError(
                            "--resume",
                            str(directory),
                            "the same optimizer and seed as the recorded run",
                        )
                    records.append(rec)
                else:
                    fresh.append((index + k, cand))
            _evaluate(problem, directory, sweep, seeds, fresh, client, records)
            for k, cand in enumerate(batch):
                opt.tell(cand, -_find(records, index + k)["fitness"])
            index += len(batch)
            if progress:
                progress(index, problem.budget, max(r["fitness"] for r in records))
    return _finish(problem, directory, records)


def _evaluate(problem, directory, sweep, seeds, fresh, client, records) -> None:
    """Run every replicate of the fresh candidates; record each evaluation as it completes."""
    tasks, pending = [], {}
    for index, cand in fresh:
        params = {p.path: float(cand.value[p.path]) for p in problem.params}
        pending[index] = {"index": index, "params": params, "values": {}, "errors": []}
        tasks += [Task(params, r, s, f"{index}-{r}") for r, s in enumerate(seeds)]

    def on_result(task: Task, outcome: dict) -> None:
        index = int(task.task_id.split("-")[0])
        rec = pending[index]
        if "row" in outcome:
            rec["values"][task.replicate] = score(problem.fitness, outcome["row"])
            rec["codes"] = sorted({*rec.get("codes", ()), outcome["row"]["code"]})
        else:
            rec["errors"].append(outcome["error"])
            rec["values"][task.replicate] = FAILED
        if len(rec["values"]) == len(seeds):
            rec["fitness"] = float(np.mean(list(rec["values"].values())))
            rec["values"] = [rec["values"][r] for r in range(len(seeds))]
            _record_path(directory, index).write_text(json.dumps(rec))
            records.append(rec)

    if tasks:
        execute(sweep, tasks, client, on_result, batch=1)


def stale_evaluations(directory: str | Path) -> int:
    """How many recorded evaluations were computed (in part) by other code than this one
    (``record.code.fingerprint``), or before evaluations kept their code."""
    from skyflock.record.code import fingerprint

    paths = sorted((Path(directory) / "evaluations").glob("*.json"))
    codes = [json.loads(p.read_text()).get("codes") for p in paths]
    return sum(c != [fingerprint()] for c in codes)


def _find(records: list[dict[str, Any]], index: int) -> dict[str, Any]:
    return next(r for r in records if r["index"] == index)


def _finish(problem: Problem, directory: Path, records: list[dict[str, Any]]) -> dict[str, Any]:
    """Write best.toml and the convergence plot; return the best evaluation."""
    from skyflock.config import dump_toml, load_scenario

    records = sorted(records, key=lambda r: r["index"])
    best = max(records, key=lambda r: r["fitness"])
    sets = [f"{path}={value}" for path, value in best["params"].items()]
    sc = load_scenario(problem.base, [*problem.overrides, *sets])
    header = (f"# best of {len(records)} evaluations ({problem.optimizer}, fitness "
              f"{problem.fitness!r} = {best['fitness']:.6g})\n")  # fmt: skip
    (directory / "best.toml").write_text(header + dump_toml(sc))
    plot_convergence(records, directory / "convergence.png", problem.fitness)
    return best


def plot_convergence(records: list[dict[str, Any]], out: Path, label: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fitness = np.array([r["fitness"] for r in records])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(fitness, "o", ms=4, alpha=0.6, label="evaluation")
    ax.plot(np.maximum.accumulate(fitness), "-", lw=2, label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel(f"fitness ({label})")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def resume(directory: str | Path, budget: int | None = None, workers: int | None = None,
           scheduler: str | None = None, progress=None) -> dict[str, Any]:  # fmt: skip
    """Continue the optimisation recorded in ``directory`` (optionally to a larger budget)."""
    spec = Path(directory) / "optimize.json"
    if not spec.is_file():
        raise ConfigError("--resume", str(directory), "a directory holding optimize.json")
    problem = Problem.from_dict(json.loads(spec.read_text()))
    if budget is not None:
        problem = Problem.from_dict(problem.to_dict() | {"budget": budget})
    return optimize(problem, directory, workers, scheduler, progress)


def evaluate_points(problem: Problem, points: dict[str, dict[str, float]], seeds: list[int],
                    directory: str | Path, workers: int | None = None,
                    scheduler: str | None = None,
                    keep: tuple[str, ...] = ()) -> list[dict[str, Any]]:  # fmt: skip
    """Re-evaluate named parameter sets ``points`` (label -> {path: value}) of ``problem`` on
    the explicit run ``seeds`` (the same for every point: paired comparisons), one record per
    point and seed in ``directory`` (``<label>-<k>.json``: the fitness and the summary metrics
    ``keep``), written as each run finishes; recorded runs are not run again. Returns every
    record (label, seed index, seed, params, fitness, metrics, error)."""
    import hashlib

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    sweep = Sweep(problem.base, problem.overrides)
    records, tasks, labels = [], [], {}
    for label, params in points.items():
        for k, seed in enumerate(seeds):
            ident = hashlib.sha1(json.dumps([label, params, seed]).encode()).hexdigest()[:12]
            path = directory / f"{ident}.json"
            if path.exists():
                records.append(json.loads(path.read_text()))
            else:
                tasks.append(Task({p: float(v) for p, v in params.items()}, k, seed, ident))
                labels[ident] = label

    def on_result(task: Task, outcome: dict) -> None:
        row = outcome.get("row", {})
        rec = {"label": labels[task.task_id], "seed_index": task.replicate, "seed": task.seed,
               "params": task.params,
               "fitness": score(problem.fitness, row) if row else FAILED,
               "metrics": {k: row.get(k) for k in keep}, "error": outcome.get("error")}  # fmt: skip
        (directory / f"{task.task_id}.json").write_text(json.dumps(rec))
        records.append(rec)

    if tasks:
        with connect(scheduler, workers) as client:
            execute(sweep, tasks, client, on_result, batch=1)
    return sorted(records, key=lambda r: (list(points).index(r["label"]), r["seed_index"]))
