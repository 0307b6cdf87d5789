"""Running tasks: one ``simulate()`` each, in batches, on a Dask cluster.

With no address a ``dask.distributed.LocalCluster`` of single-threaded worker processes,
bound to 127.0.0.1, runs the tasks; with ``scheduler="tcp://HOST:PORT"`` an existing cluster
does. Workers only need skyflock installed (and any outside controller, at the same path or
as a package: checked before anything is submitted); they return rows (and trajectory bytes
when asked), and the client writes every result as it arrives.
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import time
import traceback
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from skyflock.errors import ConfigError
from skyflock.sweep.spec import Sweep, Task

TARGET_BATCH_SECONDS = 2.0  # batch short tasks so each batch runs about this long
COST_PER_AGENT_STEP = 1.5e-7  # s, a rough single-core cost for batch sizing only


def run_task(sweep: Sweep, task: Task) -> dict[str, Any]:
    """Run one task; returns {"row": ...} or {"error": ...} (never raises)."""
    from skyflock.api import simulate
    from skyflock.config import load_scenario
    from skyflock.metrics import summary
    from skyflock.record.code import fingerprint

    start = time.perf_counter()
    try:
        sc = load_scenario(sweep.base, task.overrides(sweep))
        traj = simulate(sc)
        row = {"task_id": task.task_id, "replicate": task.replicate, "seed": task.seed,
               **task.params, **summary(traj)}  # fmt: skip
        row["wall_s"] = time.perf_counter() - start
        row["code"] = fingerprint()  # which code computed the row (a resume checks it)
        out: dict[str, Any] = {"row": row}
        if sweep.trajectories:
            from skyflock.record import save_trajectory

            with tempfile.TemporaryDirectory() as tmp:
                path = save_trajectory(traj, Path(tmp) / "t.nc")
                out["trajectory"] = path.read_bytes()
        return out
    except Exception as exc:
        return {"error": f"{type(exc).__name__}: {exc}", "trace": traceback.format_exc()}


def run_batch(sweep: Sweep, tasks: list[Task], allowed: tuple[str, ...] = ()) -> list[dict]:
    """Run a batch of tasks on one worker, in order, with the client's plugin permissions."""
    if allowed:
        from skyflock import plugins

        plugins.allow(*allowed)
    return [run_task(sweep, task) | {"task_id": task.task_id} for task in tasks]


def missing_plugins(specs: tuple[str, ...]) -> list[str]:
    """The allowed plugins this process cannot import (run on each worker)."""
    import importlib.util

    from skyflock import plugins

    return [s for s in specs if not (Path(s).is_file() if plugins.is_file(s)
                                     else importlib.util.find_spec(s) is not None)]  # fmt: skip


def check_plugins(client) -> tuple[str, ...]:
    """The client's plugin permissions, after checking every worker can import them."""
    from skyflock import plugins

    specs = tuple(sorted(plugins.allowed()))
    if specs:
        for worker, missing in client.run(missing_plugins, specs).items():
            if missing:
                raise ConfigError("--plugin", missing[0], "a file at the same path on every "
                                  "worker, or a package installed there (not on "
                                  f"{worker})")  # fmt: skip
    return specs


def batch_size(sweep: Sweep, n_tasks: int, workers: int) -> int:
    """Tasks per batch: enough for ~TARGET_BATCH_SECONDS of work, but >= 4 batches/worker."""
    from skyflock.config import load_scenario

    sc = load_scenario(sweep.base, list(sweep.overrides))
    seconds = sc.swarm.count * sc.steps * COST_PER_AGENT_STEP
    size = max(1, math.ceil(TARGET_BATCH_SECONDS / max(seconds, 1e-6)))
    return max(1, min(size, math.ceil(n_tasks / (4 * workers))))


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)))


@contextmanager
def connect(scheduler: str | None, workers: int | None, timeout: float = 5.0):
    """A Dask client (context manager): to ``scheduler`` if given, else to a new loopback
    LocalCluster, whose worker processes are shut down on exit (closing a client does not
    close a cluster it was handed)."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(
                "--scheduler", scheduler, f"a reachable Dask scheduler ({type(exc).__name__})"
            ) from None
        with client:
            yield client
        return
    os.environ["SKYFLOCK_THREADS"] = "1"  # one core per worker process
    logging.getLogger("distributed").setLevel(logging.ERROR)  # the in-process scheduler
    with (
        LocalCluster(
            n_workers=workers or default_workers(),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def execute(
    sweep: Sweep,
    tasks: list[Task],
    client,
    on_result: Callable[[Task, dict], None],
    batch: int | None = None,
) -> None:
    """Submit ``tasks`` in batches; call ``on_result(task, outcome)`` as each batch finishes."""
    from dask.distributed import as_completed

    if not tasks:
        return
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    size = batch or batch_size(sweep, len(tasks), workers)
    by_id = {t.task_id: t for t in tasks}
    batches = [tasks[i : i + size] for i in range(0, len(tasks), size)]
    allowed = check_plugins(client)
    futures = [client.submit(run_batch, sweep, b, allowed, pure=False, retries=2)
               for b in batches]  # fmt: skip
    for future in as_completed(futures):
        for outcome in future.result():
            on_result(by_id[outcome["task_id"]], outcome)
