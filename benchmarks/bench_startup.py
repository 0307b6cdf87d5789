"""Start-up benchmark: where a warm ``skyflock run tiny`` spends its time.

Each repeat runs, in a fresh Python process (kernels already cached), the phases that
``skyflock run`` goes through one after another, timing each, and separately the whole
command. Prints the fastest of the repeats per phase (the least disturbed figure) and
writes JSON with every repeat.

    .venv/bin/python benchmarks/bench_startup.py --repeat 5 --json benchmarks/results/startup.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time

PHASES = r"""
import json, sys, time
marks = [("start", time.perf_counter())]
def mark(name):
    marks.append((name, time.perf_counter()))
import skyflock.cli.main
mark("import the CLI (typer, rich)")
from skyflock.config import load_scenario
sc = load_scenario("tiny")
mark("import config, validate the scenario (pydantic)")
from skyflock.sim.run import run
mark("import the simulator (numba, controllers)")
rec = run(sc)
mark("first run: load the cached kernels, simulate")
run(sc)
mark("second run: simulate only")
from skyflock.record import to_trajectory
from skyflock.metrics import add_time_series, summary
mark("import record and metrics (xarray, pandas)")
traj = to_trajectory(rec)
add_time_series(traj)
summary(traj)
mark("metrics (first call: load their kernels)")
from skyflock.record import save_trajectory
save_trajectory(traj, sys.argv[1] + "/t.nc")
mark("write trajectory.nc (h5netcdf; dask probes for a cluster)")
from skyflock.viz.overview import overview
mark("import the figure code (matplotlib)")
overview(traj, sys.argv[1] + "/o.png")
mark("draw and write overview.png")
print(json.dumps([(b[0], b[1] - a[1]) for a, b in zip(marks, marks[1:])]))
"""


def phases(folder: str) -> list[tuple[str, float]]:
    """Seconds per phase, in a fresh process."""
    out = subprocess.run([sys.executable, "-c", PHASES, folder], check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    return [tuple(p) for p in json.loads(out.strip().splitlines()[-1])]


def whole_command(folder: str) -> float:
    """Wall time of ``skyflock run tiny --quiet``."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "skyflock.cli", "run", "tiny", "--quiet", "--out", folder]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        whole_command(folder)  # warm the kernel cache
        runs = [phases(folder) for _ in range(args.repeat)]
        totals = [whole_command(folder) for _ in range(args.repeat)]
    names = [name for name, _ in runs[0]]
    best = {name: min(r[i][1] for r in runs) for i, name in enumerate(names)}
    for name in names:
        print(f"{best[name]:6.2f} s  {name}")
    print(f"{sum(best.values()):6.2f} s  sum of the fastest phases")
    print(f"{min(totals):6.2f} s  whole `skyflock run tiny --quiet` (fastest of {args.repeat}; "
          f"all: {', '.join(f'{t:.2f}' for t in totals)})")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"phases": runs, "whole_command_s": totals}, fh, indent=1)


if __name__ == "__main__":
    main()
