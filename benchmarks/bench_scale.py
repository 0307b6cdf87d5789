"""Scale benchmark (issue 13): the whole `skyflock run` at large N, and where its time goes.

Cases (each a `skyflock run` in a subprocess, after a warm-up run that loads the compiled
kernels, threaded refresh included):

- big:     N = 10^6 at the default density (arena.size=46000, swarm.extent=20000), 10 s;
- dense:   1000 drones in the default 460 m arena (swarm.extent=400, the smallest square the
           placement fits them in at 10 m separation), 60 s;
- default: the `default` preset as shipped (100 drones, 600 s), and the same for 1 s, so that
           the CLI's cost per simulated second (start-up taken out) can be set against
           simulate()'s.

For each: wall time of the command, agent-steps/s of the whole command, the child's peak
memory (resource.getrusage(RUSAGE_CHILDREN).ru_maxrss, in a helper process per command so
that no other child counts), and a breakdown timed in this process through the library
functions the runner calls: simulate (``simulate(sc, metrics=False)``), metrics
(``add_time_series`` + ``summary``), writing (``save_trajectory``) and plotting
(``overview``). What the command spends beyond them (imports, kernel loading, writing the
parts as it goes and reading them back) is reported as ``other``. Timings are wall-clock
on a shared machine: the small cases take the fastest of ``--repeat`` runs.

Usage:  python benchmarks/bench_scale.py [--cases big,dense,default] [--big N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WARM_UP = ["swarm.count=2500", "arena.size=2300", "swarm.extent=1000", "run.duration=1"]


def big(n: int, duration: float) -> list[str]:
    """The default preset at N drones and its density (side scaled by sqrt(N / 100))."""
    scale = (n / 100) ** 0.5
    return [f"swarm.count={n}", f"arena.size={460 * scale:.6g}",
            f"swarm.extent={200 * scale:.6g}", f"run.duration={duration:g}"]  # fmt: skip


def cases(args) -> dict[str, list[str]]:
    return {
        "big": big(args.big, args.big_duration),
        "dense": [
            f"swarm.count={args.dense}",
            "swarm.extent=400",
            f"run.duration={args.dense_duration:g}",
        ],
        "default": [],
        "default_1s": ["run.duration=1"],
    }


def cli(overrides: list[str]) -> list[str]:
    sets = [x for o in overrides for x in ("--set", o)]
    return [sys.executable, "-m", "skyflock.cli", "run", "default", "--quiet", *sets]


def measure_child(overrides: list[str]) -> None:
    """(helper process) Run one `skyflock run` and print its wall time and peak RSS."""
    import resource

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run([*cli(overrides), "--out", out], check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # MiB on Linux
    print(json.dumps({"wall_s": wall, "peak_rss_mib": peak}))


def command(overrides: list[str]) -> dict:
    out = subprocess.run([sys.executable, __file__, "--measure", json.dumps(overrides)],
                         check=True, capture_output=True, text=True).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


def breakdown(overrides: list[str]) -> dict[str, float]:
    """Seconds spent in the library functions the runner calls, in this process."""
    from skyflock.api import simulate
    from skyflock.config import load_scenario
    from skyflock.metrics import add_time_series, summary
    from skyflock.record import save_trajectory
    from skyflock.viz.overview import overview

    sc = load_scenario("default", overrides)
    out = {}
    t0 = time.perf_counter()
    traj = simulate(sc, metrics=False)
    out["simulate_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    traj = add_time_series(traj)
    summary(traj)
    out["metrics_s"] = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        save_trajectory(traj, Path(tmp) / "trajectory.nc")
        out["writing_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        overview(traj, Path(tmp) / "overview.png")
        out["plotting_s"] = time.perf_counter() - t0
    out["agent_steps"] = sc.swarm.count * sc.steps
    return out


def fastest(rows: list[dict]) -> dict:
    """Per key, the smallest value over repeated runs (the least disturbed)."""
    return {k: min(r[k] for r in rows) for k in rows[0]}


def run_case(name: str, overrides: list[str], repeat: int) -> dict:
    cmds = fastest([command(overrides) for _ in range(repeat)])
    parts = fastest([breakdown(overrides) for _ in range(repeat)])
    row = {"case": name, "overrides": overrides, "repeats": repeat, **cmds, **parts}
    inside = sum(parts[k] for k in ("simulate_s", "metrics_s", "writing_s", "plotting_s"))
    row["other_s"] = cmds["wall_s"] - inside
    row["cli_agent_steps_per_s"] = parts["agent_steps"] / cmds["wall_s"]
    row["simulate_agent_steps_per_s"] = parts["agent_steps"] / parts["simulate_s"]
    return row


def show(r: dict) -> None:
    print(f"{r['case']:>10}: skyflock run {r['wall_s']:7.1f} s "
          f"{r['cli_agent_steps_per_s'] / 1e6:5.2f} M agent-steps/s, peak {r['peak_rss_mib']:6.0f}"
          f" MiB | simulate {r['simulate_s']:7.1f} s ({r['simulate_agent_steps_per_s'] / 1e6:5.2f}"
          f" M/s), metrics {r['metrics_s']:5.2f} s, writing {r['writing_s']:5.2f} s, plotting "
          f"{r['plotting_s']:5.2f} s, other {r['other_s']:5.1f} s", flush=True)  # fmt: skip


def per_second(rows: dict[str, dict], duration: float) -> dict[str, float]:
    """The CLI's and simulate()'s cost per simulated second of the default run, start-up
    (the 1 s run) taken out: (T(600 s) - T(1 s)) / 599 s."""
    span = duration - 1.0
    long, short = rows["default"], rows["default_1s"]
    cli_s = (long["wall_s"] - short["wall_s"]) / span
    sim_s = (long["simulate_s"] - short["simulate_s"]) / span
    return {"cli_s_per_simulated_s": cli_s, "simulate_s_per_simulated_s": sim_s,
            "cli_over_simulate": cli_s / sim_s}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="big,dense,default")
    ap.add_argument("--big", type=int, default=1_000_000, help="drones of the big case")
    ap.add_argument("--big-duration", type=float, default=10.0)
    ap.add_argument("--dense", type=int, default=1000, help="drones in the 460 m arena")
    ap.add_argument("--dense-duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3, help="runs of the small cases (fastest)")
    ap.add_argument("--json", default="benchmarks/results/scale.json")
    ap.add_argument("--measure", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        measure_child(json.loads(args.measure))
        return
    import numba

    from skyflock.config import load_scenario

    info = {"machine": platform.machine(), "cpus": os.cpu_count(),
            "python": platform.python_version(), "numba": numba.__version__,
            "load_average": os.getloadavg()}  # fmt: skip
    command(WARM_UP)  # compiled kernels into the cache (threaded refresh included)
    wanted = args.cases.split(",")
    if "default" in wanted:
        wanted.append("default_1s")
    rows = {}
    for name, overrides in cases(args).items():
        if name in wanted:
            rows[name] = run_case(name, overrides, 1 if name == "big" else args.repeat)
            show(rows[name])
    result = {"info": info, "rows": list(rows.values())}
    if "default" in rows:
        result["per_simulated_second"] = per_second(rows, load_scenario("default").run.duration)
        p = result["per_simulated_second"]
        print(f"default run, per simulated second: skyflock run {p['cli_s_per_simulated_s']:.4f}"
              f" s, simulate() {p['simulate_s_per_simulated_s']:.4f} s: "
              f"{p['cli_over_simulate']:.2f} x")  # fmt: skip
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2))
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
