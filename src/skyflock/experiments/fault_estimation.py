"""``faults``: online least-squares estimates of actuator faults (the paper's Eqs. 11-13,
a_r = alpha_f + beta_f a_c) over time, with and without compensation.

A 30-drone ``default`` flock in a 200 m arena; three drones get an additive fault
alpha_f = (1.0, -0.6) m/s^2 and a multiplicative beta_f = 0.5 from t = 20 s. Each drone
estimates its own fault from its commanded and realised accelerations (batch least squares over
a 10 s window, or recursive least squares with forgetting 0.995; docs/model.md section 14).
With compensation on, the drone divides out the estimate before actuating.

Noise: outer noise 0.01 m^2/s^3 (a twentieth of the preset's 0.2), the preset's GPS error
sigma_gps = 0.005 m^2/s^2 and its 1 s delay; the tables state them as the runs used them. Each
run's faulty drones are compared with the healthy drones of the same run (same flock, same
noise draws up to the fault's effect), over 5 seeds (2 in the quick form).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import simulate
from skyflock.analysis.stats import mean_interval
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
)
from skyflock.metrics import summary
from skyflock.record import scenario_of
from skyflock.sim.sensing import stationary_covariance
from skyflock.viz.style import styled

FAULTY = (0, 1, 2)
TRUTH = {"alpha_x": 1.0, "alpha_y": -0.6, "beta": 0.5}
START = 20.0
BASE = ("swarm.count=30", "swarm.extent=150", "arena.size=200", "noise.outer=0.01",
        f"faults.agents={list(FAULTY)}", "faults.additive=[1.0, -0.6]",
        "faults.multiplicative=0.5", f"faults.start={START}")  # fmt: skip


def series(estimator: str, compensate: bool, duration: float, seed: int = 0) -> pd.DataFrame:
    """Per record: the median estimate over the faulty drones (NaN while not identifiable),
    their mean deviation from the healthy drones' mean velocity (m/s), and the healthy
    drones' own mean deviation from it (the reference a healthy drone achieves in the same
    run). Constant per run: the noise levels the run used (outer noise in m^2/s^3, GPS
    sigma_gps in m^2/s^2 and the stationary GPS position spread in m), its delay (s), its
    collision events and its mean cluster count over the last third."""
    traj = simulate("default", [*BASE, f'faults.estimator="{estimator}"',
                                f"faults.compensate={str(compensate).lower()}",
                                f"run.duration={duration}", f"run.seed={seed}"],
                    metrics=False)  # fmt: skip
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
    sc, run = scenario_of(traj), summary(traj)
    gps = stationary_covariance(sc.sensing.refresh_period, sc.sensing.gps_damping,
                                sc.sensing.gps_spring, sc.sensing.gps_noise)  # fmt: skip
    return frame.assign(time_s=traj.time.values, estimator=estimator, compensate=compensate,
                        seed=seed,
                        deviation_m_s=deviation, healthy_spread_m_s=spread,
                        outer_noise_m2_s3=sc.noise.outer, gps_noise_m2_s2=sc.sensing.gps_noise,
                        gps_position_sd_m=float(np.sqrt(gps[0, 0])), delay_s=sc.comms.delay,
                        collision_events=run["collision_events_total"],
                        clusters=run["n_clusters"])  # fmt: skip


@styled
def plot(data: pd.DataFrame):
    """Estimates and deviations over time (the first seed), and per variant the last-quarter
    errors and deviations (means over the seeds, bars: 95 % intervals)."""
    if "seed" not in data:
        data = data.assign(seed=0)
    fig, axes = figure(13.0, 8.0, 2, 3)
    first = data[data.seed == data.seed.min()]
    for (est, comp), part in first.groupby(["estimator", "compensate"]):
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
    per_seed = error_table(data)
    groups = per_seed.groupby(["estimator", "compensated"], sort=True)
    errors = groups.mean(numeric_only=True).reset_index()
    half = groups.agg(_half_width).reset_index()
    labels = [f"{e}\n{'comp.' if c else 'no comp.'}" for e, c in
              zip(errors.estimator, errors.compensated, strict=True)]  # fmt: skip
    x = np.arange(len(errors))
    for k, key in enumerate(TRUTH):
        axes[1][1].bar(x + (k - 1) * 0.25, errors[f"|Δ{key}|"], 0.25, label=units[key],
                       yerr=half[f"|Δ{key}|"], capsize=2)  # fmt: skip
    axes[1][1].set_ylabel("mean |estimate − injected|")
    axes[1][2].bar(x - 0.2, errors["deviation (m/s)"], 0.4, color="C2", label="faulty drones",
                   yerr=half["deviation (m/s)"], capsize=2)  # fmt: skip
    axes[1][2].bar(x + 0.2, errors["healthy (m/s)"], 0.4, color="0.6",
                   label="healthy drones, same run", yerr=half["healthy (m/s)"],
                   capsize=2)  # fmt: skip
    axes[1][2].set_ylabel("velocity deviation (m/s)")
    axes[1][2].set_ylim(0, 1.4 * errors["deviation (m/s)"].max())  # room for the legend
    axes[1][2].legend(fontsize=8, loc="upper right")
    seeds = per_seed.seed.nunique()
    for ax in axes[1][1:]:
        ax.set_xticks(x, labels)
        ax.set_title(f"last quarter of the run ({seeds} seed{'s' if seeds > 1 else ''})")
    axes[1][1].legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    first = per_seed.iloc[0]
    noise = (f"outer noise {first['outer noise (m²/s³)']:g} m²/s³, GPS σ_gps "
             f"{first['GPS σ (m²/s²)']:g} m²/s², delay {first['delay (s)']:g} s")  # fmt: skip
    fig.suptitle(f"30 drones, {len(FAULTY)} faulty; {noise}")
    fig.tight_layout()
    return fig


RUN_COLUMNS = {"outer_noise_m2_s3": "outer noise (m²/s³)", "gps_noise_m2_s2": "GPS σ (m²/s²)",
               "gps_position_sd_m": "GPS sd (m)", "delay_s": "delay (s)",
               "collision_events": "collisions",
               "clusters": "clusters"}  # fmt: skip


def _half_width(values: pd.Series) -> float:
    """Half the 95 % t interval of the mean (0 for a single value)."""
    est = mean_interval(values.to_numpy(float))
    return float(est.hi - est.value) if np.isfinite(est.hi) else 0.0


def error_table(data: pd.DataFrame) -> pd.DataFrame:
    """Per run (estimator, compensation, seed): mean |estimate - truth|, the faulty drones'
    mean deviation and the healthy drones' spread in the same run over the last quarter, their
    ratio, and the run's noise levels, collisions and clusters (``RUN_COLUMNS``)."""
    if "seed" not in data:
        data = data.assign(seed=0)
    rows = []
    for (est, comp, seed), part in data.groupby(["estimator", "compensate", "seed"]):
        late = part[part.time_s >= 0.75 * part.time_s.max()]
        faulty, healthy = float(late.deviation_m_s.mean()), float(late.healthy_spread_m_s.mean())
        rows.append({"estimator": est, "compensated": comp, "seed": seed,
                     **{f"|Δ{k}|": float(np.nanmean(np.abs(late[k] - v)))
                        for k, v in TRUTH.items()},
                     "deviation (m/s)": faulty, "healthy (m/s)": healthy,
                     "faulty / healthy": faulty / healthy,
                     **{name: part[key].iloc[0] for key, name in RUN_COLUMNS.items()}})  # fmt: skip
    return pd.DataFrame(rows)


