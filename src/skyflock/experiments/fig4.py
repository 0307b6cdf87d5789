"""``fig4``: the proposed tracking scheme against multiple implicit leaders (Su, Wang and Lin
2009, the paper's ref. [32]) on the same random-waypoint target (the paper's Fig. 4), and the
"path measurement and error rate" against traffic intensity, judged on criteria declared
before the runs.

Every scheme flies the ``paper`` preset's conditions (1 kg quadcopters, t_s = 0.2 s, 1 s
delay, GPS error, outer noise 1 m^2/s^3, 100 m disk links, the same random start) after a
target that moves by the random waypoint model in a 2 km x 2 km region at 0.5-1.5 m/s;
collisions are counted, not fatal. The same seed gives every scheme the same start and the
same target path (the target has its own random stream). Two informed shares:

- equal share, 10 % informed: ``viragh_ctt`` with ``mission.known_by = "informed"`` (the
  others follow through the friction term) against ``implicit_leaders`` with 10 % informed;
- full share, every drone informed: ``viragh_ctt`` against ``implicit_leaders`` with
  informed_fraction = 1 (Olfati-Saber's tracking algorithm).

The baseline's parameters are chosen by a stated rule, not by hand: its lattice has the
spacing of the proposed flock (d = 25 m, r = 1.2 d), the bounded gamma-term cruises at
c1 / c2 = 2 m/s = beta v0, alpha = 1 (the most damping), and its stiffness a = b is picked from
``STIFFNESS`` at each informed share by running every value on ``TRIAL_SEEDS`` seeds (N = 100):
the value with (1) the most runs that keep a flock (``metrics.quality``), then (2) the most runs
whose formation held (not collapsed, colliding or fragmented), then (3) the smallest mean
tracking error of its flock runs, then (4) the fewest collision events on average. Softer
lattices have larger delay margins (docs/stability.md) but weaker spacing forces.

Traffic intensity is our reading (docs/model.md, mission metrics): the dimensionless
N c_r^2 / A, the expected number of drones in a c_r x c_r square if the N drones were spread
over the waypoint region of area A, with c_r the communication range (100 m; not Table 1's
c_r, the size of the target area). It is varied through N, the start square keeping the
density of N = 100. Path measurement: each drone's path length over the target's. Error: the
centroid's distance to the target over the steady window (the last third of the run), and
the error rate, the share of that window the centroid is farther than R + d = 20 m from it.

Criteria, declared before the runs (docs/results.md repeats them): at each informed share the
two schemes are compared at low traffic (intensity below ``LOW_TRAFFIC`` = 0.15, the paper's
"x < 0.15": N = 25, 50) and at high traffic (the rest: N = 100, 200, 400), all runs of a
traffic level pooled, on

1. flock integrity: the share of runs whose formation did not hold (collapsed, colliding or
   fragmented), each with its Wilson interval, compared by Newcombe's interval of the
   difference;
2. collision events per drone over the run (every run);
3. tracking error (m) among the survivors, the runs whose formation held;
4. off-target share (the error rate) among the same runs;

each a difference proposed minus baseline with its 95 % interval (Welch for 2-4): the proposed
scheme is better on a criterion if the interval lies below 0, worse if above, no difference
shown if it includes 0, not testable if a side has fewer than two runs. The paper's claim
("similar trends" at low traffic, the proposed scheme "better flocking behaviour" as traffic
grows) holds on a criterion if it shows no difference at low traffic and is better at high.

Seeds: 5 per scheme and N, and at low traffic 10 more (root seed ``LOW_ROOT``, other seeds than
the first 5; added after 5 left the 10 % integrity interval across 0), so 15 per N there.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock import simulate
from skyflock.analysis.stats import Estimate, difference, newcombe, wilson
from skyflock.config import load_scenario
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    sweep_table,
    write_table,
)
from skyflock.metrics.mission import path_length, target_path_length, target_positions
from skyflock.metrics.quality import add_status, is_flock, is_intact, tally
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
LOW_TRAFFIC = 0.15
FULL = {"counts": (25, 50, 100, 200, 400), "replicates": 5, "duration": 600.0,
        "stiffness": STIFFNESS, "trial_seeds": 3, "low_extra": 10}  # fmt: skip
QUICK = {"counts": (25, 200), "replicates": 2, "duration": 300.0, "stiffness": (0.2, 5.0),
         "trial_seeds": 2, "low_extra": 1}  # fmt: skip
LOW_ROOT = 40  # root seed of the extra low-traffic seeds (not the main sweep's 4)
EXTENT = 200.0  # m, the paper preset's start square of 100 drones
CRITERIA = ("integrity", "collisions", "tracking error", "off target")


def leaders(stiffness: float, share: float) -> str:
    """The implicit-leaders controller section (see the module docstring)."""
    return ('controller={name = "implicit_leaders", gamma = "bounded", c1 = 1.0, c2 = 0.5, '
            f"a = {stiffness}, b = {stiffness}, alignment_weight = 1.0, tracking_weight = 0.5, "
            f'd = 25.0, r = 30.0, informed_fraction = {share}, selection = "random"}}')  # fmt: skip


def schemes(stiffness: dict[str, float]) -> dict[str, tuple[str, ...]]:
    """Scheme label -> overrides of ``paper``; ``stiffness``: the baseline's a = b per share."""
    return {"viragh_ctt (proposed), 10 %": FEW,
            "implicit leaders, 10 %": (leaders(stiffness["10 %"], 0.1),),
            "viragh_ctt (proposed), all": (),
            "implicit leaders, all": (leaders(stiffness["all"], 1.0),)}  # fmt: skip


