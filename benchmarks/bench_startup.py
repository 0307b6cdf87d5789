"""Start-up benchmark: where a warm ``skyflock run tiny`` spends its time.

Each repeat runs, in a fresh Python process (kernels already cached), the phases that
``skyflock run`` goes through one after another, timing each (wall and CPU of the process),
and in another fresh process the figure's (what ``viz.drawer``'s child does). Then the whole
command, timed from outside: when its table is on stdout and when it exits (the figure is
drawn in a second process that it waits for). Prints the fastest of the repeats per phase
(the least disturbed figure) with the load average, and writes JSON with every repeat.

    .venv/bin/python benchmarks/bench_startup.py --repeat 5 --json benchmarks/results/startup.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

PHASES = r"""
import json, sys, time
marks = [("start", time.perf_counter(), time.process_time())]
def mark(name):
    marks.append((name, time.perf_counter(), time.process_time()))
import skyflock.cli.main
mark("import the CLI (typer, rich)")
from skyflock.config import load_scenario
sc = load_scenario("tiny")
mark("import config, validate the scenario (pydantic)")
from skyflock.sim.run import run
mark("import the simulator (numba, controllers)")
rec = run(sc)
mark("first run: load the cached kernels (numba's context, scipy), simulate")
run(sc)
mark("second run: simulate only")
from skyflock.metrics.summary import RunMetrics
metrics = RunMetrics(sc, rec.times.shape[0])
metrics.add(rec.pos, rec.vel, rec.active, rec.counters)
metrics.summary()
mark("metrics and summary (one compiled pass; first call loads its kernel)")
from skyflock.viz.figure_data import OverviewParts, xy_bounds
series = {k: metrics.column(k) for k in ("phi_corr", "phi_vel", "min_distance", "nn_mean",
                                         "n_active")}
parts = OverviewParts(sc, rec.times.shape[0], series, xy_bounds(rec.pos))
parts.add(rec.pos, rec.vel, rec.active)
data = parts.data()
mark("the figure's data")
from skyflock.record import netcdf
from skyflock.record.variables import final_state, for_file, global_attrs, record_variables
off = final_state(rec.times, rec.final.off_time, rec.final.off_cause)
variables = record_variables(sc, rec.times, rec.counters, rec.active.sum(axis=1), rec.pos,
                             rec.vel, rec.active, *off)
netcdf.write(sys.argv[1] + "/t.nc", for_file(variables), global_attrs(sc, True))
mark("write trajectory.nc (h5netcdf)")
import pickle
with open(sys.argv[1] + "/data.pickle", "wb") as fh:
    from skyflock.viz.drawer import scene
    pickle.dump(data._replace(sc=scene(sc)), fh)
print(json.dumps([(b[0], b[1] - a[1], b[2] - a[2]) for a, b in zip(marks, marks[1:])]))
"""

FIGURE = r"""
import json, pickle, sys, time
t0, c0 = time.perf_counter(), time.process_time()
import matplotlib
from skyflock.viz.overview import draw_overview
from skyflock.viz.style import FONTS
from skyflock.viz.drawer import _namespace
t1, c1 = time.perf_counter(), time.process_time()
with open(sys.argv[1] + "/data.pickle", "rb") as fh:
    data = pickle.load(fh)
with matplotlib.rc_context(FONTS):
    draw_overview.__wrapped__(data._replace(sc=_namespace(data.sc)), sys.argv[1] + "/o.png")
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps([("figure process: import matplotlib and the figure code", t1 - t0, c1 - c0),
                  ("figure process: draw and write overview.png", t2 - t1, c2 - c1)]))
"""


def phases(folder: str) -> list[tuple[str, float, float]]:
    """(phase, wall s, CPU s) in fresh processes: the command's, then the figure's."""
    out = []
    for code in (PHASES, FIGURE):
        text = subprocess.run([sys.executable, "-c", code, folder], check=True,
                              capture_output=True, text=True).stdout  # fmt: skip
        out += [tuple(p) for p in json.loads(text.strip().splitlines()[-1])]
    return out


def whole_command(folder: str) -> tuple[float, float]:
    """Wall s of ``skyflock run tiny``: until its table's last line, and until it exits."""
    cmd = [sys.executable, "-m", "skyflock.cli", "run", "tiny", "--quiet", "--out", folder]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    table = None
    for line in proc.stdout:
        if line.strip().startswith("plot:"):  # the last line of the report
            table = time.perf_counter() - t0
    proc.wait()
    if proc.returncode != 0:
        raise RuntimeError("skyflock run tiny failed")
    return table, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as folder:
        whole_command(folder)  # warm the kernel cache
        runs = [phases(folder) for _ in range(args.repeat)]
        totals = [whole_command(folder) for _ in range(args.repeat)]
    names = [name for name, _, _ in runs[0]]
    wall = {name: min(r[i][1] for r in runs) for i, name in enumerate(names)}
    cpu = {name: min(r[i][2] for r in runs) for i, name in enumerate(names)}
    print(f"load average at the start: {load:.1f}, now: {os.getloadavg()[0]:.1f}")
    print("  wall    CPU  phase (fastest of the repeats)")
    for name in names:
        print(f"{wall[name]:6.2f} {cpu[name]:6.2f}  {name}")
    print(f"{min(t for t, _ in totals):6.2f}         whole `skyflock run tiny --quiet`: table on "
          f"stdout (all: {', '.join(f'{t:.2f}' for t, _ in totals)})")  # fmt: skip
    print(f"{min(t for _, t in totals):6.2f}         whole `skyflock run tiny --quiet`: exit, "
          f"overview.png written (all: {', '.join(f'{t:.2f}' for _, t in totals)})")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"load": load, "phases": runs, "whole_command_s": totals}, fh, indent=1)


if __name__ == "__main__":
    main()
