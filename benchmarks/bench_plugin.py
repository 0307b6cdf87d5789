"""An outside controller against the built-in one: a copy of ``vasarhelyi`` loaded as a plugin.

The copy is the built-in module's source written to a temporary file, with its parameter
model renamed to ``vasarhelyi_copy``; it is loaded through ``controller.module`` like any
outside controller. Both run the ``default`` preset (scaled to keep its density) with the
same seed; the benchmark checks that the trajectories are identical, then reports the
simulation rate of each (median of repeats, kernels warm). Issue 12's target: the copy
within 5 % of the built-in.

Usage:  python benchmarks/bench_plugin.py [--sizes 100,10000] [--json PATH]
"""

from __future__ import annotations

import argparse
import inspect
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_core import DURATIONS, overrides

REPEATS = {100: 7, 10_000: 3}


def write_copy(folder: Path) -> Path:
    from skyflock.sim.controllers import vasarhelyi

    text = (
        inspect.getsource(vasarhelyi)
        + """

class Params(Vasarhelyi):
    name: Literal["vasarhelyi_copy"] = "vasarhelyi_copy"
"""
    )
    header = "from __future__ import annotations\n"
    text = text.replace(header, header + "\nfrom typing import Literal\n")
    path = folder / "vasarhelyi_copy.py"
    path.write_text(text)
    return path


def rate(sc, repeat: int) -> float:
    from skyflock.api import simulate

    simulate(sc, metrics=False)  # compile or load from the cache
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(sc, metrics=False)
        times.append(time.perf_counter() - t0)
    return sc.swarm.count * sc.steps / statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", default="100,10000")
    ap.add_argument("--json", default="benchmarks/results/plugin.json")
    args = ap.parse_args()
    import numpy as np

    from skyflock import plugins
    from skyflock.api import simulate
    from skyflock.config import load_scenario

    folder = Path(tempfile.gettempdir()) / "skyflock-bench-plugin"  # fixed: numba caches it
    folder.mkdir(exist_ok=True)
    copy = write_copy(folder)
    plugins.allow(str(copy))
    rows = []
    for n in (int(s) for s in args.sizes.split(",")):
        base = overrides(n, DURATIONS[n])
        built = load_scenario("default", base)
        plugin = load_scenario("default", [*base, f"controller.module={str(copy)!r}",
                                           'controller.name="vasarhelyi_copy"'])  # fmt: skip
        a = simulate(built, metrics=False)
        b = simulate(plugin, metrics=False)
        same = bool(np.array_equal(a.pos.values, b.pos.values))
        r_built, r_plugin = rate(built, REPEATS[n]), rate(plugin, REPEATS[n])
        rows.append({"N": n, "built_in_M": r_built / 1e6, "plugin_M": r_plugin / 1e6,
                     "ratio": r_plugin / r_built, "identical": same})  # fmt: skip
        print(f"N={n:>6}  built-in {r_built / 1e6:6.2f} M agent-steps/s  plugin "
              f"{r_plugin / 1e6:6.2f} M  ratio {r_plugin / r_built:.3f}  identical {same}",
              flush=True)  # fmt: skip
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(rows, indent=1))
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
