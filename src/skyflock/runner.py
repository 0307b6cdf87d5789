"""Run a scenario and write its results folder (used by the CLI and the tests)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from skyflock.config import Scenario, dump_toml


def run_and_save(sc: Scenario, out: Path, progress: bool = True):
    """Simulate ``sc``; write trajectory.nc, metrics.json, scenario.toml and overview.png.

    Ctrl-C stops the simulation early; what was recorded until then is still written, and
    ``metrics.json`` says ``"complete": false``. Returns ({label: path}, steady-state summary).
    """
    from skyflock import kernel_cache
    from skyflock.api import simulate
    from skyflock.metrics import summary
    from skyflock.record import save_trajectory
    from skyflock.viz.overview import overview

    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(dump_toml(sc))
    if progress and not kernel_cache.is_warm():
        print("compiling the simulation kernels (first run only, about 20 s)...", file=sys.stderr)
    traj = _with_progress(sc, simulate) if progress else simulate(sc, keep_partial=True)
    complete = bool(traj.attrs["complete"])
    if not complete:
        print(f"interrupted at t = {float(traj.time[-1]):g} s: writing what was recorded",
              file=sys.stderr)  # fmt: skip
    summ = summary(traj)
    paths = {
        "trajectory": save_trajectory(traj, out / "trajectory.nc"),
        "metrics": out / "metrics.json",
        "plot": out / "overview.png",
    }
    record = {"summary": summ, "seed": sc.run.seed, "complete": complete}
    paths["metrics"].write_text(json.dumps(record, indent=2))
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
        return simulate(
            sc,
            progress=lambda k, n: bar.update(task, completed=k * sc.run.dt),
            keep_partial=True,
        )
