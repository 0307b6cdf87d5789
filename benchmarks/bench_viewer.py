"""Viewer benchmark: page size and frames per second in headless Chromium (issue 14).

Two runs: the default preset (100 drones, 601 records) and the default preset scaled to
10 000 drones (arena and placement x10, same density) for 99 s (100 records). For each page:
its size, the time to write it, the time until the page is ready in the browser, and the
frames drawn per second while playing (requestAnimationFrame, which headless Chromium runs at
up to 60 Hz) with the JavaScript draw time per frame, in the page's default settings and with
links and trails switched on.

Usage:  python benchmarks/bench_viewer.py [--seconds 8] [--json PATH] [--runs DIR]
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import time
from pathlib import Path

RUNS = {
    "default (100 x 601)": [],
    "10 000 x 100": [
        "swarm.count=10000",
        "arena.size=4600",
        "swarm.extent=2000",
        "run.duration=99",
    ],
}
SETTINGS = {
    "default view": "",
    "links on": "document.getElementById('links').click();",
    "links + 10-record trails": "document.getElementById('links').click(); "
    "const t = document.getElementById('trail'); t.value = 10; "
    "t.dispatchEvent(new Event('input'));",
}


def make_pages(folder: Path) -> dict[str, dict]:
    from skyflock.api import simulate
    from skyflock.config import load_scenario
    from skyflock.viewer.page import write_page

    out = {}
    for i, (name, sets) in enumerate(RUNS.items()):
        page = folder / f"run{i}.html"
        if not page.exists():
            traj = simulate(load_scenario("default", sets))
            t0 = time.perf_counter()
            write_page([(traj, name)], page)
            out[name] = {"write_s": time.perf_counter() - t0}
        else:
            out[name] = {"write_s": float("nan")}
        out[name] |= {"page": str(page), "bytes": page.stat().st_size}
    return out


def measure(pages: dict[str, dict], seconds: float) -> None:
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium)
        for info in pages.values():
            info["fps"] = {}
            for label, setup in SETTINGS.items():
                page = browser.new_page(viewport={"width": 1280, "height": 900})
                t0 = time.perf_counter()
                page.goto(Path(info["page"]).as_uri())
                page.wait_for_function("window.skyflock && window.skyflock.ready",
                                       timeout=300_000)  # fmt: skip
                info.setdefault("ready_s", time.perf_counter() - t0)
                if setup:
                    page.evaluate(setup)
                info["fps"][label] = page.evaluate(f"window.skyflock.measure({seconds})")
                page.close()
        info["chromium"] = browser.version
        browser.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="wall seconds of play per case")
    ap.add_argument("--json", type=Path, default=Path("benchmarks/results/viewer.json"))
    ap.add_argument("--runs", type=Path, default=None, help="folder to keep (and reuse) pages")
    args = ap.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = args.runs or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        pages = make_pages(folder)
        measure(pages, args.seconds)
    print(f"{'run':<22} {'page MB':>8} {'ready s':>8}  {'setting':<26} {'fps':>6} "
          f"{'draw ms':>8} {'p95 ms':>7}")  # fmt: skip
    for name, info in pages.items():
        for label, m in info["fps"].items():
            print(f"{name:<22} {info['bytes'] / 1e6:8.2f} {info['ready_s']:8.2f}  {label:<26} "
                  f"{m['fps']:6.1f} {m['draw_ms_mean']:8.1f} {m['draw_ms_p95']:7.1f}")  # fmt: skip
    args.json.parent.mkdir(parents=True, exist_ok=True)
    record = {"machine": platform.machine(), "python": platform.python_version(),
              "date": time.strftime("%Y-%m-%d"), "seconds": args.seconds,
              "runs": pages}  # fmt: skip
    args.json.write_text(json.dumps(record, indent=1))
    print(f"json: {args.json}")


if __name__ == "__main__":
    main()
