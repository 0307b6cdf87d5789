"""Run a scenario and write its results folder (used by the CLI and the tests)."""

from __future__ import annotations

import json
from pathlib import Path

from skyflock.config import Scenario, dump_toml


def run_and_save(sc: Scenario, out: Path, progress: bool = True):
    """Simulate ``sc``; write trajectory.nc, metrics.json, scenario.toml and overview.png.

    Returns ({label: path}, steady-state summary).
    """
    from skyflock.api import simulate
    from skyflock.metrics import summary
    from skyflock.record import save_trajectory
    from skyflock.viz.overview import overview

    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(dump_toml(sc))
    traj = _with_progress(sc, simulate) if progress else simulate(sc)
    summ = summary(traj)
    paths = {
        "trajectory": save_trajectory(traj, out / "trajectory.nc"),
        "metrics": out / "metrics.json",
        "plot": out / "overview.png",
    }
    paths["metrics"].write_text(json.dumps({"summary": summ, "seed": sc.run.seed}, indent=2))
    overview(traj, paths["plot"])
    return paths, summ


def _with_progress(sc: Scenario, simulate):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn("[bold]simulating"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s simulated"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task("run", total=sc.run.duration)
        return simulate(sc, progress=lambda k, n: bar.update(task, completed=k * sc.run.dt))
