"""``vicsek_transition``: order parameter against noise at density 4 (Vicsek et al. 1995,
Fig. 2a), in the classic mode of the ``vicsek1995`` preset, run as a sweep."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
    sweep_table,
)
from skyflock.sweep import Sweep
from skyflock.sweep.spec import Axis

FULL = {"counts": (40, 100, 400, 4000), "etas": tuple(0.25 * k for k in range(1, 21)),
        "steps": 4000, "replicates": 3,
        # N = 4000 costs a minute per run on 2 cores: every other eta, 2 replicates
        "coarse": {4000: (tuple(0.5 * k for k in range(1, 11)), 2)}}  # fmt: skip
QUICK = {"counts": (40, 100, 400), "etas": (0.5, 1.5, 2.5, 3.5, 4.5), "steps": 1000,
         "replicates": 1}  # fmt: skip


def sweeps(settings: dict) -> list[Sweep]:
    """One sweep per swarm size: the box side keeps the density at 4."""
    out = []
    for n in settings["counts"]:
        etas, reps = settings.get("coarse", {}).get(n, (settings["etas"], settings["replicates"]))
        side = math.sqrt(n / 4.0)
        fixed = (f"swarm.count={n}", f"swarm.extent={side}", f"arena.size={side}",
                 f"run.duration={settings['steps']}", "run.record_interval=10")  # fmt: skip
        out.append(Sweep("vicsek1995", fixed, (Axis("controller.eta", "grid", etas),), reps,
                         seed=1995))  # fmt: skip
    return out


@experiment("vicsek_transition", "Vicsek order v_a against noise eta at density 4, N = 40..4000")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    settings = QUICK if quick else FULL
    result = Result("vicsek_transition")
    tables = []
    for n, sweep in zip(settings["counts"], sweeps(settings), strict=True):
        rows = sweep_table(out, f"vicsek_{n}", sweep, quick, workers, scheduler)
        rows["N"] = n
        tables.append(rows[["N", "controller.eta", "replicate", "v_a"]])
    data = pd.concat(tables, ignore_index=True).rename(columns={"controller.eta": "eta"})
    means = data.groupby(["N", "eta"], as_index=False)["v_a"].agg(
        v_a="mean",
        sem=lambda v: v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else 0.0,
        replicates="count",
    )
    save_table(result, out, "order", means)
    fig, ax = figure()
    for n, part in means.groupby("N"):
        ax.errorbar(part["eta"], part["v_a"], yerr=part["sem"], fmt="o-", capsize=2,
                    label=f"N = {n}")  # fmt: skip
    ax.set_xlabel("noise width η (rad)")
    ax.set_ylabel("order parameter $v_a$ (last third of the run)")
    ax.set_title(
        "Vicsek model, density 4 (classic mode); bars: standard error over replicates", fontsize=10
    )
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(result, out, fig)
    return report(out, quick)


@reporter("vicsek_transition")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "vicsek_transition", ("order",))
    means = tables["order"]
    low, high = means.groupby("N")["v_a"].max().min(), means.groupby("N")["v_a"].min().max()
    rises = {n: rise(part) for n, part in means.groupby("N")}
    real = [n for n, (size, noise) in rises.items() if size > 0 and size > 2 * noise]
    within = [n for n, (size, noise) in rises.items() if 0 < size <= 2 * noise]
    trend = ("falls monotonically with the noise for every N" if not real else
             f"does not fall monotonically for N = {', '.join(map(str, real))}")  # fmt: skip
    if within:
        trend += (f" (rises of at most {max(rises[n][0] for n in within):.3f} for N = "
                  f"{', '.join(map(str, within))} lie within two standard errors of the "
                  "replicates)")  # fmt: skip
    sizes = "; ".join(f"N = {n}: {part.replicates.min()}"
                      f"{'' if part.replicates.nunique() == 1 else f'-{part.replicates.max()}'} "
                      f"replicates at {len(part)} values of η from {part.eta.min():g} to "
                      f"{part.eta.max():g} rad" for n, part in means.groupby("N"))  # fmt: skip
    result.finding = (
        f"v_a {trend}, from at least {low:.2f} at the lowest η to at most "
        f"{high:.2f} at the highest (compare Vicsek et al. 1995, Fig. 2a). Sizes: {sizes} "
        "(the largest swarm costs a minute per run, hence its coarser grid)."
    )
    return result


def rise(part: pd.DataFrame) -> tuple[float, float]:
    """Largest rise of v_a between neighbouring etas, and the standard error of that
    difference (0 when v_a never rises)."""
    part = part.sort_values("eta")
    steps = part["v_a"].diff().to_numpy()[1:]
    noise = (part["sem"].to_numpy()[1:] ** 2 + part["sem"].to_numpy()[:-1] ** 2) ** 0.5
    if len(steps) == 0 or steps.max() <= 0:
        return 0.0, 0.0
    k = int(steps.argmax())
    return float(steps[k]), float(noise[k])
