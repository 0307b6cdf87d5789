"""Side by side (issue 24): whole `skyflock run` commands of this tree against another commit.

Every case is a whole command in a fresh process (start-up, simulation, metrics, writing,
figure), timed from outside. The other commit is checked out into a temporary git worktree
(``--base``, default the previous commit; kept in the temporary folder between runs, so that
its numba cache stays warm) and run with this interpreter and its own numba cache
(``PYTHONPATH`` puts its ``src`` first), so both trees see the same installed packages.
Rounds alternate (base, this tree, base, ... in each round, the order swapped every round)
so that a loaded machine slows both sides alike; the load average is recorded at each round,
and the cores usable before and after the runs (``usable_cores``: ~1 when another session's
jobs hold a core; the threaded dense refresh can only show its gain at ~2).

Cases (the issue's table; the short runs give marginal costs T(long) - T(short), so the
start-up cancels out):

- ``tiny``: warm `skyflock run tiny` (12 drones, 20 s);
- ``default``: warm `skyflock run default` (100 drones, 600 s), and ``default_60s``;
- ``dense``: 1000 drones in the default 460 m arena (``swarm.extent=460``), 60 s and 6 s;
- ``big`` (``--big``): 10^6 drones at the default density, 10 s (minutes per run).

robotsim, the peer of the issue's table, is not on this machine and cannot be fetched: its
times are the issue's fixed reference values (ROBOTSIM) and the ratios against it use them.

    .venv/bin/python benchmarks/bench_side_by_side.py --base 80e5893 --rounds 5 [--big]

prints a Markdown table (medians; ratio = this tree / base) for docs/performance.md and
writes every run to ``--json``. ``--bytecode`` lets the commands use Python's bytecode cache
when the environment sets PYTHONDONTWRITEBYTECODE (this machine's sessions do: each command
then compiles every skyflock module from source, in both of its processes); the table's
header says which.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DENSE = ["swarm.count=1000", "arena.size=460", "swarm.extent=460"]
BIG = ["swarm.count=1000000", "arena.size=46000", "swarm.extent=20000", "run.duration=10"]
CASES = {  # name: (preset, overrides)
    "tiny": ("tiny", []),
    "default": ("default", []),
    "default_60s": ("default", ["run.duration=60"]),
    "dense_60s": ("default", [*DENSE, "run.duration=60"]),
    "dense_6s": ("default", [*DENSE, "run.duration=6"]),
    "big": ("default", BIG),
}
# robotsim -O2 on this machine, from issue 24's table (fixed reference values, not re-run)
ROBOTSIM = {"n100": 4.4, "dense": 27.0, "default": 4.59}
GOALS = {"tiny": 1.0, "n100": 0.1, "dense": 0.02, "default": 0.5, "big": 100.0}


def command(tree: Path, preset: str, overrides: list[str], out: Path,
            bytecode: bool = False) -> dict:  # fmt: skip
    """Run one `skyflock run` of ``tree`` and return its wall time, CPU time and peak RSS;
    ``bytecode``: with Python's bytecode cache (see :func:`environment`)."""
    sets = [x for o in overrides for x in ("--set", o)]
    cmd = [sys.executable, "-m", "skyflock.cli", "run", preset, "--quiet", "--out", str(out),
           *sets]  # fmt: skip
    env = environment(tree, bytecode)
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err_file:
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=err_file, text=True)
        table = None
        for line in proc.stdout:  # the report's last line: the table has been printed
            if line.strip().startswith("plot:"):
                table = time.perf_counter() - t0
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.stdout.close()
        err_file.seek(0)
        err = err_file.read().decode()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed in {tree}:\n{err}")
    shutil.rmtree(out, ignore_errors=True)
    return {"wall_s": wall, "table_s": table, "cpu_s": usage.ru_utime + usage.ru_stime,
            "peak_rss_mib": usage.ru_maxrss / 1024}  # fmt: skip


