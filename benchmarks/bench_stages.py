"""Cost of the optional stages (weather, SINR links, battery, fault estimation) at N = 100.

Warm, in-process medians of three runs of the ``default`` preset (600 s simulated) with each
stage switched on; the first, compiling run of each setting is not counted.

    .venv/bin/python benchmarks/bench_stages.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from skyflock.api import simulate

CASES = {
    "default (disk links, no weather, no battery)": [],
    "weather.preset=windy": ['weather.preset="windy"'],
    "8 m/s mean wind only": ["weather.wind_speed=8"],
    "Dryden gusts only, drag 0": ['weather.turbulence="dryden"', "weather.wind_speed=8",
                                  "vehicle.drag=0"],
    "vehicle.preset=quad_1kg (battery)": ['vehicle.preset="quad_1kg"'],
    "comms.link=sinr": ['comms.link="sinr"'],
    "windy + quad_1kg + sinr": ['weather.preset="windy"', 'vehicle.preset="quad_1kg"',
                                'comms.link="sinr"'],
    "faults.estimator=rls": ['faults.estimator="rls"'],
    "faults.estimator=batch (10 s window)": ['faults.estimator="batch"'],
}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    base = None
    print("| setting | agent-steps/s | slow-down |\n|---|---:|---:|")
    for name, overrides in CASES.items():
        simulate("default", [*overrides, "run.duration=10"], metrics=False)  # compile
        runs = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            traj = simulate("default", overrides, metrics=False)
            runs.append(time.perf_counter() - start)
        steps = traj.sizes["agent"] * round(traj.time.values[-1] / 0.01)
        rate = steps / statistics.median(runs)
        base = base or rate
        print(f"| {name} | {rate / 1e6:.1f} M | {base / rate:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