def share_of(scheme: str) -> str:
    return scheme.rsplit(", ", 1)[1]


def traffic_intensity(n: int) -> float:
    """N c_r^2 / A for the fig4 scenario (dimensionless)."""
    sc = load_scenario("paper", list(COMMON))
    area = float(np.prod(np.subtract(sc.mission.region_high, sc.mission.region_low)))
    return n * sc.comms.range**2 / area


def trial_sweep(share: str, s: dict) -> Sweep:
    """Every candidate stiffness at one share, N = 100, on ``trial_seeds`` seeds."""
    values = tuple(s["stiffness"])
    return Sweep("paper", (*COMMON, leaders(values[0], SHARES[share]),
                           f"run.duration={s['duration']}"),
                 (Axis("controller.a", "list", values), Axis("controller.b", "list", values)),
                 s["trial_seeds"], 7)  # fmt: skip


def trials(out: Path, quick: bool, s: dict, workers, scheduler) -> pd.DataFrame:
    parts = []
    for share in SHARES:
        rows = sweep_table(out, f"fig4_trial_{share.replace(' %', '')}", trial_sweep(share, s),
                           quick, workers, scheduler)  # fmt: skip
        parts.append(pd.DataFrame({
            "share": share, "a_m_s2": rows["controller.a"], "seed_index": rows["replicate"],
            "tracking_error_m": rows["tracking_error_m"],
            "off_target_share": rows["off_target_share"],
            "collision_events": rows["collision_events_total"],
            "n_clusters": rows["n_clusters"]}))  # fmt: skip
    table = pd.concat(parts, ignore_index=True)
    return add_status(table, 100).sort_values(["share", "a_m_s2", "seed_index"],
                                              ignore_index=True)  # fmt: skip


def choose_stiffness(trial: pd.DataFrame) -> dict[str, float]:
    """The baseline's a = b per share by the rule of the module docstring."""
    chosen = {}
    for share, part in trial.groupby("share"):
        keys = []
        for a, rows in part.groupby("a_m_s2"):
            flock = rows[is_flock(rows.status)]
            error = flock.tracking_error_m.mean() if len(flock) else math.inf
            keys.append((-len(flock), -int(is_intact(rows.status).sum()), error,
                         rows.collision_events.mean(), a))  # fmt: skip
        chosen[share] = float(min(keys)[-1])
    return chosen


