"""Side by side, the simulation alone (issue 24's kernel half): ``sim.run.run`` of this tree
against another commit, CPU seconds of the simulating thread.

Each run is a fresh process that loads the case's kernels with a 1 s run first, then times
``sim.run.run`` of the case (no metrics, no files): the thread CPU of the main thread (the
time loop; the outer-noise draws run on a prefetch thread and are in the process CPU only),
the process CPU and the wall time. The base tree is ``bench_side_by_side.base_tree`` (a
git worktree kept in the temporary folder, warm numba cache). Rounds alternate base / this
tree (order swapped every round) and the load average is recorded beside every run. On a
virtual machine shared with other jobs, CPU time also counts the time the host takes the
core away, so read the minimum and the median of several rounds, not one run.

    .venv/bin/python benchmarks/bench_sim_side_by_side.py --base e28dba6 --rounds 5

Cases: ``n100`` (``default``, 600 s and 60 s: their difference is the 540 s marginal of
issue 24's table) and ``dense`` (1000 drones in the 460 m arena, 60 s and 6 s). One thread
(``--threads``) unless asked: the refresh threading is measured by whole commands.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from bench_side_by_side import DENSE, ROOT, base_tree, git

CASES = {  # name: overrides of the default preset
    "n100_600s": ["run.duration=600"],
    "n100_60s": ["run.duration=60"],
    "dense_60s": [*DENSE, "run.duration=60"],
    "dense_6s": [*DENSE, "run.duration=6"],
}
CHILD = """
import json, sys, time
from skyflock.config import load_scenario
from skyflock.sim import run as runs
sets, threads = json.loads(sys.argv[1]), int(sys.argv[2])
warm = [s for s in sets if not s.startswith("run.duration")] + ["run.duration=1"]
runs.run(load_scenario("default", warm), threads=threads)
sc = load_scenario("default", sets)
c0, w0, t0 = time.process_time(), time.perf_counter(), time.thread_time()
rec = runs.run(sc, threads=threads)
print(json.dumps({"thread_s": time.thread_time() - t0, "process_s": time.process_time() - c0,
                  "wall_s": time.perf_counter() - w0, "pos_sum": float(abs(rec.pos).sum())}))
"""


def run_case(tree: Path, case: str, threads: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(CASES[case]), str(threads)],
                         env=env, check=True, capture_output=True, text=True)  # fmt: skip
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "load": os.getloadavg()[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD~1")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args()
    trees = {"base": base_tree(git("rev-parse", args.base)), "this": ROOT}
    cases = args.cases.split(",")
    runs = {side: {c: [] for c in cases} for side in trees}
    for r in range(args.rounds):
        for case in cases:
            for side in list(trees) if r % 2 == 0 else list(trees)[::-1]:
                runs[side][case].append(run_case(trees[side], case, args.threads))
                print(side, case, runs[side][case][-1], file=sys.stderr, flush=True)
    print("| case | base thread CPU s (min, median) | this tree | this / base (medians) "
          "| same numbers |\n|---|---:|---:|---:|---|")  # fmt: skip
    for case in cases:
        b, t = ([x["thread_s"] for x in runs[side][case]] for side in trees)
        same = len({x["pos_sum"] for side in runs.values() for x in side[case]}) == 1
        print(f"| {case} | {min(b):.3f}, {statistics.median(b):.3f} | {min(t):.3f}, "
              f"{statistics.median(t):.3f} | {statistics.median(t) / statistics.median(b):.2f} "
              f"| {'yes' if same else 'NO'} |")  # fmt: skip
    loads = [x["load"] for side in runs.values() for rows in side.values() for x in rows]
    print(f"\nload average during the runs: {min(loads):.1f}-{max(loads):.1f}")


if __name__ == "__main__":
    main()
