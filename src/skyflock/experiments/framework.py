"""Experiments: library functions configs -> runs -> data (CSV) -> figures (PNG and SVG).

Each experiment is registered with a name and a one-line description, and has a quick form
(about a minute on a 2-core machine) and the full size. The CLI and the tests call the same
function.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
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


@dataclass(frozen=True)
class Experiment:
    name: str
    description: str
    run: Callable[..., Result]  # run(out: Path, quick: bool, workers, scheduler) -> Result


REGISTRY: dict[str, Experiment] = {}


def experiment(name: str, description: str):
    """Register ``func(out, quick=False, workers=None, scheduler=None) -> Result``."""

    def wrap(func: Callable[..., Result]) -> Callable[..., Result]:
        func = styled(func)
        REGISTRY[name] = Experiment(name, description, func)
        return func

    return wrap


def save_table(result: Result, out: Path, key: str, table: pd.DataFrame) -> Path:
    path = Path(out) / f"{result.name}_{key}.csv"
    table.to_csv(path, index=False)
    result.data[key] = path
    return path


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

    from skyflock.sweep import expand, run_sweep, store

    directory = sweep_dir(out, key, quick)
    if (directory / store.MANIFEST).exists():
        old, tasks = store.load(directory)
        if old != sweep or tasks != expand(sweep):
            shutil.rmtree(directory)
    counts = run_sweep(sweep, directory, workers=workers, scheduler=scheduler)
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