def environment(tree: Path, bytecode: bool) -> dict[str, str]:
    """The commands' environment: ``tree``'s sources first on the path; with ``bytecode``
    without PYTHONDONTWRITEBYTECODE, so that the warm-up runs write the .pyc files and the
    timed runs read them, as on a user's machine (with it set, every skyflock module is
    compiled from source in each of a command's two processes at every command)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def base_tree(rev: str) -> Path:
    """A detached git worktree of commit ``rev`` (a full hash), kept between runs of this
    script in the temporary folder so that its numba cache (in its own ``src``) stays warm;
    ``--clean`` removes it."""
    path = Path(tempfile.gettempdir()) / "skyflock-side-by-side" / rev
    if not (path / "src").is_dir():
        path.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), rev],
                       check=True, capture_output=True)  # fmt: skip
    return path


def measure(trees: dict[str, Path], cases: list[str], rounds: int, work: Path,
            bytecode: bool = False) -> dict:  # fmt: skip
    """runs[side][case] = list of results, rounds alternated; loads = load average per round."""
    runs = {side: {c: [] for c in cases} for side in trees}
    loads = []
    for side, tree in trees.items():  # warm-up: compile (or load) every case's kernels once
        for case in cases:
            preset, overrides = CASES[case]
            if case == "big":  # the threaded refresh of large swarms, small and short
                overrides = ["swarm.count=2500", "arena.size=2300", "swarm.extent=1000"]
            command(tree, preset, [*overrides, "run.duration=1"], work / "warm", bytecode)
        print(f"warmed {side}", file=sys.stderr, flush=True)
    order = list(trees)
    for r in range(rounds):
        loads.append(os.getloadavg()[0])
        for case in cases:
            for side in order if r % 2 == 0 else order[::-1]:
                preset, overrides = CASES[case]
                runs[side][case].append(command(trees[side], preset, overrides, work / "out",
                                                bytecode))  # fmt: skip
        print(f"round {r + 1}/{rounds} done (load {loads[-1]:.1f})", file=sys.stderr,
              flush=True)  # fmt: skip
    return {"runs": runs, "loads": loads}


def median(rows: list[dict], key: str = "wall_s") -> float:
    return statistics.median(r[key] for r in rows)


def marginal(rows: dict, long: str, short: str, key: str = "wall_s") -> float:
    """Median over rounds of T(long) - T(short) (paired within a round)."""
    return statistics.median(a[key] - b[key] for a, b in zip(rows[long], rows[short], strict=True))


# table rows: (label, long case, short case or None, agent-steps, robotsim s, goal)
ROWS = [
    ("N = 100, 540 simulated s (T(600 s) - T(60 s))", "default", "default_60s", 100 * 54_000,
     ROBOTSIM["n100"], "≤ 0.1 of robotsim"),
    ("N = 1000 in 460 m, 54 s (T(60 s) - T(6 s))", "dense_60s", "dense_6s", 1000 * 5_400,
     ROBOTSIM["dense"], "≤ 0.02 of robotsim"),
    ("whole `skyflock run default`", "default", None, 0, ROBOTSIM["default"],
     "≤ 0.5 of robotsim"),
    ("warm `skyflock run tiny`", "tiny", None, 0, None, "≤ 1.0 s"),
    ("warm `skyflock run tiny`: until its table is printed", "tiny:table_s", None, 0, None, ""),
    ("N = 10⁶, 10 s, whole `skyflock run`", "big", None, 10**9, None, "≤ 100 s, ≤ 2 GiB"),
]  # fmt: skip


def table(result: dict, cases: list[str]) -> str:
    """The Markdown table of the medians (and the CPU times, loads and references)."""
    base, head = result["runs"]["base"], result["runs"]["head"]
    lines = ["| case | base | this tree | this / base | this / robotsim | goal |",
             "|---|---:|---:|---:|---:|---|"]  # fmt: skip
    for label, long, short, steps, ref, goal in ROWS:
        long, _, key = long.partition(":")
        if long not in cases or (short is not None and short not in cases):
            continue
        b, h = ((marginal(side, long, short) if short else median(side[long], key or "wall_s"))
                for side in (base, head))  # fmt: skip
        rate = f" ({steps / h / 1e6:.1f} M agent-steps/s)" if steps else ""
        ratio = f"{h / ref:.3f}" if ref else ""
        lines.append(f"| {label} | {b:.2f} s | {h:.2f} s{rate} | {h / b:.2f} | {ratio} | {goal} |")
    if "big" in cases:
        rss = [median(side["big"], "peak_rss_mib") for side in (base, head)]
        lines.append(f"| peak RSS, N = 10⁶ | {rss[0]:.0f} MiB | {rss[1]:.0f} MiB | "
                     f"{rss[1] / rss[0]:.2f} | | ≤ 2048 MiB |")  # fmt: skip
    cpu = [f"{c} {median(base[c], 'cpu_s'):.2f} / {median(head[c], 'cpu_s'):.2f}" for c in cases]
    loads = ", ".join(f"{x:.1f}" for x in result["loads"])
    lines += [
        "",
        f"CPU s of the commands (user + sys, medians, base / this tree): {'; '.join(cpu)}.",
        f"Load average (1 min) at the start of each round: {loads}.",
        "robotsim is not on this machine: its times are issue 24's reference values "
        f"({ROBOTSIM['n100']} s, {ROBOTSIM['dense']} s, {ROBOTSIM['default']} s).",
    ]
    return "\n".join(lines)


def _spin(_: int) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(3_000_000):
        x += i & 7
    return time.perf_counter() - t0


def usable_cores() -> float:
    """About how many cores this process can use now: the work of two busy processes over
    the time they take, in units of one alone (2.0 on two idle cores; ~1 when another
    session's jobs hold a core, whatever their nice value if they are in another cgroup).
    The threaded refresh of dense swarms can only show its gain when this is ~2."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_spin, range(2)))  # start both workers
        one = min(pool.submit(_spin, 0).result() for _ in range(3))
        t0 = time.perf_counter()
        list(pool.map(_spin, range(2)))
        two = time.perf_counter() - t0
    return round(2 * one / two, 2)


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True,
                          text=True).stdout.strip()  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD~1", help="commit to compare with (git rev)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cases", default="tiny,default,default_60s,dense_60s,dense_6s")
    ap.add_argument("--big", action="store_true", help="also the 10^6-drone case")
    ap.add_argument("--json", default="benchmarks/results/side_by_side.json")
    ap.add_argument("--clean", action="store_true", help="remove the kept base worktree")
    ap.add_argument("--bytecode", action="store_true",
                    help="let the commands write and read .pyc files even if "
                    "PYTHONDONTWRITEBYTECODE is set (as a user's machine does)")  # fmt: skip
    args = ap.parse_args()
    cases = args.cases.split(",") + (["big"] if args.big else [])
    rev = git("rev-parse", args.base)
    head = git("rev-parse", "--short", "HEAD")
    base = base_tree(rev)
    if args.clean:
        git("worktree", "remove", "--force", str(base))
        return
    cores = [usable_cores()]
    with tempfile.TemporaryDirectory(prefix="skyflock-side-") as tmp:
        result = measure({"base": base, "head": ROOT}, cases, args.rounds, Path(tmp),
                         args.bytecode)  # fmt: skip
    rev = rev[:7]
    result["info"] = {"base": rev, "head": head, "machine": platform.machine(),
                      "cpus": os.cpu_count(), "python": platform.python_version(),
                      "date": time.strftime("%Y-%m-%d %H:%M"), "rounds": args.rounds,
                      "usable_cores": [*cores, usable_cores()],
                      "bytecode_cache": args.bytecode or not os.environ.get(
                          "PYTHONDONTWRITEBYTECODE")}  # fmt: skip
    info = result["info"]
    usable = " / ".join(map(str, info["usable_cores"]))
    print(f"base {rev}, this tree {head} (with its uncommitted changes), {args.rounds} rounds, "
          f"{info['date']}, {info['cpus']} cores (usable before / after the runs: {usable}; "
          "two busy processes against one); Python bytecode cache: "
          f"{'used' if info['bytecode_cache'] else 'off (PYTHONDONTWRITEBYTECODE)'}\n")  # fmt: skip
    print(table(result, cases))
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