SEEDS = {"full": (0, 1, 2, 3, 4), "quick": (0, 1)}


@experiment("faults", "Least-squares estimates of actuator faults, with and without compensation")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    duration = 200.0 if quick else 600.0
    result = Result("faults")
    data = pd.concat([series(est, comp, duration, seed) for seed in
                      SEEDS["quick" if quick else "full"] for est in ("batch", "rls")
                      for comp in (False, True)], ignore_index=True)  # fmt: skip
    save_table(result, out, "series", data)
    save_table(result, out, "errors", error_table(data))
    save_figure(result, out, plot(data))
    return report(out, quick)


@reporter("faults")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "faults", ("series", "errors"))
    result.finding = finding(tables["errors"])
    return result


def finding(errors: pd.DataFrame) -> str:
    """The sentence for docs/results.md, from every column of the error table: per variant
    over the seeds, the faulty drones' deviation against the healthy drones' of the same runs
    as a paired difference with its 95 % interval."""
    worst = errors[[c for c in errors.columns if c.startswith("|Δ")]].to_numpy().max()
    first = errors.iloc[0]
    noise_columns = [RUN_COLUMNS[k] for k in ("outer_noise_m2_s3", "gps_noise_m2_s2")]
    same = all(errors[c].nunique() == 1 for c in noise_columns)
    noise = (f"outer noise {first['outer noise (m²/s³)']:g} m²/s³ and GPS error "
             f"σ_gps = {first['GPS σ (m²/s²)']:g} m²/s² (stationary position spread "
             f"{first['GPS sd (m)']:.2f} m), with a {first['delay (s)']:g} s delay")  # fmt: skip
    runs = []
    for (est, comp), part in errors.groupby(["estimator", "compensated"], sort=True):
        label = f"{est}, {'compensated' if comp else 'not compensated'}"
        gap = mean_interval((part["deviation (m/s)"] - part["healthy (m/s)"]).to_numpy(float))
        verdict = ("the fault shows" if gap.lo > 0 else "below the healthy spread"
                   if gap.hi < 0 else "no difference shown")  # fmt: skip
        runs.append(f"{label}: faulty {part['deviation (m/s)'].mean():.2f} m/s against healthy "
                    f"{part['healthy (m/s)'].mean():.2f} m/s, difference "
                    f"{gap.text('{:+.2f}', 'm/s')}: {verdict}; collision events "
                    f"{int(part.collisions.max())} at most, clusters "
                    f"{part.clusters.max():.3g} at most")  # fmt: skip
    return (
        f"{errors.seed.nunique()} seeds per variant. Every run flies with "
        f"{noise}{'' if same else ' (the levels differ between runs)'}. "
        f"Both estimators recover the injected α_f = (1.0, -0.6) m/s² and β_f = 0.5 within "
        f"{worst:.3f} over the last quarter of every run. Over that quarter, the faulty "
        "drones' mean deviation from the healthy drones' mean velocity against the healthy "
        "drones' own deviation in the same run (paired over the seeds): " + "; ".join(runs) + "."
    )
