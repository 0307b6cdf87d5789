"""``fig4``: the proposed tracking scheme against multiple implicit leaders (Su, Wang and Lin
2009, the paper's ref. [32]) on the same random-waypoint target (the paper's Fig. 4), and the
"path measurement and error rate" against traffic intensity.

Every scheme flies the ``paper`` preset's conditions (1 kg quadcopters, t_s = 0.2 s, 1 s
delay, GPS error, outer noise 1 m^2/s^3, 100 m disk links, the same random start) after a
target that moves by the random waypoint model in a 2 km x 2 km region at 0.5-1.5 m/s;
collisions are counted, not fatal. The same seed gives every scheme the same start and the
same target path (the target has its own random stream). Two informed shares:

- equal share, 10 % informed: ``viragh_ctt`` with ``mission.known_by = "informed"`` (the
  others follow through the friction term) against ``implicit_leaders`` with 10 % informed;
- full share, every drone informed: ``viragh_ctt`` against ``implicit_leaders`` with
  informed_fraction = 1 (Olfati-Saber's tracking algorithm).

The baseline's parameters are chosen by a documented method, not by hand: its lattice has the
spacing of the proposed flock (d = 25 m, r = 1.2 d), the bounded gamma-term cruises at
c1 / c2 = 2 m/s = beta v0, alpha = 1 (the most damping), and its stiffness a = b is picked
from ``STIFFNESS`` by running each value at full share (N = 100, seed 0): the value with the
smallest tracking error among runs that keep a flock (``metrics.quality``), or, if none does,
the one with the fewest collision events. Softer lattices have larger delay margins
(docs/stability.md) but weaker spacing forces.

Traffic intensity is our reading (docs/model.md, mission metrics): the dimensionless
N c_r^2 / A, the expected number of drones in a c_r x c_r square if the N drones were spread
over the waypoint region of area A, with c_r the communication range (100 m; not Table 1's
c_r, the size of the target area). It is varied through N, the start square keeping the
density of N = 100. Path measurement: each drone's path length over the target's. Error: the
centroid's distance to the target over the steady window (the last third of the run), and
the error rate, the share of that window the centroid is farther than R + d = 20 m from it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import simulate
from skyflock.config import load_scenario
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    save_figure,
    save_table,
    sweep_table,
)
from skyflock.metrics import summary
from skyflock.metrics.mission import path_length, target_path_length, target_positions
from skyflock.metrics.quality import add_status, is_flock, run_status, tally
from skyflock.sweep import Sweep
from skyflock.sweep.spec import Axis
from skyflock.viz.style import styled

COMMON = ('mission.kind="random_waypoint"', "mission.region_low=[-1000.0, -1000.0]",
          "mission.region_high=[1000.0, 1000.0]", "mission.speed_min=0.5",
          "mission.speed_max=1.5", "mission.pause=0", "mission.start=[0.0, 0.0]",
          "mission.radius=10", "mission.slowdown=10",
          "vehicle.collisions=count", "run.record_interval=2")  # fmt: skip
FEW = ('mission.known_by="informed"', "mission.informed_fraction=0.1")
STIFFNESS = (0.1, 0.2, 0.5, 1.0, 5.0)  # m/s^2, the baseline's a = b candidates
SHARES = {"10 %": 0.1, "all": 1.0}
FULL = {"counts": (25, 50, 100, 200, 400), "replicates": 3, "duration": 600.0,
        "stiffness": STIFFNESS}  # fmt: skip
QUICK = {"counts": (25, 100), "replicates": 1, "duration": 400.0, "stiffness": (0.2, 5.0)}
EXTENT = 200.0  # m, the paper preset's start square of 100 drones


def leaders(stiffness: float, share: float) -> str:
    """The implicit-leaders controller section (see the module docstring)."""
    return ('controller={name = "implicit_leaders", gamma = "bounded", c1 = 1.0, c2 = 0.5, '
            f"a = {stiffness}, b = {stiffness}, alignment_weight = 1.0, tracking_weight = 0.5, "
            f'd = 25.0, r = 30.0, informed_fraction = {share}, selection = "random"}}')  # fmt: skip


def schemes(stiffness: float) -> dict[str, tuple[str, ...]]:
    """Scheme label -> overrides of ``paper``."""
    return {"viragh_ctt (proposed), 10 %": FEW,
            "implicit leaders, 10 %": (leaders(stiffness, 0.1),),
            "viragh_ctt (proposed), all": (),
            "implicit leaders, all": (leaders(stiffness, 1.0),)}  # fmt: skip


def share_of(scheme: str) -> str:
    return scheme.rsplit(", ", 1)[1]


def traffic_intensity(n: int) -> float:
    """N c_r^2 / A for the fig4 scenario (dimensionless)."""
    sc = load_scenario("paper", list(COMMON))
    area = float(np.prod(np.subtract(sc.mission.region_high, sc.mission.region_low)))
    return n * sc.comms.range**2 / area


def choose_stiffness(s: dict) -> tuple[float, pd.DataFrame]:
    """The baseline's a = b by the rule of the module docstring, and the trial table."""
    rows = []
    for a in s["stiffness"]:
        m = summary(simulate("paper", [*COMMON, leaders(a, 1.0), f"run.duration={s['duration']}",
                                       "run.seed=0"]))  # fmt: skip
        rows.append({"a_m_s2": a, "tracking_error_m": m["tracking_error_m"],
                     "collision_events": m["collision_events_total"],
                     "n_clusters": m["n_clusters"], "status": run_status(m, 100)})  # fmt: skip
    trials = pd.DataFrame(rows)
    flock = trials[is_flock(trials.status)]
    best = (flock.loc[flock.tracking_error_m.idxmin()] if len(flock)
            else trials.loc[trials.collision_events.idxmin()])  # fmt: skip
    return float(best.a_m_s2), trials


