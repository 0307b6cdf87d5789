"""Experiments: library functions configs -> runs -> data (CSV) -> figures (PNG and SVG).

Each experiment is registered with a name and a one-line description, and has a quick form
(about a minute on a 2-core machine) and the full size. The CLI and the tests call the same
function.

An experiment is two functions: ``run`` simulates and writes its CSV tables and figures, then
returns ``report(out, quick)``; ``report`` reads only those CSV tables and states the finding
(no simulation), so ``skyflock experiment report DIR`` rebuilds docs/results.md from the data
alone, and the page cannot say what its tables do not. Each run also writes
``NAME_provenance.json`` (``Provenance``: the commit, the UTC times and the command that made
the tables), which the page cites.
"""

from __future__ import annotations

import functools
import json
import subprocess
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from skyflock.viz.style import styled


@dataclass
class Result:
    """What an experiment made: its data tables, figures and a sentence on what they show."""

    name: str
    data: dict[str, Path] = field(default_factory=dict)
    figures: list[Path] = field(default_factory=list)
    finding: str = ""
    made: Provenance | None = None  # None: made before this metadata existed


@dataclass
class Provenance:
    """What made an experiment's tables: ``commit`` (the git HEAD of the source skyflock ran
    from, with " + uncommitted changes" if its tracked sources differed), ``started`` and
    ``finished`` (UTC, ISO 8601 to the second), ``command`` (the CLI equivalent of the run),
    and of the sweep runs behind the tables how many were ``simulated`` by this run and how
    many ``reused`` from the sweep store of an earlier one, and of those how many were
    computed by ``other_code`` than this run's (``record.code.fingerprint``; None: not
    checked, a record from before rows kept their code)."""

    commit: str
    started: str
    finished: str
    command: str
    simulated: int = 0
    reused: int = 0
    other_code: int | None = None

    def sentence(self) -> str:
        runs = self.simulated + self.reused
        store = ""
        if runs:
            store = (f"; of its {runs} sweep runs {self.simulated} were simulated by it and "
                     f"{self.reused} reused from an earlier run's sweep store")  # fmt: skip
            if self.other_code:
                store += f", {self.other_code} of them computed by other code than this run's"
        return (f"Tables made by `{self.command}` at commit {self.commit}, "
                f"{self.started} to {self.finished} UTC{store}.")  # fmt: skip


def provenance_path(out: Path, name: str) -> Path:
    return Path(out) / f"{name}_provenance.json"


def read_provenance(out: Path, name: str) -> Provenance | None:
    """The provenance of experiment ``name``'s tables in ``out``; None if there is none."""
    path = provenance_path(out, name)
    return Provenance(**json.loads(path.read_text())) if path.is_file() else None


def source_commit() -> str:
    """The git HEAD of the checkout this skyflock runs from ("unknown" outside one), with
    " + uncommitted changes" if its tracked files under src/ differ from it."""
    root = Path(__file__).resolve().parents[3]

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              check=True, timeout=30)  # fmt: skip
        return done.stdout.strip()

    try:
        head = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", "src")
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"
    return head + (" + uncommitted changes" if dirty else "")


_SWEEP_RUNS = {"simulated": 0, "reused": 0, "other_code": 0}  # counted by sweep_table in a run
RERUN_STALE = {"on": False}  # `experiment run --rerun-stale`: runs by other code run again


def now_utc() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S")


def recorded(name: str, func: Callable[..., Result]) -> Callable[..., Result]:
    """``func`` writing ``NAME_provenance.json`` beside its tables once they are all written
    (the old record is removed first: tables of an interrupted run have none)."""

    @functools.wraps(func)
    def run(out, quick: bool = False, workers=None, scheduler=None) -> Result:
        path = provenance_path(out, name)
        path.unlink(missing_ok=True)
        commit, started = source_commit(), now_utc()
        _SWEEP_RUNS.update(simulated=0, reused=0, other_code=0)
        result = func(out, quick=quick, workers=workers, scheduler=scheduler)
        command = " ".join([f"skyflock experiment run {name}", *(["--quick"] if quick else []),
                            f"--out {out}", *([f"--workers {workers}"] if workers else []),
                            *([f"--scheduler {scheduler}"] if scheduler else [])])  # fmt: skip
        made = Provenance(commit, started, now_utc(), command, **_SWEEP_RUNS)
        path.write_text(json.dumps(asdict(made), indent=1) + "\n")
        result.made = made
        return result

    return run


@dataclass
class Experiment:
    name: str
    description: str
    run: Callable[..., Result]  # run(out: Path, quick: bool, workers, scheduler) -> Result
    report: Callable[[Path, bool], Result] | None = None  # report(out, quick): CSVs only


REGISTRY: dict[str, Experiment] = {}


