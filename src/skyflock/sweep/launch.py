"""Start or resume a sweep: run what is missing, write results as they arrive."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from skyflock.record.code import fingerprint
from skyflock.sweep import store
from skyflock.sweep.execute import connect, execute
from skyflock.sweep.spec import Sweep, Task, expand

Progress = Callable[[dict[str, int]], None]


def run_sweep(sweep: Sweep, directory: str | Path, workers: int | None = None,
              scheduler: str | None = None, batch: int | None = None,
              progress: Progress | None = None,
              rerun_stale: bool = False) -> dict[str, int]:  # fmt: skip
    """Create the sweep directory (or continue a matching one) and run every missing task.

    Returns the final status counts, with ``stale``: the results kept from other code than
    this (``record.code.fingerprint``); ``rerun_stale`` runs those again instead.
    ``progress`` gets the counts after every result.
    """
    directory = Path(directory)
    tasks = expand(sweep)
    store.create(directory, sweep, tasks)
    return _run_missing(directory, sweep, tasks, workers, scheduler, batch, progress,
                        rerun_stale)  # fmt: skip


def resume(directory: str | Path, workers: int | None = None, scheduler: str | None = None,
           batch: int | None = None, progress: Progress | None = None,
           rerun_stale: bool = False) -> dict[str, int]:  # fmt: skip
    """Run the tasks of an existing sweep directory that have no result yet (failed ones too,
    and with ``rerun_stale`` the ones computed by other code); counts as ``run_sweep``."""
    sweep, tasks = store.load(Path(directory))
    return _run_missing(Path(directory), sweep, tasks, workers, scheduler, batch, progress,
                        rerun_stale)  # fmt: skip


def _run_missing(directory: Path, sweep: Sweep, tasks: list[Task], workers, scheduler, batch,
                 progress, rerun_stale: bool) -> dict[str, int]:  # fmt: skip
    if rerun_stale:
        store.forget(directory, store.stale_ids(directory, fingerprint()))
    done = store.done_ids(directory)
    todo = [t for t in tasks if t.task_id not in done]
    counts = store.status(directory)
    counts["failed"] = 0  # failures are retried: they count again as they come back
    counts["pending"] = len(todo)
    if progress:
        progress(dict(counts))

    def on_result(task: Task, outcome: dict) -> None:
        if "row" in outcome:
            store.write_result(directory, outcome["row"], outcome.get("trajectory"))
            counts["done"] += 1
        else:
            store.write_failure(directory, task, outcome["error"])
            counts["failed"] += 1
        counts["pending"] -= 1
        if progress:
            progress(dict(counts))

    if todo:
        with connect(scheduler, workers) as client:
            execute(sweep, todo, client, on_result, batch)
    return store.status(directory, code=fingerprint())
