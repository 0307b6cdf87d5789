"""The ``skyflock`` command line: a thin layer over library functions.

Heavy modules (numba kernels, xarray, matplotlib) are imported inside the commands, so
``skyflock --help`` is instant. Errors that are the user's to fix (a scenario value, a path
that cannot be used: :class:`skyflock.errors.UserError`, or an OSError on a path the command
was given, or a full disk) print one line and exit with code 2; ``--debug`` adds the
traceback. Any other exception is a bug and keeps its traceback (exit code 1).
"""

from __future__ import annotations

import functools
import os
import sys
import traceback
from pathlib import Path
from typing import Annotated

import typer

from skyflock.cli import files
from skyflock.errors import ConfigError, UserError

app = typer.Typer(
    help="skyflock: decentralized multi-UAV flocking simulator.", no_args_is_help=True
)


@app.callback()
def options(
    ctx: typer.Context,
    plugin: Annotated[
        list[str] | None,
        typer.Option(
            "--plugin",
            help="Allow importing this outside controller: a Python file "
            "or a module name (repeatable; docs/controllers.md).",
        ),
    ] = None,
    debug: Annotated[
        bool,
        typer.Option(help="Show the traceback of user errors and numba's own errors from plugins."),
    ] = False,
) -> None:
    """Options for every command: which outside controllers may be imported.

    --debug and --plugin reach the command's child processes (workers, the figure) through
    the environment (SKYFLOCK_DEBUG, SKYFLOCK_PLUGINS); both are restored when the command
    ends, so a command run inside a Python process leaves that process as it was.
    """
    saved = {k: os.environ.get(k) for k in ("SKYFLOCK_DEBUG", "SKYFLOCK_PLUGINS")}
    ctx.call_on_close(lambda: _restore_environment(saved))
    if debug:
        os.environ["SKYFLOCK_DEBUG"] = "1"
    if plugin:
        from skyflock import plugins

        try:
            plugins.allow(*plugin)
        except ConfigError as exc:
            _fail(exc)


def _restore_environment(saved: dict[str, str | None]) -> None:
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", "-s", help="Override a value: section.key=value (repeatable)."),
]