def experiment(name: str, description: str):
    """Register ``func(out, quick=False, workers=None, scheduler=None) -> Result``."""

    def wrap(func: Callable[..., Result]) -> Callable[..., Result]:
        func = recorded(name, styled(func))
        REGISTRY[name] = Experiment(name, description, func)
        return func

    return wrap


def reporter(name: str):
    """Register ``func(out, quick=False) -> Result`` as the report of experiment ``name``: the
    finding from the experiment's CSV tables in ``out`` (read with ``read_tables``)."""

    def wrap(func: Callable[..., Result]) -> Callable[..., Result]:
        REGISTRY[name].report = func
        return func

    return wrap


def table_path(out: Path, name: str, key: str) -> Path:
    return Path(out) / f"{name}_{key}.csv"


def save_table(result: Result, out: Path, key: str, table: pd.DataFrame) -> Path:
    path = table_path(out, result.name, key)
    table.to_csv(path, index=False)
    result.data[key] = path
    return path


def write_table(out: Path, name: str, key: str, table: pd.DataFrame) -> Path:
    """Write one CSV table of experiment ``name`` (read back by ``read_tables``)."""
    path = table_path(out, name, key)
    table.to_csv(path, index=False)
    return path


Tables = dict[str, pd.DataFrame]


def read_tables(out: Path, name: str, keys: tuple[str, ...],
                figures: tuple[str, ...] = ("",)) -> tuple[Result, Tables]:  # fmt: skip
    """The tables ``keys`` of experiment ``name`` in ``out`` and a Result listing them and its
    figures (``figures``: PNG/SVG stems after ``name_``; "" is ``name`` itself) that exist.
    A missing table is a one-line error naming it."""
    from skyflock.errors import ConfigError

    result, tables = Result(name, made=read_provenance(out, name)), {}
    for key in keys:
        path = table_path(out, name, key)
        if not path.is_file():
            raise ConfigError("experiment report", str(path),
                              f"the CSV tables of `skyflock experiment run {name}`")  # fmt: skip
        tables[key] = pd.read_csv(path)
        result.data[key] = path
    for stem in figures:
        base = Path(out) / (f"{name}_{stem}" if stem else name)
        result.figures += [p for p in (base.with_suffix(".png"), base.with_suffix(".svg"))
                           if p.exists()]  # fmt: skip
    return result, tables


def sweep_dir(out: Path, key: str, quick: bool) -> Path:
    return Path(out) / "sweeps" / (f"{key}_quick" if quick else key)


def sweep_table(out: Path, key: str, sweep, quick: bool, workers=None,
                scheduler=None) -> pd.DataFrame:  # fmt: skip
    """Run ``sweep`` in ``sweep_dir(out, key, quick)`` and return its per-task table.

    An interrupted experiment continues where it stopped; a directory left by a different
    sweep definition (older code) is replaced. Failed runs raise (they are retried next time)
    rather than leave gaps in the data.
    """
    import shutil

    from skyflock.record.code import fingerprint
    from skyflock.sweep import expand, run_sweep, store

    directory = sweep_dir(out, key, quick)
    if (directory / store.MANIFEST).exists():
        old, tasks = store.load(directory)
        if old != sweep or tasks != expand(sweep):
            shutil.rmtree(directory)
    rerun = RERUN_STALE["on"]
    if rerun and (directory / store.MANIFEST).exists():
        store.forget(directory, store.stale_ids(directory, fingerprint()))
    reused = store.status(directory)["done"] if (directory / store.MANIFEST).exists() else 0
    counts = run_sweep(sweep, directory, workers=workers, scheduler=scheduler)
    _SWEEP_RUNS["reused"] += reused
    _SWEEP_RUNS["simulated"] += counts["done"] - reused
    _SWEEP_RUNS["other_code"] += counts["stale"]
    if counts["failed"]:
        first = json.loads(next((directory / "failed").glob("*.json")).read_text())
        raise RuntimeError(
            f"{counts['failed']} of {counts['tasks']} runs of {directory} failed (first: "
            f"{first['error']}); see `skyflock sweep status {directory}`, fix, and run the "
            "experiment again to retry them"
        )
    return store.table(directory)


def save_figure(result: Result, out: Path, fig, key: str = "") -> list[Path]:
    """Write ``fig`` as PNG and SVG under ``out``; returns both paths."""
    import matplotlib.pyplot as plt

    stem = Path(out) / (f"{result.name}_{key}" if key else result.name)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    fig.savefig(paths[0], dpi=130)
    with plt.rc_context({"svg.hashsalt": "skyflock"}):  # same runs, same SVG bytes
        fig.savefig(paths[1], metadata={"Date": None})
    plt.close(fig)
    result.figures += paths
    return paths


def figure(width: float = 7.0, height: float = 4.5, rows: int = 1, cols: int = 1):
    """A figure and its axes (an array for several panels), Agg backend. Draw it inside a
    ``styled`` function (every registered experiment is one) for skyflock's font sizes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(rows, cols, figsize=(width, height), squeeze=rows * cols == 1)