def sweep(overrides: tuple[str, ...], s: dict, low: bool = False) -> Sweep:
    """One scheme at every N on ``replicates`` seeds; with ``low``, at the low-traffic N only
    on ``low_extra`` more seeds (root ``LOW_ROOT``: other seeds than the main sweep's)."""
    counts = s["counts"]
    if low:
        counts = tuple(n for n in counts if traffic_intensity(n) < LOW_TRAFFIC)
    extents = tuple(EXTENT * math.sqrt(n / 100) for n in counts)
    axes = (Axis("swarm.count", "list", counts), Axis("swarm.extent", "list", extents))
    return Sweep("paper", (*COMMON, *overrides, f"run.duration={s['duration']}"), axes,
                 s["low_extra"] if low else s["replicates"], LOW_ROOT if low else 4)  # fmt: skip


def trajectories(s: dict, stiffness: dict[str, float]) -> dict:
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
    """Top: the trajectories of one seed. Bottom, against traffic intensity: the share of runs
    whose formation did not hold (Wilson intervals), collision events per drone, and the
    tracking error and error rate of the runs whose formation held (a point only where
    there is one). Legends name only what is drawn, below the panels of the bottom row."""
    fig, axes = figure(18.0, 9.5, 2, 4)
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
    broken_ax, coll_ax, err_ax, rate_ax = axes[1]
    for name in STYLES:
        part = data[data.scheme == name]
        if not len(part):
            continue
        color, marker, line = STYLES[name]
        style = dict(color=color, marker=marker, linestyle=line, label=name)
        x, lost, lo, hi = [], [], [], []
        for xi, rows in part.groupby("traffic_intensity"):
            w = wilson(int((~is_intact(rows.status)).sum()), len(rows))
            x.append(xi)
            lost.append(w.value)
            lo.append(w.value - w.lo)
            hi.append(w.hi - w.value)
        broken_ax.errorbar(x, lost, yerr=[lo, hi], capsize=2, **style)
        per = part.groupby("traffic_intensity").events_per_drone.mean()
        coll_ax.plot(per.index, per.values + 1e-3, **style)
        held = part[is_intact(part.status)]
        if len(held):
            means = held.groupby("traffic_intensity")[["tracking_error_m"]].mean()
            err_ax.plot(means.index, means.tracking_error_m, **style)
            rate = held.groupby("traffic_intensity").off_target_share.mean()
            rate_ax.plot(rate.index, 100 * rate.values, **style)
    broken_ax.set_ylabel("share of runs collapsed, colliding or fragmented")
    broken_ax.set_ylim(-0.05, 1.05)
    broken_ax.set_title("flock integrity (bars: Wilson 95 %)")
    coll_ax.set_ylabel("collision events per drone (+ 0.001)")
    coll_ax.set_yscale("log")
    coll_ax.set_title("collisions (every run)")
    err_ax.set_ylabel("centroid to target, last third (m)")
    err_ax.set_yscale("log")
    err_ax.set_title("tracking error (runs whose formation held)")
    rate_ax.set_ylabel("error rate: % of the last third > R + d")
    rate_ax.set_ylim(-5, 105)
    rate_ax.set_title("error rate (runs whose formation held)")
    for ax in axes[1]:
        ax.set_xlabel("traffic intensity N c_r² / A")
        ax.set_xscale("log")
        ax.axvline(LOW_TRAFFIC, color="0.7", lw=1, ls=":")
        if ax.lines:  # below the axes, never over the data
            ax.legend(fontsize=6, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.17),
                      frameon=False)  # fmt: skip
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


