"""``centroid``: the paper's centre of gravity (Eq. 6, the least-squares point: the mean)
against the geometric median (the point that minimises the mean distance, which the text
describes), from positions measured with GPS noise and a few gross outliers.

The swarm is the ``default`` preset's initial placement; each drone's reported position is
its true position plus Gaussian noise (sigma per axis), and a fraction of drones report a
position displaced by ``outlier`` metres in a random direction. Error = distance of each
estimate from the same estimator applied to the true positions, averaged over trials (the two
estimands differ: for this placement the true geometric median lies ``estimand_gap_m`` from the
true centroid).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import rng
from skyflock.analysis.centroid import geometric_median
from skyflock.config import load_scenario
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
)
from skyflock.sim.init import placement


def errors(true: np.ndarray, sigma: float, fraction: float, outlier: float, trials: int,
           gen: np.random.Generator) -> tuple[float, float]:  # fmt: skip
    """Mean distance (m) of the centroid and of the geometric median of the reports from the
    same estimator applied to the true positions (each estimator against its own truth)."""
    centre, median = true.mean(axis=0), geometric_median(true)
    err_mean = err_median = 0.0
    for _ in range(trials):
        reports = true + gen.normal(0.0, sigma, true.shape)
        bad = gen.random(len(true)) < fraction
        angle = gen.uniform(0, 2 * np.pi, bad.sum())
        reports[bad, 0] += outlier * np.cos(angle)
        reports[bad, 1] += outlier * np.sin(angle)
        err_mean += np.linalg.norm(reports.mean(axis=0) - centre)
        err_median += np.linalg.norm(geometric_median(reports) - median)
    return err_mean / trials, err_median / trials


@experiment(
    "centroid", "Centroid (Eq. 6) against the geometric median under GPS noise and outliers"
)
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    true = placement(load_scenario("default"))
    gen = rng.stream(6, "centroid")
    trials = 100 if quick else 1000
    rows = []
    for fraction in (0.0, 0.02, 0.05, 0.1, 0.2):
        for sigma in (1.0, 5.0):
            mean_err, median_err = errors(true, sigma, fraction, 500.0, trials, gen)
            rows.append({"outlier_fraction": fraction, "gps_sigma_m": sigma,
                         "centroid_error_m": mean_err, "median_error_m": median_err})  # fmt: skip
    table = pd.DataFrame(rows)
    table["estimand_gap_m"] = np.linalg.norm(geometric_median(true) - true.mean(axis=0))
    result = Result("centroid")
    save_table(result, out, "errors", table)
    fig, ax = figure()
    for sigma, part in table.groupby("gps_sigma_m"):
        ax.plot(part["outlier_fraction"], part["centroid_error_m"], "o-",
                label=f"centroid (Eq. 6), σ = {sigma:g} m")  # fmt: skip
        ax.plot(part["outlier_fraction"], part["median_error_m"], "s--",
                label=f"geometric median, σ = {sigma:g} m")  # fmt: skip
    ax.set_xlabel("fraction of drones reporting a 500 m outlier")
    ax.set_ylabel("error of the centre estimate (m)")
    ax.set_yscale("log")
    ax.set_title(f"{len(true)} drones, {trials} trials per point")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    save_figure(result, out, fig)
    return report(out, quick)


@reporter("centroid")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "centroid", ("errors",))
    table = tables["errors"]
    clean = table[table.outlier_fraction == 0]
    dirty = table[table.outlier_fraction == 0.1]
    c0, m0 = clean.centroid_error_m.iloc[0], clean.median_error_m.iloc[0]
    c1, m1 = dirty.centroid_error_m.iloc[0], dirty.median_error_m.iloc[0]
    result.finding = (
        f"With GPS noise only (σ = 1 m) the centroid errs by {c0:.3f} m and the geometric "
        f"median by {m0:.3f} m ({'centroid' if c0 < m0 else 'median'} better); with 10 % "
        f"outliers at 500 m the centroid errs by {c1:.1f} m and the median by {m1:.1f} m "
        f"({'centroid' if c1 < m1 else 'median'} better). The two estimands themselves differ "
        f"by {table.estimand_gap_m.iloc[0]:.2f} m for this placement."
    )
    return result
