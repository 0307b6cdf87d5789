"""``poisson``: neighbours within range against the paper's Poisson model (Eq. 1) and the
exact expectation with borders, for uniform placement and for random waypoint motion (the
closed forms and the counts are in ``skyflock.analysis.poisson``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis.poisson import (
    RANGE,
    SIDE,
    pair_probability,
    uniform_counts,
    waypoint_counts,
)
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
)


@experiment("poisson", "Neighbours in range: Poisson model (Eq. 1), exact with borders, RWP")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    from scipy.stats import poisson as poisson_law

    n, samples = (200, 40) if quick else (200, 400)
    result = Result("poisson")
    uniform, moving = uniform_counts(n, samples, 1), waypoint_counts(n, samples, 2)
    lam = (n - 1) / SIDE**2 * math.pi * RANGE**2
    exact = (n - 1) * pair_probability(RANGE, SIDE)
    k = np.arange(0, max(uniform.max(), moving.max()) + 1)
    table = pd.DataFrame({
        "k": k,
        "uniform": np.bincount(uniform, minlength=k.size) / uniform.size,
        "random_waypoint": np.bincount(moving, minlength=k.size) / moving.size,
        "poisson_eq1": poisson_law.pmf(k, lam),
        "poisson_exact_mean": poisson_law.pmf(k, exact),
    })  # fmt: skip
    save_table(result, out, "distribution", table)
    means = pd.DataFrame({"quantity": ["Eq. 1 mean rho pi r^2", "exact mean with borders",
                                       "measured, uniform", "measured, random waypoint"],
                          "value": [lam, exact, uniform.mean(), moving.mean()]})  # fmt: skip
    save_table(result, out, "means", means)
    fig, ax = figure()
    ax.bar(k - 0.2, table["uniform"], 0.4, label="measured, uniform placement")
    ax.bar(k + 0.2, table["random_waypoint"], 0.4, label="measured, random waypoint")
    ax.plot(k, table["poisson_eq1"], "k-", label=f"Poisson, Eq. 1 (mean {lam:.2f})")
    ax.plot(k, table["poisson_exact_mean"], "r--", label=f"Poisson, exact mean {exact:.2f}")
    ax.set_xlabel(f"neighbours within {RANGE:.0f} m")
    ax.set_ylabel("probability")
    ax.set_title(f"{n} drones in a {SIDE:.0f} m square")
    ax.legend()
    save_figure(result, out, fig)
    return report(out, quick)


@reporter("poisson")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "poisson", ("distribution", "means"))
    v = tables["means"].set_index("quantity")["value"]
    result.finding = (
        f"Eq. 1 predicts a mean of {v['Eq. 1 mean rho pi r^2']:.2f} neighbours; the border lowers "
        f"the exact mean to {v['exact mean with borders']:.2f}, and uniform placement measures "
        f"{v['measured, uniform']:.2f}. Random waypoint motion is not uniform (denser in "
        f"the centre): {v['measured, random waypoint']:.2f}."
    )
    return result