@experiment("fig4", "Tracking against implicit leaders on a random-waypoint target (Fig. 4)")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    trial = trials(out, quick, s, workers, scheduler)
    write_table(out, "fig4", "baseline", trial)
    stiffness = choose_stiffness(trial)
    parts = []
    for k, (name, extra) in enumerate(schemes(stiffness).items()):
        rows = sweep_table(out, f"fig4_{k}", sweep(extra, s), quick, workers, scheduler)
        if s["low_extra"]:  # replicates numbered on from the main sweep's
            more = sweep_table(out, f"fig4_{k}_low", sweep(extra, s, low=True), quick, workers,
                               scheduler)  # fmt: skip
            more = more.assign(replicate=more.replicate + s["replicates"])
            rows = pd.concat([rows, more], ignore_index=True)
        parts.append(pd.DataFrame({
            "scheme": name, "share": share_of(name), "N": rows["swarm.count"],
            "replicate": rows["replicate"],
            "traffic_intensity": rows["swarm.count"].map(traffic_intensity),
            "stiffness_m_s2": np.nan if name.startswith("viragh") else stiffness[share_of(name)],
            "path_length_mean_m": rows["path_length_mean_m"],
            "path_ratio": rows["path_length_mean_m"] / rows["target_path_m"],
            "tracking_error_m": rows["tracking_error_m"],
            "off_target_share": rows["off_target_share"],
            "n_clusters": rows["n_clusters"], "collision_events": rows["collision_events_total"],
            "events_per_drone": rows["collision_events_total"] / rows["swarm.count"],
            "min_distance_m": rows["min_distance_run"]}))  # fmt: skip
    data = pd.concat(parts, ignore_index=True)
    path = write_table(out, "fig4", "runs", add_status(data, data["N"].astype(int)))
    runs = trajectories(s, stiffness)
    write_table(out, "fig4", "trajectories", pd.DataFrame(
        [{"scheme": name, "path_length_mean_m": float(path_length(traj).mean()),
          "target_path_m": target_path_length(traj)} for name, traj in runs.items()]))  # fmt: skip
    save_figure(Result("fig4"), out, plot(runs, pd.read_csv(path)))
    return report(out, quick)


def compare(data: pd.DataFrame, share: str, low: bool) -> dict[str, tuple[Estimate, str]]:
    """Per criterion: the difference proposed minus baseline at one share and traffic level,
    and the reading ("better", "worse", "no difference shown", "not testable")."""
    part = data[(data.share == share) & ((data.traffic_intensity < LOW_TRAFFIC) == low)]
    ours = part[part.scheme.str.startswith("viragh")]
    theirs = part[~part.scheme.str.startswith("viragh")]
    out = {}
    broken = [int((~is_intact(p.status)).sum()) for p in (ours, theirs)]
    out["integrity"] = newcombe(broken[1], len(theirs), broken[0], len(ours))
    out["collisions"] = difference(theirs.events_per_drone, ours.events_per_drone)
    held = [p[is_intact(p.status)] for p in (ours, theirs)]
    out["tracking error"] = difference(held[1].tracking_error_m, held[0].tracking_error_m)
    out["off target"] = difference(held[1].off_target_share, held[0].off_target_share)
    readings = {}
    for key, est in out.items():
        if not (np.isfinite(est.lo) and np.isfinite(est.hi)):
            word = "not testable"
        elif est.hi < 0:
            word = "proposed better"
        elif est.lo > 0:
            word = "baseline better"
        else:
            word = "no difference shown"
        readings[key] = (est, word)
    return readings


FORMATS = {"integrity": ("{:+.2f}", "(share)"), "collisions": ("{:+.3g}", "events/drone"),
           "tracking error": ("{:+.0f}", "m"), "off target": ("{:+.2f}", "(share)")}  # fmt: skip