def _user_errors(func):
    """Every command's wrapper: a user error becomes one line on stderr and exit code 2.

    User errors are :class:`UserError` (ConfigError, FileError) and the OSErrors that
    :func:`files.os_error_of_user` attributes to the command's paths or a full disk. Other
    exceptions (bugs) pass with their traceback.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except UserError as exc:
            _fail(exc)
        except OSError as exc:
            error = files.os_error_of_user(exc, files.user_paths(kwargs))
            if error is None:
                raise
            _fail(error, exc)

    wrapper.user_errors = True
    return wrapper


def _fail(error: Exception, cause: BaseException | None = None) -> None:
    """Print ``error: <one line>`` (after the traceback with --debug) and exit with code 2."""
    if os.environ.get("SKYFLOCK_DEBUG"):
        traceback.print_exception(cause or error, file=sys.stderr)
    typer.echo(f"error: {error}", err=True)
    raise typer.Exit(code=2) from None


@app.command()
@_user_errors
def run(
    scenario: Annotated[str, typer.Argument(help="Preset name or TOML file.")] = "default",
    set_: SetOption = None,
    out: Annotated[Path | None, typer.Option(help="Output folder (default: under runs/).")] = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
    view: Annotated[
        bool, typer.Option(help="Then write view.html and serve it on 127.0.0.1 (docs/viewer.md).")
    ] = False,
    resume: Annotated[
        Path | None,
        typer.Option(help="Continue the killed or stopped run of this folder (its own scenario)."),
    ] = None,
    checkpoint_every: Annotated[
        float | None,
        typer.Option(
            min=0.0, help="Wall-clock s between checkpoints (default 10; 0: every record)."
        ),
    ] = None,
) -> None:
    """Run one scenario; write trajectory.nc, metrics.json and overview.png (as it goes:
    a killed run keeps its records so far and continues with --resume)."""
    from skyflock.viz.drawer import prestart

    prestart()  # the figure's process imports matplotlib while this one starts
    from skyflock.config import load_scenario
    from skyflock.runner import CHECKPOINT_EVERY, resume_run, run_and_save

    every = CHECKPOINT_EVERY if checkpoint_every is None else checkpoint_every

    def report(paths, summary) -> None:  # printed while the figure is still being drawn
        _print_summary(summary, files.read_json(paths["metrics"]).get("fitness_note"))
        for label, path in paths.items():
            typer.echo(f"{label:>10}: {path}")

    if resume is not None:
        if set_ or out is not None:
            raise ConfigError("--resume", str(resume), "no --set or --out with it: the run "
                              "goes on with its own scenario in its own folder")  # fmt: skip
        paths, _ = resume_run(resume, not quiet, checkpoint_every=every, report=report)
    else:
        sc = load_scenario(scenario, set_ or [])
        out = files.output_dir(out or default_out_dir(scenario, sc.run.seed))
        paths, _ = run_and_save(sc, out, not quiet, checkpoint_every=every, report=report)
    if view:
        from skyflock.cli.view import view as view_run

        view_run([paths["trajectory"].parent], serve=True)


@app.command()
@_user_errors
def presets() -> None:
    """List the shipped scenario presets, and the vehicle and weather presets."""
    from skyflock.config import list_presets
    from skyflock.config.sections import DESCRIPTIONS, SECTION_PRESETS

    typer.echo("scenarios (skyflock run NAME):")
    for name, text in list_presets().items():
        typer.echo(f"  {name:<16} {text}")
    for section, table in SECTION_PRESETS.items():
        typer.echo(f"{section} presets (--set {section}.preset=NAME):")
        for name in table:
            typer.echo(f"  {name:<16} {DESCRIPTIONS[name].split(': ', 1)[1]}")


@app.command()
@_user_errors
def controllers(
    name: Annotated[str | None, typer.Argument(help="One controller: its parameters.")] = None,
) -> None:
    """List the controllers (built in, installed, allowed with --plugin), or one controller's
    parameters with their units, defaults and ranges."""
    from skyflock.config.reference import controllers_text

    typer.echo(controllers_text(name), nl=False)


@app.command()
@_user_errors
def sweep(
    what: Annotated[
        str | None,
        typer.Argument(
            help="Base scenario (preset or TOML), a sweep TOML with a [sweep] table, or "
            "status | table | plot | view."
        ),
    ] = None,
    directory: Annotated[
        Path | None, typer.Argument(help="Sweep directory (status, table, plot, view).")
    ] = None,
    task: Annotated[str | None, typer.Argument(help="view: the task id.")] = None,
    set_: SetOption = None,
    grid: Annotated[
        list[str] | None,
        typer.Option(help="Grid axis path=v1,v2,... (repeatable; axes combine as a product)."),
    ] = None,
    values: Annotated[
        list[str] | None,
        typer.Option("--list", help="List axis path=v1,v2,... (list axes are zipped)."),
    ] = None,
    random: Annotated[
        list[str] | None, typer.Option(help="Random axis path=low:high (uniform; see --samples).")
    ] = None,
    lhs: Annotated[
        list[str] | None, typer.Option(help="Latin-hypercube axis path=low:high (see --samples).")
    ] = None,
    samples: Annotated[int, typer.Option(help="Points of the random / lhs axes.")] = 0,
    replicates: Annotated[
        int | None, typer.Option(help="Runs per point, own seeds (default 1).")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Root seed of the sweep (default 0).")] = None,
    out: Annotated[Path | None, typer.Option(help="New sweep directory.")] = None,
    resume: Annotated[Path | None, typer.Option(help="Resume the sweep in this directory.")] = None,
    workers: Annotated[
        int | None, typer.Option(help="Local worker processes (default: cores).")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="tcp://HOST:PORT of a Dask scheduler.")
    ] = None,
    batch: Annotated[int | None, typer.Option(help="Tasks per batch (default: automatic).")] = None,
    trajectories: Annotated[bool, typer.Option(help="Also keep each run's NetCDF.")] = False,
    rerun_stale: Annotated[
        bool,
        typer.Option(
            help="Run again the finished runs computed by other code than this one "
            "(kept and counted as stale by default)."
        ),
    ] = False,
    x: Annotated[str | None, typer.Option("--x", help="plot: the axis.")] = None,
    y: Annotated[str | None, typer.Option("--y", help="plot: the metric.")] = None,
) -> None:
    """Sweeps with replicates on a local or remote Dask cluster; resumable."""
    from skyflock.cli.sweep import main

    main(what, directory, sets=set_ or [], grids=grid or [], lists=values or [],
         randoms=random or [], lhs=lhs or [], samples=samples, replicates=replicates, seed=seed,
         out=out, resume=resume, workers=workers, scheduler=scheduler, batch=batch,
         trajectories=trajectories, rerun_stale=rerun_stale, x=x, y=y, task=task)  # fmt: skip


@app.command()
@_user_errors
def optimize(
    scenario: Annotated[str | None, typer.Argument(help="Base scenario (preset or TOML).")] = None,
    set_: SetOption = None,
    param: Annotated[
        list[str] | None, typer.Option(help="Tuned parameter path=low:high (repeatable).")
    ] = None,
    log_param: Annotated[
        list[str] | None,
        typer.Option(help="Tuned parameter searched on a log scale, path=low:high."),
    ] = None,
    fitness: Annotated[
        str, typer.Option(help="'vasarhelyi' or an expression over summary metrics, maximised.")
    ] = "vasarhelyi",
    optimizer: Annotated[str, typer.Option(help="pso, cma or random (search).")] = "cma",
    population: Annotated[
        int | None,
        typer.Option(
            help="PSO particles / CMA-ES offspring per generation (default: "
            "nevergrad's, 40 for PSO); the budget must hold 3 generations."
        ),
    ] = None,
    budget: Annotated[
        int | None,
        typer.Option(help="Number of evaluations (default 20; with --resume: raise it)."),
    ] = None,
    replicates: Annotated[int, typer.Option(help="Runs per evaluation (averaged).")] = 1,
    seed: Annotated[int, typer.Option(help="Root seed (optimizer and runs).")] = 0,
    parallel: Annotated[int, typer.Option(help="Candidates evaluated at once.")] = 2,
    out: Annotated[Path | None, typer.Option(help="New optimisation directory.")] = None,
    resume: Annotated[Path | None, typer.Option(help="Continue the run in this directory.")] = None,
    workers: Annotated[int | None, typer.Option(help="Local worker processes.")] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="tcp://HOST:PORT of a Dask scheduler.")
    ] = None,
) -> None:
    """Tune controller parameters with PSO, CMA-ES or random search (nevergrad); resumable."""
    from skyflock import optimize as opt

    def show(done: int, total: int, best: float) -> None:
        typer.echo(f"evaluations {done}/{total}  best fitness {best:.6g}")

    if resume is not None:
        files.read_manifest(resume, "optimize.json", "an optimisation", opt.Problem.from_dict)
        best = opt.resume(resume, budget, workers, scheduler, show)
        directory = resume
    else:
        if scenario is None or out is None or not (param or log_param):
            raise ConfigError("optimize", scenario, "a base scenario, --param and --out DIR")
        params = [opt.parse_param(p) for p in param or []]
        params += [opt.parse_param(p, log=True) for p in log_param or []]
        problem = opt.Problem(scenario, tuple(set_ or []), tuple(params), fitness, optimizer,
                              budget or 20, replicates, seed, parallel, population)  # fmt: skip
        best = opt.optimize(problem, out, workers, scheduler, show)
        directory = out
    typer.echo(f"best: {best['params']} fitness {best['fitness']:.6g}")
    typer.echo(f"scenario: {Path(directory) / 'best.toml'}")
    if stale := opt.stale_evaluations(directory):
        typer.echo(f"{stale} of the evaluations were computed by other code than this one "
                   "(resumed from an earlier skyflock): the search mixes both")  # fmt: skip


experiment_app = typer.Typer(help="The paper's experiments and the theory checks.")
app.add_typer(experiment_app, name="experiment")


@experiment_app.command("list")
@_user_errors
def experiment_list() -> None:
    """List the experiments."""
    from skyflock.experiments import REGISTRY
    from skyflock.experiments.report import ordered

    for name in ordered():
        typer.echo(f"{name:<20} {REGISTRY[name].description}")


@experiment_app.command("run")
@_user_errors
def experiment_run(
    name: Annotated[str, typer.Argument(help="Experiment name, or all.")],
    quick: Annotated[bool, typer.Option(help="Reduced size (about a minute).")] = False,
    out: Annotated[
        Path, typer.Option(help="Output folder (all: docs/results, with docs/results.md).")
    ] = Path("runs/experiments"),
    workers: Annotated[int | None, typer.Option(help="Local worker processes.")] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="tcp://HOST:PORT of a Dask scheduler.")
    ] = None,
    rerun_stale: Annotated[
        bool,
        typer.Option(
            help="Run again the sweep runs kept from other code than this one "
            "(reused, and counted in the provenance, by default)."
        ),
    ] = False,
) -> None:
    """Run one experiment (or all, which also writes results.md): data as CSV, figures as
    PNG and SVG."""
    from skyflock.experiments.framework import RERUN_STALE

    RERUN_STALE["on"] = rerun_stale
    try:
        _experiment_run(name, quick, out, workers, scheduler)
    finally:
        RERUN_STALE["on"] = False


def _experiment_run(name: str, quick: bool, out: Path, workers, scheduler) -> None:
    from skyflock.experiments import REGISTRY
    from skyflock.experiments.report import run_all

    if name == "all":
        if out == Path("runs/experiments"):
            out = Path("docs/results")
        page = out.parent / "results.md" if out == Path("docs/results") else out / "results.md"
        files.output_dir(out)
        results = run_all(out, quick, workers, scheduler, page)
        typer.echo(f"results: {page}")
    elif name in REGISTRY:
        files.output_dir(out)
        results = [REGISTRY[name].run(out, quick=quick, workers=workers, scheduler=scheduler)]
    else:
        raise ConfigError("experiment", name, f"all, or one of: {', '.join(REGISTRY)}")
    for r in results:
        typer.echo(f"{r.name}: {r.finding}")
        for path in [*r.data.values(), *r.figures]:
            typer.echo(f"  {path}")


@experiment_app.command("report")
@_user_errors
def experiment_report(
    directory: Annotated[Path, typer.Argument(help="Folder of the experiments' CSV tables.")],
    quick: Annotated[bool, typer.Option(help="The tables are of the quick sizes.")] = False,
    page: Annotated[
        Path | None,
        typer.Option(
            help="Page to write (default: docs/results.md for docs/results, else DIR/results.md)."
        ),
    ] = None,
) -> None:
    """Rebuild the results page from the CSV tables in DIR alone (no simulation)."""
    from skyflock.experiments.report import report_all

    if not directory.is_dir():
        raise ConfigError("experiment report", str(directory), "a folder of experiment tables")
    if page is None:
        page = directory.parent / "results.md" if directory == Path("docs/results") else (
            directory / "results.md")  # fmt: skip
    report_all(directory, quick, page)
    typer.echo(f"results: {page}")


@app.command()
@_user_errors
def validate(
    scenario: Annotated[str, typer.Argument(help="Preset name or TOML file.")],
    set_: SetOption = None,
) -> None:
    """Check a scenario and print it, fully resolved, as TOML."""
    from skyflock.config import dump_toml, load_scenario

    typer.echo(dump_toml(load_scenario(scenario, set_ or [])), nl=False)


@app.command()
@_user_errors
def plot(run_dir: Annotated[Path, typer.Argument(help="A folder written by `run`.")]) -> None:
    """Redraw overview.png of a run folder from its trajectory.nc."""
    from skyflock.viz.overview import overview

    path = run_dir / "overview.png"
    traj = files.read_run(run_dir)
    overview(traj, path)
    typer.echo(f"overview: {path}")
    _say_if_incomplete(traj)


@app.command()
@_user_errors
def summary(run_dir: Annotated[Path, typer.Argument(help="A folder written by `run`.")]) -> None:
    """Print the steady-state summary of a run folder (as `run` does at its end)."""
    from skyflock.metrics import summary as summarise
    from skyflock.metrics.summary import fitness_note
    from skyflock.record import scenario_of

    traj = files.read_run(run_dir)
    _print_summary(summarise(traj), fitness_note(scenario_of(traj)))
    _say_if_incomplete(traj)


def _say_if_incomplete(traj) -> None:
    """One line when a run has only part of its records (stopped, killed or interrupted)."""
    if not int(traj.attrs.get("complete", 1)):
        why = traj.attrs.get("stopped") or "killed or interrupted; skyflock run --resume goes on"
        typer.echo(f"incomplete run: records up to t = {float(traj.time[-1]):g} s ({why})")


@app.command()
@_user_errors
def animate(
    run_dir: Annotated[Path, typer.Argument(help="A folder written by `run`.")],
    links: Annotated[bool, typer.Option(help="Draw the links within comms range.")] = False,
    fmt: Annotated[
        str, typer.Option("--format", help="gif (no extra tools) or mp4 (ffmpeg).")
    ] = "gif",
    fps: Annotated[int, typer.Option(help="Frames per second.")] = 10,
    max_frames: Annotated[int, typer.Option(help="At most this many records drawn.")] = 200,
) -> None:
    """Animate a run: drones with headings, links, target, arena, obstacles and a clock."""
    from skyflock.viz.animate import animate as make

    path = make(files.read_run(run_dir), run_dir / f"animation.{fmt}",
                links, fps, max_frames)  # fmt: skip
    typer.echo(f"animation: {path}")


from skyflock.cli.view import view  # noqa: E402 (skyflock view, in its own module)

app.command()(_user_errors(view))


def default_out_dir(scenario: str, seed: int) -> Path:
    """runs/<scenario>-seed<seed>-<timestamp>."""
    import time

    stem = Path(scenario).stem
    return Path("runs") / f"{stem}-seed{seed}-{time.strftime('%Y%m%d-%H%M%S')}"


def _print_summary(summary: dict[str, float], note: str | None = None) -> None:
    """The steady-state table; ``note``: why the fitness is not defined, instead of its row."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Steady state (t >= {summary['steady_from_s']:g} s)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        ("phi_corr (velocity correlation)", "phi_corr", "{:.3f}"),
        ("phi_corr within clusters", "phi_corr_cluster", "{:.3f}"),
        ("v_a (Vicsek order)", "v_a", "{:.3f}"),
        ("phi_vel (mean speed, m/s)", "phi_vel", "{:.2f}"),
        ("phi_coll (collision ratio)", "phi_coll", "{:.2e}"),
        ("collisions in the run", "collision_events_total", "{:d}"),
        ("min distance in the run (m)", "min_distance_run", "{:.2f}"),
        ("clusters (mean)", "n_clusters", "{:.2f}"),
        ("disconnected agents (mean)", "n_disconnected", "{:.2f}"),
        ("phi_wall (m)", "phi_wall", "{:.2f}"),
        ("neighbours in range", "neighbors_in_range", "{:.1f}"),
    ]
    if note is None:
        rows.append(("fitness (Vasarhelyi 2018)", "fitness", "{:.3f}"))
    rows.append(("drones flying at the end", "active_end", "{:d}"))
    if summary["crashed"]:
        rows.append(("drones crashed", "crashed", "{:d}"))
    if "energy_used_mean_J" in summary:
        rows += [
            ("drones landed (battery)", "landed", "{:d}"),
            ("energy used per drone (J)", "energy_used_mean_J", "{:.4g}"),
            ("energy left above the reserve per drone (J)", "energy_left_mean_J", "{:.4g}"),
            ("first landing (s; nan: none)", "first_landing_s", "{:.1f}"),
            ("last landing (s; nan: none)", "last_landing_s", "{:.1f}"),
        ]
    if "energy_start" in summary:
        rows += [
            ("lattice energy H at the start (m^2/s^2)", "energy_start", "{:.4g}"),
            ("lattice energy H at the end (m^2/s^2)", "energy_end", "{:.4g}"),
            ("largest rise of H between records", "energy_max_rise", "{:.3g}"),
        ]
    if "obstacle_clearance_min_m" in summary:
        rows.append(("closest to an obstacle (m; < 0: inside)", "obstacle_clearance_min_m",
                     "{:.2f}"))  # fmt: skip
    if "time_to_target_s" in summary:
        rows += [
            ("arrival: centroid within R + d (s; nan: never)", "centroid_arrival_s", "{:.1f}"),
            ("90 % of drones within R + d (s; nan: never)", "time_to_target_s", "{:.1f}"),
            ("centroid to target at the end (m)", "centroid_distance_end_m", "{:.1f}"),
            ("mean path length (m)", "path_length_mean_m", "{:.0f}"),
        ]
    for label, key, fmt in rows:
        table.add_row(label, fmt.format(summary[key]))
    Console(file=sys.stdout).print(table)
    if note:
        typer.echo(note)


def main() -> None:  # pragma: no cover
    app()
