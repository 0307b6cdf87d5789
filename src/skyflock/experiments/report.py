"""``skyflock experiment run all``: every experiment, and docs/results.md from their outputs;
``skyflock experiment report DIR``: the page again from the CSV tables in DIR alone."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from skyflock.experiments.framework import REGISTRY, Result

# the paper's table and figures first, then the theory checks
ORDER = ("table1", "fig2", "fig3", "fig4", "weights", "faults", "delay_margin", "friction_margin",
         "lyapunov", "poisson", "centroid", "vicsek_transition")  # fmt: skip


def ordered() -> list[str]:
    """Registered experiment names, in ORDER and then any others."""
    return [n for n in ORDER if n in REGISTRY] + [n for n in REGISTRY if n not in ORDER]


def run_all(out: Path, quick: bool, workers=None, scheduler=None,
            results_md: Path | None = None) -> list[Result]:  # fmt: skip
    """Run every registered experiment into ``out`` and write the results page
    (``out``/results.md unless ``results_md`` is given) from their tables."""
    out.mkdir(parents=True, exist_ok=True)
    for name in ordered():
        REGISTRY[name].run(out, quick=quick, workers=workers, scheduler=scheduler)
    return report_all(out, quick, results_md)


def report_all(out: Path, quick: bool, results_md: Path | None = None) -> list[Result]:
    """Every experiment's finding from the CSV tables in ``out`` (no simulation), written as
    the results page (``out``/results.md unless ``results_md`` is given)."""
    results = [REGISTRY[name].report(out, quick) for name in ordered()]
    write_results(results, results_md or Path(out) / "results.md", quick)
    return results


def write_results(results: list[Result], path: Path, quick: bool) -> Path:
    """Write ``page(results, path, quick)`` to ``path``."""
    path.write_text(page(results, path, quick))
    return path


def page(results: list[Result], path: Path, quick: bool) -> str:
    """A Markdown page: per experiment the command, the figure, the data and the finding
    (links relative to where the page will be, ``path``)."""
    flag = " --quick" if quick else ""
    intro = (
        f"Made by `skyflock experiment run all{flag}`, or by `skyflock experiment report "
        f"DIR{flag}` from the CSV tables in DIR alone (no simulation; for docs/results this "
        "is tested to give the page byte for byte); every figure comes from the runs listed "
        "with it. Regenerate one experiment with the command under its title; the line under "
        "its data says which command, commit and dates made the tables shown."
    )
    lines = ["# Results", "", intro, ""]
    for r in results:
        exp = REGISTRY[r.name]
        lines += [f"## {r.name}", "", exp.description + ".", "",
                  f"`skyflock experiment run {r.name}{flag}`", ""]  # fmt: skip
        pngs = [f for f in r.figures if f.suffix == ".png"]
        lines += [f"![{r.name}]({os.path.relpath(f, path.parent)})" for f in pngs]
        lines += [""] if pngs else []
        data = ", ".join(f"[{k}]({os.path.relpath(p, path.parent)})" for k, p in r.data.items())
        lines += [f"Data: {data}.", "", made(r), ""]
        for p in r.data.values():
            table = pd.read_csv(p, nrows=INLINE_ROWS + 1)  # enough to tell a small table
            if len(table) <= INLINE_ROWS and table.shape[1] <= INLINE_COLUMNS:
                lines += [markdown_table(table), ""]
        lines += [r.finding, ""]
    return "\n".join(lines)


def made(result: Result) -> str:
    """The sentence on what made the tables (``Result.made``)."""
    if result.made is None:
        return "Tables made before this metadata existed (their history is in git)."
    return result.made.sentence()


INLINE_ROWS, INLINE_COLUMNS = 12, 8  # data tables this small are also shown on the page


def markdown_table(table: pd.DataFrame, digits: int = 4) -> str:
    """A Markdown table; floats to ``digits`` significant digits, ``|`` escaped."""

    def cell(value) -> str:
        text = f"{value:.{digits}g}" if isinstance(value, float) else str(value)
        return text.replace("|", "\\|")

    rows = [[cell(c) for c in table.columns], ["---"] * table.shape[1]]
    rows += [[cell(v) for v in row] for row in table.itertuples(index=False)]
    return "\n".join("| " + " | ".join(row) + " |" for row in rows)
