"""``fig4``: the proposed tracking algorithm against the multiple-implicit-leaders scheme
(Su, Wang and Lin 2009, the paper's ref. [32]) on the same random-waypoint target (the paper's
Fig. 4), and the "path measurement and error rate" against traffic intensity.

Both schemes fly the ``tracking`` preset (Olfati-Saber lattice, alpha = beta = 0.5, a target
moving by the random waypoint model in a 400 m x 400 m region); implicit leaders only changes
the controller, with 10 % of the drones informed. The same seed gives both the same start and
the same target path (the target has its own random stream).

Traffic intensity is our reading (docs/model.md, mission metrics): the dimensionless
N c_r^2 / A, the expected number of drones in a c_r x c_r square if the N drones were spread
over the waypoint region of area A, with c_r the communication range (``comms.range``, 8.4 m
in ``tracking``; not Table 1's c_r, the size of the target area). It is varied through N, the
start grid keeping its 7 m spacing. Path measurement: each drone's path length over the
target's (1 = flew no farther than the target). Error: the centroid's distance to the target
over the steady window (the last third of the run, as every summary metric), and the error
rate, the share of that window the centroid is farther than 20 m from the target.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import simulate
from skyflock.config import load_scenario
from skyflock.experiments.base import (
    Result,
    experiment,
    figure,
    save_figure,
    save_table,
    sweep_table,
)
from skyflock.metrics.mission import path_length, target_path_length, target_positions
from skyflock.sweep import Sweep
from skyflock.sweep.spec import Axis
from skyflock.viz.style import styled

SCHEMES = {"tracking (proposed)": (), "implicit leaders": (
    "controller.name=implicit_leaders", "controller.informed_fraction=0.1")}  # fmt: skip
COMMON = ("mission.radius=10", "mission.slowdown=10", "run.record_interval=2", "swarm.speed=0")
FULL = {"counts": (25, 50, 100, 200, 400), "replicates": 3, "duration": 600.0}
QUICK = {"counts": (25, 100), "replicates": 1, "duration": 600.0}
EXTENT = 70.0  # start grid of 100 drones (m)


def traffic_intensity(n: int) -> float:
    """N c_r^2 / A for the ``tracking`` preset (dimensionless)."""
    sc = load_scenario("tracking")
    area = float(np.prod(np.subtract(sc.mission.region_high, sc.mission.region_low)))
    return n * sc.comms.range**2 / area


def sweep(scheme: str, s: dict) -> Sweep:
    counts = s["counts"]
    extents = tuple(EXTENT * math.sqrt(n / 100) for n in counts)
    axes = (Axis("swarm.count", "list", counts), Axis("swarm.extent", "list", extents))
    fixed = (*COMMON, *SCHEMES[scheme], f"run.duration={s['duration']}")
    return Sweep("tracking", fixed, axes, s["replicates"], 4)


def trajectories(s: dict) -> dict:
    """Both schemes at N = 100 on seed 4."""
    return {name: simulate("tracking", [*COMMON, *extra, f"run.duration={s['duration']}",
                                        "run.seed=4"], metrics=False)
            for name, extra in SCHEMES.items()}  # fmt: skip


@styled
def plot(runs: dict, data: pd.DataFrame):
    fig, axes = figure(13.0, 9.0, 2, 2)
    for ax, (name, traj) in zip(axes[0], runs.items(), strict=True):
        pos, target = traj.pos.values, target_positions(traj)
        for i in range(pos.shape[1]):
            ax.plot(pos[:, i, 0], pos[:, i, 1], lw=0.5, alpha=0.4, color="C0")
        ax.plot(target[:, 0], target[:, 1], "k--", lw=1.5, label="target")
        ax.plot(pos[-1, :, 0], pos[-1, :, 1], ".", color="C3", ms=3, label="drones at the end")
        ax.plot(*target[-1, :2], "k*", ms=12)
        ax.set_title(f"{name}, N = {pos.shape[1]}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(fontsize=8)
    means = data.groupby(["scheme", "traffic_intensity"], as_index=False).mean(numeric_only=True)
    for k, (name, part) in enumerate(means.groupby("scheme")):
        style = dict(marker="os"[k], linestyle="-" if k else "--", label=name)
        axes[1][0].plot(part.traffic_intensity, part.path_ratio, **style)
        axes[1][1].plot(part.traffic_intensity, part.tracking_error_m, **style)
        rates = part.off_target_share
        for x, y, rate in zip(part.traffic_intensity, part.tracking_error_m, rates, strict=True):
            axes[1][1].annotate(f"{100 * rate:.0f} %", (x, y), textcoords="offset points",
                                xytext=(4, 4), fontsize=8)  # fmt: skip
    axes[1][0].set_ylabel("path length / target path length")
    axes[1][0].set_title("path measurement")
    axes[1][1].set_ylabel("centroid to target, last third (m)")
    axes[1][1].set_title("tracking error (labels: error rate, share > 20 m)")
    for ax in axes[1]:
        ax.set_xlabel("traffic intensity N c_r² / A")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[1][0].legend()
    axes[1][1].legend()
    fig.tight_layout()
    return fig


@experiment("fig4", "Tracking against implicit leaders on a random-waypoint target (Fig. 4)")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    result = Result("fig4")
    runs = trajectories(s)
    parts = []
    for k, name in enumerate(SCHEMES):
        rows = sweep_table(out, f"fig4_{k}", sweep(name, s), quick, workers, scheduler)
        parts.append(pd.DataFrame({
            "scheme": name, "N": rows["swarm.count"], "replicate": rows["replicate"],
            "traffic_intensity": rows["swarm.count"].map(traffic_intensity),
            "path_length_mean_m": rows["path_length_mean_m"],
            "path_ratio": rows["path_length_mean_m"] / rows["target_path_m"],
            "tracking_error_m": rows["tracking_error_m"],
            "off_target_share": rows["off_target_share"],
            "n_clusters": rows["n_clusters"]}))  # fmt: skip
    data = pd.concat(parts, ignore_index=True)
    save_table(result, out, "runs", data)
    save_table(result, out, "trajectories", pd.DataFrame(
        [{"scheme": name, "path_length_mean_m": float(path_length(traj).mean()),
          "target_path_m": target_path_length(traj)} for name, traj in runs.items()]))  # fmt: skip
    save_figure(result, out, plot(runs, data))
    result.finding = finding(data)
    return result


def finding(data: pd.DataFrame) -> str:
    means = data.groupby(["scheme", "traffic_intensity"]).mean(numeric_only=True)
    err = means["tracking_error_m"].unstack(0)
    rate = means["off_target_share"].unstack(0)
    low, high = err.index.min(), err.index.max()
    ours, theirs = "tracking (proposed)", "implicit leaders"

    def at(x: float) -> str:
        e, r = err.loc[x], 100 * rate.loc[x]
        return (f"{e[ours]:.1f} m against {e[theirs]:.1f} m (error rate {r[ours]:.0f} % "
                f"against {r[theirs]:.0f} %)")  # fmt: skip

    similar = abs(err.loc[low, ours] - err.loc[low, theirs]) <= 0.25 * err.loc[low].max()
    better = err.loc[high, ours] < err.loc[high, theirs]
    verdict = ("reproduced" if similar and better else
               "partly reproduced" if similar or better else "not reproduced")  # fmt: skip
    return (
        f"Tracking error, proposed against implicit leaders: {at(low)} at traffic intensity "
        f"{low:.3f}; {at(high)} at {high:.3f}. The paper's claim (similar at low traffic, the "
        f"proposed scheme better as traffic grows) is {verdict}: the two are "
        f"{'similar' if similar else 'not similar'} at low traffic and the proposed scheme is "
        f"{'better' if better else 'not better'} at the highest."
    )