def _level_text(data: pd.DataFrame, share: str, low: bool) -> tuple[str, dict[str, str]]:
    part = data[(data.share == share) & ((data.traffic_intensity < LOW_TRAFFIC) == low)]
    sides = []
    for name, rows in part.groupby("scheme", sort=False):
        w = wilson(int((~is_intact(rows.status)).sum()), len(rows))
        held = rows[is_intact(rows.status)]
        err = (
            f"tracking error {held.tracking_error_m.min():.0f}-{held.tracking_error_m.max():.0f} m"
            if len(held)
            else "no intact run"
        )
        sides.append(f"{name}: {tally(rows.status)}; formation lost in {100 * w.value:.0f} % "
                     f"(95 % CI {100 * w.lo:.0f}-{100 * w.hi:.0f} %); collision events "
                     f"{int(rows.collision_events.min())}-{int(rows.collision_events.max())}; "
                     f"clusters {rows.n_clusters.min():.1f}-{rows.n_clusters.max():.1f}; {err}; "
                     f"off target {100 * rows.off_target_share.min():.0f}-"
                     f"{100 * rows.off_target_share.max():.0f} %")  # fmt: skip
    readings = compare(data, share, low)
    diffs = "; ".join(f"{key} {est.text(*FORMATS[key])}: {word}"
                      for key, (est, word) in readings.items())  # fmt: skip
    level = "low traffic (< 0.15)" if low else "high traffic (≥ 0.15)"
    counts = ", ".join(f"{n:g}" for n in sorted(part.N.unique()))
    text = f"{level}, N = {counts}: {' | '.join(sides)}. Proposed minus baseline: {diffs}"
    return text, {k: w for k, (_, w) in readings.items()}


def _share_text(data: pd.DataFrame, share: str) -> str:
    low_text, low = _level_text(data, share, True)
    high_text, high = _level_text(data, share, False)
    holds = [
        k for k in CRITERIA if low[k] == "no difference shown" and high[k] == "proposed better"
    ]
    against = [k for k in CRITERIA if high[k] == "baseline better"]
    summary = (f"the claim holds on {', '.join(holds) if holds else 'no criterion'}"
               + (f"; the baseline is better at high traffic on {', '.join(against)}"
                  if against else ""))  # fmt: skip
    return f"{share} informed: {low_text}. {high_text}. Verdict at {share}: {summary}"


def finding(data: pd.DataFrame, trial: pd.DataFrame) -> str:
    chosen = choose_stiffness(trial)
    trial_text = []
    for share, part in trial.groupby("share", sort=False):
        per = "; ".join(f"a = {a:g}: {tally(rows.status)}" for a, rows in part.groupby("a_m_s2"))
        trial_text.append(f"{share}: a = b = {chosen[share]:g} m/s² ({per})")
    per_n = data.groupby(["N", "scheme"]).replicate.nunique().groupby(level=0).min()
    by_seeds = per_n.groupby(per_n).groups  # seeds -> the N with that many
    seeds = "; ".join(f"{k} at N = {', '.join(f'{n:g}' for n in sorted(ns))}"
                      for k, ns in sorted(by_seeds.items(), reverse=True))  # fmt: skip
    return (
        f"Baseline stiffness by the stated rule on {trial.seed_index.nunique()} seeds per "
        f"value and share (N = 100): {'; '.join(trial_text)}. Seeds per scheme and N: "
        f"{seeds}. By design the proposed scheme stops pulling its centre estimate "
        "within R = 10 m of the target (the cut-off), so it trails a moving target by at least "
        "R, while the baseline's gamma-term pulls its centroid onto the target. Declared "
        "criteria (module docstring, docs/model.md section 11b): integrity, collision events "
        "per drone, tracking error and off-target share of the runs whose formation held; "
        "each a difference proposed minus baseline with its 95 % interval. "
        + " ".join(_share_text(data, share) + "." for share in SHARES)
    )


@reporter("fig4")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "fig4", ("baseline", "runs", "trajectories"))
    result.finding = finding(tables["runs"], tables["baseline"])
    return result
