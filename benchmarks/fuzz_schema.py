"""Scenarios drawn from the whole schema, a larger budget than tests/test_fuzz_schema.py.

    .venv/bin/python benchmarks/fuzz_schema.py [--examples 500] [--seed 0] [--variants 24]

Each drawn scenario is validated. An invalid one must be refused naming a field of the
schema, by ``validate`` and by ``skyflock run FILE`` (one line, exit code 2). A valid one is
capped (``skyflock.config.strategies.capped``: at most 12 drones, a few refreshes), validated
again and run: finite positions and velocities, and no NaN in its summary where the value is
defined (the rules of ``test_fuzz_schema.undefined``). Every new combination of controller
and optional stages compiles a numba variant (20-30 s cold): at most ``--variants`` new ones
are compiled, and valid scenarios of further variants are counted as not run. Failures do
not stop the search; each is reported with its scenario. Prints a table and writes JSON to
benchmarks/results/fuzz_schema.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, seed, settings

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the checks are the property test's own

from skyflock.config import dump_toml, validate  # noqa: E402
from skyflock.config.strategies import capped, scenarios  # noqa: E402
from skyflock.errors import ConfigError  # noqa: E402
from test_fuzz_schema import check_rejected, check_run, variant  # noqa: E402


def examine(data: dict, tmp: Path, compiled: set, budget: int) -> str:
    """The outcome of one drawn scenario (a failed check raises)."""
    try:
        sc = validate(data)
    except ConfigError as exc:
        check_rejected(data, exc, tmp)
        return "rejected"
    small = validate(capped(sc.model_dump(mode="json")))
    key = variant(small)
    if key not in compiled and len(compiled) >= budget:
        return "valid, variant over budget"
    compiled.add(key)
    return "ran" if check_run(small) is not None else "refused at start"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variants", type=int, default=24, help="new numba variants at most")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks/results/fuzz_schema.json")
    args = ap.parse_args()
    counts: Counter[str] = Counter()
    failures: list[dict] = []
    compiled: set = set()
    start = time.perf_counter()

    @seed(args.seed)
    @settings(max_examples=args.examples, deadline=None, database=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(data=scenarios())
    def search(data):
        counts["tried"] += 1
        with tempfile.TemporaryDirectory() as tmp:
            try:
                outcome = examine(data, Path(tmp), compiled, args.variants)
            except Exception as exc:  # a failure found: keep it, go on searching
                outcome = "FAILED"
                failures.append({"data": data, "error": f"{type(exc).__name__}: {exc}",
                                 "traceback": traceback.format_exc(limit=-4)})  # fmt: skip
        counts[outcome] += 1
        if counts["tried"] % 50 == 0:
            print(f"  {counts['tried']} tried, {time.perf_counter() - start:.0f} s", flush=True)

    search()
    elapsed = time.perf_counter() - start
    valid = counts["ran"] + counts["refused at start"] + counts["valid, variant over budget"]
    print(f"\nscenarios drawn from the schema (seed {args.seed}), {elapsed:.0f} s")
    rows = [("tried", counts["tried"]), ("valid (validate accepts)", valid),
            ("  ran (finite, summary ok)", counts["ran"]),
            ("  refused when the run starts", counts["refused at start"]),
            ("  not run (numba variant over budget)", counts["valid, variant over budget"]),
            ("invalid, refused naming a field (exit 2)", counts["rejected"]),
            ("numba variants run", len(compiled)), ("failures", counts["FAILED"])]  # fmt: skip
    for label, value in rows:
        print(f"  {label:<44} {value:>6}")
    for f in failures:
        print(f"\nFAILURE {f['error']}\n{f['traceback']}")
        try:
            print(dump_toml(validate(f["data"])))
        except ConfigError:
            print(json.dumps(f["data"]))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    record = {"seed": args.seed, "examples": args.examples, "seconds": round(elapsed, 1),
              "counts": dict(counts), "variants": len(compiled),
              "failures": [{k: f[k] for k in ("data", "error")} for f in failures]}  # fmt: skip
    args.json.write_text(json.dumps(record, indent=1, default=str))
    print(f"\njson: {args.json}")


if __name__ == "__main__":
    main()
