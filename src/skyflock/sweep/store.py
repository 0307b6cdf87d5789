"""A sweep directory: its manifest, one Parquet file per finished task, failure records.

    DIR/sweep.json              the sweep (spec) and every task (id, values, replicate, seed)
    DIR/results/<id>.parquet    one row: task columns, config values, scalar metrics
    DIR/failed/<id>.json        a task that raised: its error (retried on resume)
    DIR/trajectories/<id>.nc    only with --trajectories

Files are written to a temporary name and renamed, so a killed process never leaves half a
row; a task is done exactly when its Parquet file exists, which makes resuming idempotent.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pandas as pd

from skyflock.errors import ConfigError
from skyflock.record.atomic import atomic_path, write_atomic
from skyflock.sweep.spec import Sweep, Task

MANIFEST = "sweep.json"


def create(directory: Path, sweep: Sweep, tasks: list[Task]) -> None:
    """Write the manifest of a new sweep (refuses to overwrite another sweep)."""
    directory.mkdir(parents=True, exist_ok=True)
    manifest = directory / MANIFEST
    body = {"sweep": sweep.to_dict(), "tasks": [asdict(t) for t in tasks]}
    if manifest.exists() and json.loads(manifest.read_text()) != body:
        raise ConfigError("--out", str(directory), "a new directory, or --resume for this one")
    for sub in ("results", "failed", "trajectories"):
        (directory / sub).mkdir(exist_ok=True)
    write_atomic(manifest, json.dumps(body, indent=1).encode())


def load(directory: Path) -> tuple[Sweep, list[Task]]:
    """The sweep and tasks of a sweep directory."""
    manifest = Path(directory) / MANIFEST
    if not manifest.is_file():
        raise ConfigError("sweep directory", str(directory), f"a directory holding {MANIFEST}")
    body = json.loads(manifest.read_text())
    return Sweep.from_dict(body["sweep"]), [Task(**t) for t in body["tasks"]]


def done_ids(directory: Path) -> set[str]:
    return {p.stem for p in (Path(directory) / "results").glob("*.parquet")}


def stale_ids(directory: Path, code: str) -> set[str]:
    """The finished tasks whose row was computed by other code than ``code`` (a
    ``record.code.fingerprint``), or by code from before rows recorded theirs."""
    stale = set()
    for path in sorted((Path(directory) / "results").glob("*.parquet")):
        row = pd.read_parquet(path)
        if "code" not in row.columns or row["code"].iloc[0] != code:
            stale.add(path.stem)
    return stale


def forget(directory: Path, task_ids: set[str]) -> None:
    """Remove the results (and kept trajectories) of ``task_ids``: they run again."""
    for task_id in task_ids:
        (Path(directory) / "results" / f"{task_id}.parquet").unlink(missing_ok=True)
        (Path(directory) / "trajectories" / f"{task_id}.nc").unlink(missing_ok=True)


def failed_ids(directory: Path) -> set[str]:
    return {p.stem for p in (Path(directory) / "failed").glob("*.json")} - done_ids(directory)


def status(directory: Path, code: str | None = None) -> dict[str, int]:
    """Counts of done, failed and pending tasks; with ``code`` also ``stale``: the done ones
    computed by other code (``stale_ids``)."""
    _, tasks = load(directory)
    done, failed = done_ids(directory), failed_ids(directory)
    ids = {t.task_id for t in tasks}
    counts = {"tasks": len(ids), "done": len(done & ids), "failed": len(failed & ids),
              "pending": len(ids - done - failed)}  # fmt: skip
    if code is not None:
        counts["stale"] = len(stale_ids(directory, code) & ids)
    return counts


def write_result(directory: Path, row: dict[str, Any], trajectory: bytes | None = None) -> None:
    """Record one finished task (and drop an earlier failure record of it)."""
    directory = Path(directory)
    task_id = row["task_id"]
    if trajectory is not None:
        write_atomic(directory / "trajectories" / f"{task_id}.nc", trajectory)
    with atomic_path(directory / "results" / f"{task_id}.parquet") as tmp:
        pd.DataFrame([row]).to_parquet(tmp, index=False)
    (directory / "failed" / f"{task_id}.json").unlink(missing_ok=True)


def write_failure(directory: Path, task: Task, error: str) -> None:
    body = {"task_id": task.task_id, "params": task.params, "replicate": task.replicate,
            "seed": task.seed, "error": error}  # fmt: skip
    write_atomic(Path(directory) / "failed" / f"{task.task_id}.json", json.dumps(body).encode())


def failures(directory: Path) -> list[dict[str, Any]]:
    """The failure records of tasks that have not (yet) succeeded."""
    ids = failed_ids(directory)
    return [json.loads((Path(directory) / "failed" / f"{i}.json").read_text()) for i in sorted(ids)]


def table(directory: Path) -> pd.DataFrame:
    """Every finished task's row, sorted by task id (one row per task)."""
    files = sorted((Path(directory) / "results").glob("*.parquet"))
    if not files:
        return pd.DataFrame()
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True).sort_values(
        "task_id", ignore_index=True
    )