def sweep(overrides: tuple[str, ...], s: dict) -> Sweep:
    counts = s["counts"]
    extents = tuple(EXTENT * math.sqrt(n / 100) for n in counts)
    axes = (Axis("swarm.count", "list", counts), Axis("swarm.extent", "list", extents))
    return Sweep("paper", (*COMMON, *overrides, f"run.duration={s['duration']}"), axes,
                 s["replicates"], 4)  # fmt: skip


def trajectories(s: dict, stiffness: float) -> dict:
    """Every scheme at N = 100 on seed 4."""
    return {name: simulate("paper", [*COMMON, *extra, f"run.duration={s['duration']}",
                                      "run.seed=4"], metrics=False)
            for name, extra in schemes(stiffness).items()}  # fmt: skip


STYLES = {"viragh_ctt (proposed), 10 %": ("C0", "o", "-"),
          "implicit leaders, 10 %": ("C3", "s", "-"),
          "viragh_ctt (proposed), all": ("C0", "o", "--"),
          "implicit leaders, all": ("C3", "s", "--")}  # fmt: skip


@styled
def plot(runs: dict, data: pd.DataFrame):
    fig, axes = figure(18.0, 9.0, 2, 4)
    for ax, (name, traj) in zip(axes[0], runs.items(), strict=True):
        pos, target = traj.pos.values, target_positions(traj)
        for i in range(pos.shape[1]):
            ax.plot(pos[:, i, 0], pos[:, i, 1], lw=0.5, alpha=0.4, color="C0")
        ax.plot(target[:, 0], target[:, 1], "k--", lw=1.5, label="target")
        ax.plot(pos[-1, :, 0], pos[-1, :, 1], ".", color="C3", ms=3, label="drones at the end")
        ax.plot(*target[-1, :2], "k*", ms=12)
        ax.set_title(f"{name}, N = {pos.shape[1]}", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(fontsize=7)
    flock = data[is_flock(data.status)]
    means = flock.groupby(["scheme", "traffic_intensity"], as_index=False).mean(numeric_only=True)
    every = data.groupby(["scheme", "traffic_intensity"], as_index=False).mean(numeric_only=True)
    for name in STYLES:
        color, marker, line = STYLES[name]
        style = dict(color=color, marker=marker, linestyle=line, label=name)
        part = means[means.scheme == name]
        axes[1][0].plot(part.traffic_intensity, part.path_ratio, **style)
        axes[1][1].plot(part.traffic_intensity, part.tracking_error_m, **style)
        for x, y, rate in zip(part.traffic_intensity, part.tracking_error_m, part.off_target_share,
                              strict=True):  # fmt: skip
            axes[1][1].annotate(f"{100 * rate:.0f} %", (x, y), textcoords="offset points",
                                xytext=(4, 4), fontsize=7)  # fmt: skip
        whole = every[every.scheme == name]
        axes[1][2].plot(whole.traffic_intensity, whole.n_clusters, **style)
        axes[1][3].plot(whole.traffic_intensity, whole.collision_events + 1, **style)
    broken = data[~is_flock(data.status)]
    for ax, key in ((axes[1][0], "path_ratio"), (axes[1][1], "tracking_error_m")):
        ax.plot(broken.traffic_intensity, broken[key], "X", color="0.55", linestyle="none",
                label="run without a flock (not in the means)")  # fmt: skip
    axes[1][0].set_ylabel("path length / target path length")
    axes[1][0].set_title("path measurement (flock runs)")
    axes[1][1].set_ylabel("centroid to target, last third (m)")
    axes[1][1].set_title("tracking error (labels: error rate, share > R + d)")
    axes[1][1].set_yscale("log")
    axes[1][2].set_ylabel("clusters (mean over the last third)")
    axes[1][2].set_title("clusters (every run)")
    axes[1][2].set_yscale("log")
    axes[1][3].set_ylabel("collision events + 1")
    axes[1][3].set_title("collisions (every run)")
    axes[1][3].set_yscale("log")
    for ax in axes[1]:
        ax.set_xlabel("traffic intensity N c_r² / A")
        ax.set_xscale("log")
        ax.legend(fontsize=6)
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


@experiment("fig4", "Tracking against implicit leaders on a random-waypoint target (Fig. 4)")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    result = Result("fig4")
    stiffness, trials = choose_stiffness(s)
    save_table(result, out, "baseline", trials)
    parts = []
    for k, (name, extra) in enumerate(schemes(stiffness).items()):
        rows = sweep_table(out, f"fig4_{k}", sweep(extra, s), quick, workers, scheduler)
        parts.append(pd.DataFrame({
            "scheme": name, "share": share_of(name), "N": rows["swarm.count"],
            "replicate": rows["replicate"],
            "traffic_intensity": rows["swarm.count"].map(traffic_intensity),
            "path_length_mean_m": rows["path_length_mean_m"],
            "path_ratio": rows["path_length_mean_m"] / rows["target_path_m"],
            "tracking_error_m": rows["tracking_error_m"],
            "off_target_share": rows["off_target_share"],
            "n_clusters": rows["n_clusters"], "collision_events": rows["collision_events_total"],
            "min_distance_m": rows["min_distance_run"]}))  # fmt: skip
    data = pd.concat(parts, ignore_index=True)
    data = add_status(data, data["N"].astype(int))
    save_table(result, out, "runs", data)
    runs = trajectories(s, stiffness)
    save_table(result, out, "trajectories", pd.DataFrame(
        [{"scheme": name, "path_length_mean_m": float(path_length(traj).mean()),
          "target_path_m": target_path_length(traj)} for name, traj in runs.items()]))  # fmt: skip
    save_figure(result, out, plot(runs, data))
    result.finding = finding(data, stiffness, trials)
    return result


def _compare(data: pd.DataFrame, share: str) -> str:
    """The paper's claim at one informed share, judged only where both schemes kept a flock."""
    ours, theirs = f"viragh_ctt (proposed), {share}", f"implicit leaders, {share}"
    flock = data[is_flock(data.status) & (data.share == share)]
    err = flock.groupby(["scheme", "traffic_intensity"])["tracking_error_m"].mean().unstack(0)
    rate = flock.groupby(["scheme", "traffic_intensity"])["off_target_share"].mean().unstack(0)
    both = err.dropna().index if {ours, theirs} <= set(err.columns) else []
    tallies = "; ".join(f"{name}: {tally(part.status)}, clusters "
                        f"{part.n_clusters.min():.1f}-{part.n_clusters.max():.1f}, "
                        f"{int(part.collision_events.sum())} collision events"
                        for name, part in data[data.share == share].groupby("scheme"))  # fmt: skip
    if len(both) < 2:
        kept = ", ".join(f"{name} at {int(err[name].notna().sum()) if name in err else 0}"
                         for name in (ours, theirs))  # fmt: skip
        return (
            f"{share} informed ({tallies}): not judged, since the two kept a flock at "
            f"fewer than two common traffic intensities (of "
            f"{data.traffic_intensity.nunique()}: {kept})"
        )
    low, high = min(both), max(both)

    def at(x: float) -> str:
        return (
            f"{err.loc[x, ours]:.1f} m against {err.loc[x, theirs]:.1f} m (error rate "
            f"{100 * rate.loc[x, ours]:.0f} % against {100 * rate.loc[x, theirs]:.0f} %)"
        )

    similar = abs(err.loc[low, ours] - err.loc[low, theirs]) <= 0.25 * err.loc[low].max()
    better = err.loc[high, ours] < err.loc[high, theirs]
    verdict = ("reproduced" if similar and better else
               "partly reproduced" if similar or better else "not reproduced")  # fmt: skip
    return (f"{share} informed ({tallies}): tracking error, proposed against implicit leaders, "
            f"{at(low)} at traffic intensity {low:.3g}; {at(high)} at {high:.3g}; the claim is "
            f"{verdict} (the two are {'similar' if similar else 'not similar'} at the lowest "
            f"intensity both kept a flock, the proposed scheme "
            f"{'better' if better else 'not better'} at the highest)")  # fmt: skip


def finding(data: pd.DataFrame, stiffness: float, trials: pd.DataFrame) -> str:
    trial_text = ", ".join(f"a = {r.a_m_s2:g}: {r.status}, {r.tracking_error_m:.0f} m"
                           for r in trials.itertuples())  # fmt: skip
    return (
        f"Baseline stiffness a = b = {stiffness:g} m/s² ({trial_text}). By design the proposed "
        "scheme stops pulling its centre estimate within R = 10 m of the target (the cut-off), "
        "so it trails a moving target by at least R, while the baseline's gamma-term pulls its "
        "centroid onto the target. The paper's claim "
        "(similar at low traffic, the proposed scheme better as traffic grows), by share: "
        + "; ".join(_compare(data, share) for share in SHARES)
        + "."
    )
