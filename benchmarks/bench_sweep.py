"""Sweep throughput on a local Dask cluster, and the scheduler's overhead per task.

    .venv/bin/python benchmarks/bench_sweep.py [--replicates 32] [--short 200]

1. Runs per minute of the default scenario (100 drones, 600 s) with 1 and 2 local workers
   (``--replicates`` runs each; compiled kernels are cached beforehand).
2. Overhead per task: ``--short`` near-empty tasks (2 drones, one 0.01 s step) one per
   batch and in automatic batches; the time per task is almost all scheduling.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from skyflock.api import simulate
from skyflock.sweep import Sweep, parse_axis, run_sweep
from skyflock.sweep.execute import connect


def timed_sweep(sweep: Sweep, workers: int, batch: int | None = None) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        counts = run_sweep(sweep, Path(tmp) / "s", workers=workers, batch=batch)
        elapsed = time.perf_counter() - start
    assert counts["done"] == counts["tasks"], counts
    return elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicates", type=int, default=32)
    ap.add_argument("--short", type=int, default=200)
    args = ap.parse_args()
    simulate("default", ["run.duration=1"], metrics=False)  # warm the kernel cache
    for workers in (1, 2):
        start = time.perf_counter()
        with connect(None, workers) as client:
            client.submit(sum, [1, 2]).result()
        print(
            f"start and stop a {workers}-worker LocalCluster: {time.perf_counter() - start:.1f} s",
            flush=True,
        )
    full = Sweep("default", (), (), args.replicates, 0)
    for workers in (1, 2):
        elapsed = timed_sweep(full, workers)
        print(
            f"default 100 drones 600 s, {workers} worker(s): {args.replicates} runs in "
            f"{elapsed:.1f} s = {60 * args.replicates / elapsed:.1f} runs/min",
            flush=True,
        )
    short = Sweep("tiny", ("swarm.count=2", "run.duration=0.01", "run.record_interval=0.01",
                           "comms.delay=0", "sensing.refresh_period=0.01"),
                  (parse_axis("lhs", "swarm.speed=0:1"),), 1, 0, args.short)  # fmt: skip
    for label, batch in (("one task per batch", 1), ("automatic batches", None)):
        elapsed = timed_sweep(short, 2, batch)
        print(f"{args.short} near-empty tasks, 2 workers, {label}: {elapsed:.1f} s = "
              f"{1000 * elapsed / args.short:.1f} ms per task (cluster start included)",
              flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
