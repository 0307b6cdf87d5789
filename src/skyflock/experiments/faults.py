"""``faults``: online least-squares estimates of actuator faults (the paper's Eqs. 11-13,
a_r = alpha_f + beta_f a_c) over time, with and without compensation.

A 30-drone ``default`` flock in a 200 m arena; three drones get an additive fault
alpha_f = (1.0, -0.6) m/s^2 and a multiplicative beta_f = 0.5 from t = 20 s. Each drone
estimates its own fault from its commanded and realised accelerations (batch least squares over
a 10 s window, or recursive least squares with forgetting 0.995; docs/model.md section 14).
With compensation on, the drone divides out the estimate before actuating.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import simulate
from skyflock.experiments.base import Result, experiment, figure, save_figure, save_table
from skyflock.viz.style import styled

FAULTY = (0, 1, 2)
TRUTH = {"alpha_x": 1.0, "alpha_y": -0.6, "beta": 0.5}
START = 20.0
BASE = ("swarm.count=30", "swarm.extent=150", "arena.size=200", "noise.outer=0.01",
        f"faults.agents={list(FAULTY)}", "faults.additive=[1.0, -0.6]",
        "faults.multiplicative=0.5", f"faults.start={START}")  # fmt: skip


def series(estimator: str, compensate: bool, duration: float) -> pd.DataFrame:
    """Per record: the median estimate over the faulty drones (NaN while not identifiable),
    their mean deviation from the healthy drones' mean velocity (m/s), and the healthy
    drones' own mean deviation from it (the reference a healthy drone achieves)."""
    traj = simulate("default", [*BASE, f'faults.estimator="{estimator}"',
                                f"faults.compensate={str(compensate).lower()}",
                                f"run.duration={duration}"], metrics=False)  # fmt: skip
    est = traj.fault_estimate.values[:, list(FAULTY)]
    with warnings.catch_warnings():  # all-NaN records: not identifiable yet
        warnings.simplefilter("ignore", RuntimeWarning)
        median = np.nanmedian(est, axis=1)
    vel = traj.vel.values
    healthy = np.setdiff1d(np.arange(vel.shape[1]), FAULTY)
    flock = vel[:, healthy].mean(axis=1)[:, None]
    deviation = np.linalg.norm(vel[:, list(FAULTY)] - flock, axis=-1).mean(axis=1)
    spread = np.linalg.norm(vel[:, healthy] - flock, axis=-1).mean(axis=1)
    frame = pd.DataFrame(median, columns=list(traj.param.values))
    return frame.assign(time_s=traj.time.values, estimator=estimator, compensate=compensate,
                        deviation_m_s=deviation, healthy_spread_m_s=spread)  # fmt: skip


@styled
def plot(data: pd.DataFrame):
    fig, axes = figure(13.0, 8.0, 2, 3)
    for (est, comp), part in data.groupby(["estimator", "compensate"]):
        style = {"color": "C0" if est == "rls" else "C1", "linestyle": "-" if comp else ":"}
        label = f"{est}, {'compensated' if comp else 'not compensated'}"
        for ax, key in zip(axes[0], TRUTH, strict=True):
            ax.plot(part.time_s, part[key], label=label, **style)
        axes[1][0].plot(part.time_s, part.deviation_m_s.rolling(10, min_periods=1).mean(),
                        label=label, **style)  # fmt: skip
    units = {"alpha_x": "α_x (m/s²)", "alpha_y": "α_y (m/s²)", "beta": "β (-)"}
    for ax, (key, value) in zip(axes[0], TRUTH.items(), strict=True):
        ax.axhline(value, color="k", lw=1, ls="--", label="injected")
        ax.axvline(START, color="0.6", lw=1)
        ax.set_ylabel(f"estimated {units[key]}")
        ax.set_xlabel("time (s)")
        ax.set_title(f"{units[key]}: median over the faulty drones")
    axes[0][0].legend(fontsize=8)
    axes[1][0].axvline(START, color="0.6", lw=1)
    axes[1][0].set_xlabel("time (s)")
    axes[1][0].set_ylabel("|v_faulty − mean v_healthy| (m/s)")
    axes[1][0].set_title("faulty drones off the flock's velocity (10-record mean)")
    axes[1][0].legend(fontsize=8)
    errors = error_table(data)
    labels = [f"{e}\n{'comp.' if c else 'no comp.'}" for e, c in
              zip(errors.estimator, errors.compensated, strict=True)]  # fmt: skip
    x = np.arange(len(errors))
    for k, key in enumerate(TRUTH):
        axes[1][1].bar(x + (k - 1) * 0.25, errors[f"|Δ{key}|"], 0.25, label=units[key])
    axes[1][1].set_ylabel("mean |estimate − injected|")
    axes[1][2].bar(x, errors["deviation (m/s)"], 0.5, color="C2", label="faulty drones")
    axes[1][2].axhline(errors["healthy (m/s)"].mean(), color="k", ls="--",
                       label="a healthy drone")  # fmt: skip
    axes[1][2].set_ylabel("velocity deviation (m/s)")
    axes[1][2].set_ylim(0, 1.3 * errors["deviation (m/s)"].max())  # room for the legend
    axes[1][2].legend(fontsize=8, loc="upper right")
    for ax in axes[1][1:]:
        ax.set_xticks(x, labels)
        ax.set_title("last quarter of the run")
    axes[1][1].legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def error_table(data: pd.DataFrame) -> pd.DataFrame:
    """Per run: mean |estimate - truth|, the faulty drones' mean deviation and the healthy
    drones' spread over the last quarter."""
    rows = []
    for (est, comp), part in data.groupby(["estimator", "compensate"]):
        late = part[part.time_s >= 0.75 * part.time_s.max()]
        rows.append({"estimator": est, "compensated": comp,
                     **{f"|Δ{k}|": float(np.nanmean(np.abs(late[k] - v)))
                        for k, v in TRUTH.items()},
                     "deviation (m/s)": float(late.deviation_m_s.mean()),
                     "healthy (m/s)": float(late.healthy_spread_m_s.mean())})  # fmt: skip
    return pd.DataFrame(rows)


@experiment("faults", "Least-squares estimates of actuator faults, with and without compensation")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    duration = 200.0 if quick else 600.0
    result = Result("faults")
    data = pd.concat([series(est, comp, duration) for est in ("batch", "rls")
                      for comp in (False, True)], ignore_index=True)  # fmt: skip
    save_table(result, out, "series", data)
    errors = error_table(data)
    save_table(result, out, "errors", errors)
    save_figure(result, out, plot(data))
    worst = errors[[c for c in errors.columns if c.startswith("|Δ")]].to_numpy().max()
    dev = errors.set_index(["estimator", "compensated"])["deviation (m/s)"]
    result.finding = (
        f"Both estimators recover the injected α_f = (1.0, -0.6) m/s² and β_f = 0.5 within "
        f"{worst:.3f} over the last quarter of the run. Over that quarter the faulty drones "
        f"deviate from the healthy drones' mean velocity by {dev[('batch', False)]:.2f} m/s "
        f"uncompensated, and by {dev[('batch', True)]:.2f} (batch) and "
        f"{dev[('rls', True)]:.2f} m/s (RLS) with compensation; a healthy drone deviates by "
        f"{errors['healthy (m/s)'].mean():.2f} m/s."
    )
    return result
