"""The viewer of one task of a sweep: its kept trajectory, or the task run again.

A sweep keeps trajectories only with ``--trajectories``; otherwise the task is simulated
again from the sweep's base scenario, overrides and the task's seed, as the sweep's workers
ran it (``sweep.execute.run_task``), which gives the same records.
"""

from __future__ import annotations

from pathlib import Path

from skyflock.errors import ConfigError
from skyflock.viewer.page import write_page


def task_trajectory(directory: str | Path, task_id: str):
    """(trajectory, whether it was re-simulated) of task ``task_id`` of a sweep directory."""
    from skyflock.sweep import store

    directory = Path(directory)
    sweep, tasks = store.load(directory)
    task = next((t for t in tasks if t.task_id == task_id), None)
    if task is None:
        shown = ", ".join(t.task_id for t in tasks[:3]) + (", ..." if len(tasks) > 3 else "")
        raise ConfigError("sweep view", task_id, f"a task id of {directory} ({shown})")
    kept = directory / "trajectories" / f"{task_id}.nc"
    if kept.is_file():
        from skyflock.record import load_trajectory

        return load_trajectory(kept), False
    from skyflock.api import simulate
    from skyflock.config import load_scenario

    return simulate(load_scenario(sweep.base, task.overrides(sweep))), True


def write_task_viewer(directory: str | Path, task_id: str, out: str | Path | None = None,
                      every: int | None = None) -> tuple[Path, bool]:  # fmt: skip
    """Write DIR/view-TASK_ID.html (or ``out``); returns (path, whether it was re-simulated)."""
    traj, rerun = task_trajectory(directory, task_id)
    out = Path(out) if out else Path(directory) / f"view-{task_id}.html"
    return write_page([(traj, f"{Path(directory).name} {task_id}")], out, every), rerun
