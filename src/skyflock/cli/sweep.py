"""``skyflock sweep``: start, resume, inspect and plot sweeps (a thin layer over the library)."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from skyflock.cli.files import read_manifest
from skyflock.errors import ConfigError
from skyflock.record.code import fingerprint

ACTIONS = ("status", "table", "plot", "view")


def build(base: str, sets: list[str], grids: list[str], lists: list[str], randoms: list[str],
          lhs: list[str], samples: int, replicates: int, seed: int,
          trajectories: bool):  # fmt: skip
    """The Sweep described by the command line."""
    from skyflock.sweep.spec import Sweep, from_toml, parse_axis

    axes = [parse_axis(kind, text) for kind, items in
            (("grid", grids), ("list", lists), ("random", randoms), ("lhs", lhs))
            for text in items]  # fmt: skip
    if base.endswith(".toml") and _declares_sweep(base):
        return from_toml(base, tuple(axes), sets=tuple(sets), replicates=replicates,
                         seed=seed, samples=samples, trajectories=trajectories)  # fmt: skip
    return Sweep(base, tuple(sets), tuple(axes), replicates or 1, seed or 0, samples,
                 trajectories)  # fmt: skip


def _declares_sweep(path: str) -> bool:
    """True for a TOML file with a [sweep] table (else it is a scenario file)."""
    import tomllib

    try:
        return "sweep" in tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False


def sweep_folder(directory: Path) -> None:
    """Raise a FileError unless ``directory`` holds a readable sweep manifest."""
    from skyflock.sweep import store

    read_manifest(directory, store.MANIFEST, "a sweep", lambda _: store.load(directory))


def progress_bar():
    """A rich progress bar; returns (context manager, callback for status counts)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn("sweep"), BarColumn(), TextColumn("{task.description}"),
                   TimeElapsedColumn())  # fmt: skip
    job = bar.add_task("", total=None)
    start = time.perf_counter()

    def update(c: dict[str, int]) -> None:
        rate = 60.0 * c["done"] / max(time.perf_counter() - start, 1e-9)
        bar.update(job, total=c["tasks"], completed=c["tasks"] - c["pending"],
                   description=f"done {c['done']}  failed {c['failed']}  remaining "
                   f"{c['pending']}  ({rate:.1f} runs/min)")  # fmt: skip

    return bar, update


def main(what: str | None, directory: Path | None, **options) -> None:
    """Dispatch ``skyflock sweep BASE ...``, ``--resume DIR``, ``status|table|plot DIR``,
    ``view DIR TASK_ID``."""
    from skyflock.sweep import aggregate, store
    from skyflock.sweep.launch import resume, run_sweep

    if what in ACTIONS:
        if directory is None:
            raise ConfigError(f"sweep {what}", None, "a sweep directory")
        sweep_folder(directory)
        if what == "status":
            counts = store.status(directory, code=fingerprint())
            typer.echo("  ".join(f"{k} {v}" for k, v in counts.items()))
            _say_stale(counts)
            for fail in store.failures(directory):
                typer.echo(f"failed {fail['task_id']} {fail['params']}: {fail['error']}")
        elif what == "table":
            wanted = options["y"].split(",") if options["y"] else None
            _print_table(directory, wanted)
        elif what == "view":
            view_task(directory, options.get("task"))
        else:
            x, y = options["x"], options["y"]
            if not x or not y:
                raise ConfigError("sweep plot", (x, y), "--x AXIS and --y METRIC")
            typer.echo(f"plot: {aggregate.plot(directory, x, y)}")
        return
    run_opts = {k: options[k] for k in ("workers", "scheduler", "batch", "rerun_stale")}
    bar, update = progress_bar()
    with bar:
        if options["resume"] is not None:
            sweep_folder(options["resume"])
            counts = resume(options["resume"], progress=update, **run_opts)
        else:
            if what is None or options["out"] is None:
                raise ConfigError("sweep", what, "a base scenario and --out DIR (or --resume DIR)")
            sweep = build(
                what,
                options["sets"],
                options["grids"],
                options["lists"],
                options["randoms"],
                options["lhs"],
                options["samples"],
                options["replicates"],
                options["seed"],
                options["trajectories"],
            )
            counts = run_sweep(sweep, options["out"], progress=update, **run_opts)
    typer.echo("  ".join(f"{k} {v}" for k, v in counts.items()))
    _say_stale(counts)
    if counts["failed"]:
        raise typer.Exit(code=1)


def _say_stale(counts: dict[str, int]) -> None:
    """One line when finished results were computed by other code than this one."""
    if counts.get("stale"):
        typer.echo(f"{counts['stale']} of the {counts['done']} finished runs were computed by "
                   f"other code than this ({fingerprint()}): kept; --rerun-stale runs them "
                   "again")  # fmt: skip


def view_task(directory: Path, task_id: str | None) -> None:
    """``skyflock sweep view DIR TASK_ID``: the viewer of one task (re-simulated from its seed
    when the sweep kept no trajectories)."""
    from skyflock.cli.view import show
    from skyflock.viewer.sweep_task import write_task_viewer

    if not task_id:
        raise ConfigError("sweep view", None, "a task id (see DIR/sweep.json or `sweep table`)")
    page, rerun = write_task_viewer(directory, task_id)
    if rerun:
        typer.echo(f"{task_id}: no kept trajectory (sweep without --trajectories): simulated again")
    show(page)


TABLE_METRICS = ("phi_corr", "phi_vel", "min_distance_run", "collision_events_total",
                 "n_clusters", "time_to_target_s", "active_end")  # fmt: skip


def _print_table(directory: Path, metrics: list[str] | None) -> None:
    """Axes, replicate count, then mean +- 95 % CI of each metric (a default short list)."""
    from rich.console import Console
    from rich.table import Table

    from skyflock.sweep import aggregate, store

    rows = store.table(directory)
    if rows.empty:
        typer.echo("no finished tasks yet")
        return
    metrics = metrics or [m for m in TABLE_METRICS if m in rows.columns]
    table = aggregate.summarise(directory, metrics)
    axes = aggregate.axis_columns(directory)
    out = Table()
    for column in [*axes, "n", *metrics]:
        out.add_column(column, justify="right")
    for _, r in table.iterrows():
        cells = [f"{r[a]:.4g}" if isinstance(r[a], float) else str(r[a]) for a in axes]
        cells.append(str(int(r["n"])))
        cells += [f"{r[m + '_mean']:.4g} ± {r[m + '_ci95']:.2g}" for m in metrics]
        out.add_row(*cells)
    Console(width=200).print(out)
