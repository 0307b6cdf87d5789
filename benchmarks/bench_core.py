"""Core benchmark: agent-steps per second and peak memory against swarm size.

Each size runs in its own process (clean peak RSS). The default preset's full model is
used: delay 1 s, refresh 0.2 s, GPS and outer noise, collision counting, recording and
the per-time metrics once per simulated second. The arena and the placement are scaled
with sqrt(N / 100) so that the density stays that of the default preset.

Usage:  python benchmarks/bench_core.py [--sizes 100,1000,10000,100000] [--json PATH]
        python benchmarks/bench_core.py --preset olfati2006 --sizes 100,10000 --no-cli
        python benchmarks/bench_core.py --sizes 1000000 --duration 1 --repeat 1 --no-cli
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

# simulated seconds per size: enough agent-steps for a stable rate, bounded wall time
DURATIONS = {100: 600.0, 1000: 120.0, 10_000: 20.0, 100_000: 5.0}
REPEATS = {100: 5, 1000: 3, 10_000: 1, 100_000: 1}  # the median is reported
PRESET_DURATIONS = {100: 600.0, 1000: 120.0, 10_000: 20.0, 100_000: 5.0}  # other presets


def overrides(n: int, duration: float, preset: str = "default") -> list[str]:
    """Scale the preset's placement (and arena, if any) by sqrt(N / N_preset): same density."""
    from skyflock.config import load_scenario

    base = load_scenario(preset)
    scale = (n / base.swarm.count) ** 0.5
    out = [f"swarm.count={n}", f"swarm.extent={base.swarm.extent * scale}",
           f"run.duration={duration}"]  # fmt: skip
    if base.arena.shape != "none":
        out.append(f"arena.size={base.arena.size * scale}")
    return out


def child(n: int, duration: float, repeat: int, preset: str, extra: list[str]) -> None:
    """Run one size ``repeat`` times (warm cache) and print a JSON line with the median."""
    import resource
    import statistics

    from skyflock.api import simulate
    from skyflock.config import load_scenario
    from skyflock.metrics import add_time_series

    sc = load_scenario(preset, overrides(n, duration, preset) + extra)
    simulate(load_scenario("tiny"))  # load compiled kernels from the cache
    sims, mets, neighbours = [], [], 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        traj = simulate(sc, metrics=False)
        sims.append(time.perf_counter() - t0)
        t1 = time.perf_counter()
        add_time_series(traj)
        mets.append(time.perf_counter() - t1)
        neighbours = float(traj.neighbors_in_range[1:].mean())
    totals = [a + b for a, b in zip(sims, mets, strict=True)]
    agent_steps = n * sc.steps
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MiB on Linux
    print(json.dumps({
        "N": n, "duration_s": duration, "agent_steps": agent_steps, "repeats": repeat,
        "sim_s": statistics.median(sims), "metrics_s": statistics.median(mets),
        "agent_steps_per_s": agent_steps / statistics.median(totals),
        "agent_steps_per_s_all": [agent_steps / t for t in totals],
        "sim_only_agent_steps_per_s": agent_steps / statistics.median(sims),
        "mean_neighbors_in_range": neighbours,
        "peak_rss_mib": peak,
    }))  # fmt: skip


def timed(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def compile_times() -> dict[str, float]:
    """Wall time of `skyflock run default` with an empty and with a warm numba cache."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cmd = [sys.executable, "-m", "skyflock.cli", "run", "default", "--quiet", "--out", out]
        cold = timed(cmd, env)
        warm = timed(cmd, env)
    return {"cli_default_600s_cold_s": cold, "cli_default_600s_warm_s": warm,
            "compile_s_estimate": cold - warm}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,1000,10000,100000")
    ap.add_argument("--json", default="benchmarks/results/core.json")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--duration", type=float, help="simulated seconds (default: per size)")
    ap.add_argument("--repeat", type=int, help="runs per size, median reported (default: per size)")
    ap.add_argument("--preset", default="default", help="scenario to scale (default: default)")
    ap.add_argument("--no-cli", action="store_true", help="skip the cold/warm CLI timings")
    ap.add_argument("--set", action="append", default=[], dest="extra",
                    help="extra override section.key=value (repeatable)")  # fmt: skip
    args = ap.parse_args()
    if args.child:
        child(args.child, args.duration, args.repeat or 1, args.preset, args.extra)
        return
    import numba

    info = {"machine": platform.machine(), "cpus": os.cpu_count(),
            "python": platform.python_version(), "numba": numba.__version__,
            "threads": numba.get_num_threads()}  # fmt: skip
    rows = []
    for n in [int(s) for s in args.sizes.split(",")]:
        dur = DURATIONS.get(n, 10.0) if args.preset == "default" else PRESET_DURATIONS.get(n, 5.0)
        dur = args.duration or dur
        cmd = [sys.executable, __file__, "--child", str(n), "--duration", str(dur),
               "--repeat", str(args.repeat or REPEATS.get(n, 1)), "--preset", args.preset,
               *[f"--set={x}" for x in args.extra]]  # fmt: skip
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        rows.append(json.loads(out.strip().splitlines()[-1]))
        r = rows[-1]
        spread = ", ".join(f"{x / 1e6:.1f}" for x in r["agent_steps_per_s_all"])
        print(f"N={n:>7}  {r['agent_steps_per_s'] / 1e6:6.2f} M agent-steps/s median "
              f"(runs: {spread}; sim only {r['sim_only_agent_steps_per_s'] / 1e6:6.2f} M)  "
              f"neighbours {r['mean_neighbors_in_range']:5.1f}  "
              f"peak {r['peak_rss_mib']:5.0f} MiB  [{dur:g} s simulated]", flush=True)  # fmt: skip
    if not args.no_cli:
        info.update(compile_times())
        print(f"skyflock run default (600 s, N=100): cold {info['cli_default_600s_cold_s']:.1f} s "
              f"(compilation included), warm {info['cli_default_600s_warm_s']:.1f} s")  # fmt: skip
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"info": info, "rows": rows}, indent=2))
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
