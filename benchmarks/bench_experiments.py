"""Cost of the paper's experiments: wall time of each ``--quick`` run, and the CPU time of the
full-size sweeps already on disk.

    .venv/bin/python benchmarks/bench_experiments.py [--only fig2,fig3] [--sweeps DIR]

1. Runs every experiment (or ``--only`` those) with ``quick=True`` and 2 workers in a temporary
   directory, after one warm-up run that fills the kernel cache, and prints the wall time.
2. With ``--sweeps DIR`` (the sweeps a full ``skyflock experiment run all`` left there), sums the
   per-run ``wall_s`` of every sweep: the CPU seconds a full-size experiment spends in runs.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pandas as pd

from skyflock.api import simulate
from skyflock.experiments import REGISTRY
from skyflock.experiments.report import ordered


def time_quick(names: list[str], workers: int) -> None:
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            REGISTRY[name].run(Path(tmp), quick=True, workers=workers)
            print(f"{name:>18} --quick: {time.perf_counter() - start:6.1f} s", flush=True)


def sweep_cpu(root: Path) -> None:
    for folder in sorted(p for p in root.iterdir() if (p / "results").is_dir()):
        parts = [pd.read_parquet(f, columns=["wall_s"]) for f in (folder / "results").glob("*")]
        if not parts:
            continue
        wall = pd.concat(parts)["wall_s"]
        print(f"{folder.name:>28}: {len(wall):4d} runs, {wall.sum():7.0f} s in runs "
              f"({wall.mean():6.1f} s each)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated experiment names")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sweeps", type=Path, default=None)
    args = ap.parse_args()
    names = [n for n in ordered() if not args.only or n in args.only.split(",")]
    simulate("default", ["run.duration=1"], metrics=False)  # warm the kernel cache
    time_quick(names, args.workers)
    if args.sweeps is not None:
        sweep_cpu(args.sweeps)


if __name__ == "__main__":
    main()
