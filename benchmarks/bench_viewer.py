"""Viewer benchmark: page size, write time and frames per second in headless Chromium.

Three runs: the default preset (100 drones, 601 records), the default preset scaled to
10 000 drones (arena and placement x10, same density) for 99 s (100 records), and to
100 000 drones (x sqrt(1000)) for 20 s (21 records). For each page: its size, the time to
write it from the loaded trajectory (``write_page``: metrics, encoding, compression), the
time until the page is ready in the browser, and the frames drawn per second while playing
(requestAnimationFrame, which headless Chromium runs at up to 60 Hz) with the JavaScript
draw time per frame, in the page's default view and with links (and trails) on. Every
figure is printed with the machine's load average when it was taken; ``--rounds`` repeats
the browser measurements, alternating the cases.

Chromium (Debian's, through Playwright) is launched with ``--enable-unsafe-swiftshader``:
without a GPU its WebGL 2 is SwiftShader, which the page detects (``gl().software``).

Usage:  python benchmarks/bench_viewer.py [--seconds 8] [--rounds 1] [--json PATH]
        [--runs DIR] [--only NAME]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import time
from pathlib import Path

RUNS = {
    "default (100 x 601)": [],
    "10 000 x 100": ["swarm.count=10000", "arena.size=4600", "swarm.extent=2000",
                     "run.duration=99"],
    "100 000 x 21": ["swarm.count=100000", "arena.size=14550", "swarm.extent=6325",
                     "run.duration=20"],
}  # fmt: skip
LINKS = "window.skyflock.state.links = 'range';"
TRAILS = "window.skyflock.state.trail = 10;"
SETTINGS = {
    "default view": "",
    "links on": LINKS,
    "links + 10-record trails": LINKS + TRAILS,
}
SETTINGS_100K = {
    "default view": "",
    "zoomed in x8 (arrows)": "(() => { const p = window.skyflock.runs[0].panels[0]; "
    "p.cam.scale *= 8; window.skyflock.state.dirty = true; })()",
}
CHROMIUM_ARGS = ["--enable-unsafe-swiftshader"]


def load() -> str:
    return "load {:.1f} {:.1f} {:.1f}".format(*os.getloadavg())


def make_pages(folder: Path, only: str | None) -> dict[str, dict]:
    from skyflock.api import simulate
    from skyflock.config import load_scenario
    from skyflock.record import load_trajectory, save_trajectory
    from skyflock.viewer.page import write_page

    out = {}
    for i, (name, sets) in enumerate(RUNS.items()):
        if only and only not in name:
            continue
        nc, page = folder / f"run{i}.nc", folder / f"run{i}.html"
        if not nc.exists():
            t0 = time.perf_counter()
            save_trajectory(simulate(load_scenario("default", sets)), nc)
            print(f"{name}: simulated in {time.perf_counter() - t0:.0f} s", flush=True)
        traj = load_trajectory(nc)
        t0 = time.perf_counter()
        write_page([(traj, name)], page)
        out[name] = {"write_s": time.perf_counter() - t0, "write_load": load(),
                     "page": str(page), "bytes": page.stat().st_size}  # fmt: skip
        print(f"{name}: page {page.stat().st_size / 1e6:.2f} MB written in "
              f"{out[name]['write_s']:.2f} s ({load()})", flush=True)  # fmt: skip
    return out


def measure(pages: dict[str, dict], seconds: float, rounds: int) -> None:
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        for r in range(rounds):
            for name, info in pages.items():
                info.setdefault("fps", {})
                settings = SETTINGS_100K if name.startswith("100 000") else SETTINGS
                for label, setup in settings.items():
                    page = browser.new_page(viewport={"width": 1280, "height": 900})
                    t0 = time.perf_counter()
                    page.goto(Path(info["page"]).as_uri())
                    page.wait_for_function("window.skyflock && window.skyflock.ready",
                                           timeout=300_000)  # fmt: skip
                    info.setdefault("ready_s", []).append(time.perf_counter() - t0)
                    info["gl"] = page.evaluate("window.skyflock.gl(0, 'top')")
                    if setup:
                        page.evaluate(setup)
                    m = page.evaluate(f"window.skyflock.measure({seconds})")
                    m["load"] = load()
                    info["fps"].setdefault(label, []).append(m)
                    drawn = m["drawn"][0][0]
                    links = drawn["links"]
                    print(f"round {r + 1} {name:<20} {label:<26} {m['fps']:5.1f} fps, draw "
                          f"{m['draw_ms_mean']:5.1f} ms (p95 {m['draw_ms_p95']:5.1f}); drones as "
                          f"{drawn['drones']}, links "
                          f"{'-' if not links else ('pixels' if links['pixels'] else 'GL')}; "
                          f"{m['load']}", flush=True)  # fmt: skip
                    page.close()
        pages["chromium"] = {"version": browser.version, "args": CHROMIUM_ARGS}
        browser.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="wall seconds of play per case")
    ap.add_argument("--rounds", type=int, default=1, help="repeat the browser measurements")
    ap.add_argument("--json", type=Path, default=Path("benchmarks/results/viewer.json"))
    ap.add_argument("--runs", type=Path, default=None, help="folder to keep (and reuse) runs")
    ap.add_argument("--only", default=None, help="only the runs whose name contains this")
    args = ap.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = args.runs or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        pages = make_pages(folder, args.only)
        measure(pages, args.seconds, args.rounds)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    record = {"machine": platform.machine(), "python": platform.python_version(),
              "date": time.strftime("%Y-%m-%d %H:%M"), "seconds": args.seconds,
              "runs": pages}  # fmt: skip
    args.json.write_text(json.dumps(record, indent=1))
    print(f"json: {args.json}")


if __name__ == "__main__":
    main()
