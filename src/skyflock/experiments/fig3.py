"""The paper's Fig. 3: drones in flocking flight against time, for d in {2, 4, 6} m and several
c_r, with battery drain and crash mode on, under both readings of d the paper's text allows.

The paper uses d twice: Table 1 calls it the "characteristic size of the transition area" (the
width of the Eq. 8 cut-off), while Sec. 4 says "the distance between drones is d meters" and the
notation "R_ij and d are sensing range and desired distance". Fig. 3's text reads c_r as a
communication range ("with small c_r values, each UAV-node updates information from
neighboring UAVs independently"). ``fig3`` flies ``viragh_ctt`` (the ``paper`` preset, outer
noise N(0, 1)) under each reading (column ``reading``):

- ``transition width``: d is ``mission.slowdown`` (the ramp of the tracking term from 0 at the
  target radius R to full speed at R + d) and c_r the target radius ``mission.radius`` in
  {50, 200, 400} m (below the 500 m to the target, so the flock starts outside it); the preset's
  collision distance of 3 m;
- ``spacing``: d is the flock's preferred inter-drone distance, the equilibrium distance of the
  proposed scheme (its repulsion range ``controller.r0_rep``), and the drones start on a grid of
  spacing d; c_r is the communication range ``comms.range`` in {20, 50, 100} m; the collision
  distance is 1 m (a 1 kg quadcopter spans about 0.5 m; the preset's 3 m would put the d = 2 m
  grid in collision at t = 0).

Each in two flights: to a static target 500 m away, and after a target that "randomly changes
direction" (the paper's words for its battery runs: a random-waypoint target starting at the
flock, 0.5-2 m/s, in a 3 km square). Runs last 800 s, past the battery's endurance (about
710 s).

"Drones in flocking flight" at a record is the size of the largest cluster of airborne drones
(clusters: connected components within the communication range, ``metrics.graph``); it is
read over the flight, before the first battery landing, not after. The claim ("the number of
drones in flocking flight drastically decreases as d decreases") is judged per reading and
flight on the drones in flocking flight at the last record before the first landing: the
difference d = 2 m minus d = 6 m over the runs (all c_r pooled), with its 95 % interval.
Declared before the runs: reproduced if the interval lies below 0; refuted if it lies above 0
or within +-EQUIVALENCE drones (no decrease); not shown otherwise; not testable if a reading
has no flight to measure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis.stats import Estimate, difference, mean_interval
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    sweep_dir,
    sweep_table,
    write_table,
)
from skyflock.metrics.graph import graph_metrics
from skyflock.record import load_trajectory
from skyflock.sweep import Sweep
from skyflock.sweep.spec import Axis
from skyflock.viz.style import styled

MODES = {  # Fig. 3's flights: to a static target, and "randomly changed the direction"
    "static target": ("mission.target=[400.0, 300.0]",),
    "random directions": ('mission.kind="random_waypoint"', "mission.start=[0.0, 0.0]",
                          "mission.region_low=[-1500.0, -1500.0]",
                          "mission.region_high=[1500.0, 1500.0]", "mission.speed_min=0.5",
                          "mission.speed_max=2.0"),
}  # fmt: skip
D_VALUES = (2.0, 4.0, 6.0)  # m
READINGS = {  # reading -> (c_r values, config path of c_r, collision distance in m)
    "transition width": ((50.0, 200.0, 400.0), "mission.radius", 3.0),
    "spacing": ((20.0, 50.0, 100.0), "comms.range", 1.0),
}
EQUIVALENCE = 5.0  # drones: a difference whose interval lies within +-this is "no decrease"
FULL = {"d": D_VALUES, "c_r": {k: v[0] for k, v in READINGS.items()}, "replicates": 4,
        "duration": 800.0, "battery": ()}  # fmt: skip
QUICK = {"d": (2.0, 6.0), "c_r": {"transition width": (50.0,), "spacing": (20.0,)},
         "replicates": 2, "duration": 300.0,
         "battery": ("vehicle.battery_energy=25000", "vehicle.battery_reserve=0")}  # fmt: skip
D_STYLES = {2.0: "-", 4.0: "--", 6.0: ":"}


def d_axes(reading: str, d_values) -> tuple[Axis, ...]:
    """The axes that set d under a reading (zipped list axes for the spacing reading: the
    grid's side 10 d holds the 100 drones at spacing d)."""
    if reading == "transition width":
        return (Axis("mission.slowdown", "grid", tuple(d_values)),)
    return (Axis("controller.r0_rep", "list", tuple(d_values)),
            Axis("swarm.min_separation", "list", tuple(d_values)),
            Axis("swarm.extent", "list", tuple(10.0 * d for d in d_values)))  # fmt: skip


def sweep(reading: str, mode: str, s: dict) -> Sweep:
    _, path, collision = READINGS[reading]
    fixed = (*MODES[mode], *s["battery"], f"run.duration={s['duration']}",
             f"vehicle.collision_distance={collision}")  # fmt: skip
    if reading == "spacing":
        fixed = (*fixed, 'swarm.placement="grid"')
    axes = (*d_axes(reading, s["d"]), Axis(path, "grid", tuple(s["c_r"][reading])))
    seed = 3 + list(MODES).index(mode) + 10 * list(READINGS).index(reading)
    return Sweep("paper", fixed, axes, s["replicates"], seed, trajectories=True)


def d_column(reading: str) -> str:
    return "mission.slowdown" if reading == "transition width" else "controller.r0_rep"


def flight(traj) -> pd.DataFrame:
    """Per record: airborne drones and drones in flocking flight (the largest cluster of
    airborne drones within the communication range)."""
    graph = graph_metrics(traj)
    active = traj.active.values.sum(axis=1)
    flocking = np.where(active > 0, graph.largest_cluster.values, 0)
    return pd.DataFrame({"time_s": traj.time.values, "active": active, "flocking": flocking})


def run_row(curve: pd.DataFrame, row) -> dict:
    """The per-run columns: crashes and landings, the flight window (before the first battery
    landing) and the drones in flocking flight at its end and on average over it."""
    first = row.first_landing_s if np.isfinite(row.first_landing_s) else np.inf
    window = curve[curve.time_s < first]
    return {"crashed": row.crashed, "landed": row.landed, "first_landing_s": row.first_landing_s,
            "last_landing_s": row.last_landing_s, "collision_events": row.collision_events_total,
            "flight_end_s": float(window.time_s.iloc[-1]) if len(window) else np.nan,
            "active_flight_end": int(window.active.iloc[-1]) if len(window) else 0,
            "flocking_flight_end": int(window.flocking.iloc[-1]) if len(window) else 0,
            "flocking_flight_mean": float(window.flocking.mean()) if len(window) else np.nan,
            "min_distance_m": row.min_distance_run}  # fmt: skip


@experiment("fig3", "Drones in flocking flight against time for d in {2, 4, 6} m and several c_r "
                    "under both readings of d (Fig. 3)")  # fmt: skip
def fig3(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    runs, curves = [], []
    for k, (reading, mode) in enumerate((r, m) for r in READINGS for m in MODES):
        key = f"fig3_{k}"
        rows = sweep_table(out, key, sweep(reading, mode, s), quick, workers, scheduler)
        directory = sweep_dir(out, key, quick)
        path = READINGS[reading][1]
        for row in rows.itertuples():
            curve = flight(load_trajectory(directory / "trajectories" / f"{row.task_id}.nc"))
            ident = {
                "reading": reading,
                "mode": mode,
                "d_m": rows[d_column(reading)][row.Index],
                "c_r_m": rows[path][row.Index],
                "replicate": row.replicate,
            }
            curves.append(curve.assign(**ident))
            runs.append(ident | run_row(curve, row))
    data = pd.concat(curves, ignore_index=True)
    columns = ["reading", "mode", "d_m", "c_r_m", "replicate", "time_s", "active", "flocking"]
    flights = write_table(out, "fig3", "flight", data[columns])
    table = write_table(out, "fig3", "runs", pd.DataFrame(runs))
    save_figure(Result("fig3"), out, plot(pd.read_csv(flights), pd.read_csv(table), quick))
    return report(out, quick)


@styled
def plot(data: pd.DataFrame, runs: pd.DataFrame, quick: bool):
    """Per reading (rows): airborne (thin) and flocking (thick) drones over time, mean over
    runs, for each flight; and the drones in flocking flight at the end of the flight per d
    and c_r (mean with 95 % interval)."""
    fig, axes = figure(19.0, 13.0, 2, 3)
    for r, reading in enumerate(READINGS):
        for ax, mode in zip(axes[r][:2], MODES, strict=True):
            part = data[(data.reading == reading) & (data["mode"] == mode)]
            means = part.groupby(["d_m", "c_r_m", "time_s"], as_index=False)[
                ["active", "flocking"]].mean()  # fmt: skip
            for k, ((d, c_r), c) in enumerate(means.groupby(["d_m", "c_r_m"])):
                color = f"C{k}"
                ax.plot(c.time_s, c.flocking, D_STYLES.get(d, "-"), color=color, lw=2,
                        label=f"d = {d:g} m, c_r = {c_r:g} m")  # fmt: skip
                ax.plot(c.time_s, c.active, D_STYLES.get(d, "-"), color=color, lw=0.7)
            ax.set_xlabel("time (s)")
            ax.set_ylabel("drones (mean over runs)")
            ax.set_title(f"{reading} reading, {mode}" + (" (quick: small battery)" if quick
                                                          else ""), fontsize=10)  # fmt: skip
            ax.grid(alpha=0.3)
            if len(means):  # below the axes, never over the curves
                ax.plot([], [], "k-", lw=2, label="thick: in flocking flight (largest cluster)")
                ax.plot([], [], "k-", lw=0.7, label="thin: airborne")
                ax.legend(fontsize=6.5, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.14),
                          frameon=False)  # fmt: skip
        bars = axes[r][2]
        part = runs[runs.reading == reading]
        groups = list(part.groupby(["mode", "c_r_m"]))
        d_values = sorted(part.d_m.unique())
        width = 0.8 / max(len(groups), 1)
        for k, ((mode, c_r), g) in enumerate(groups):
            est = [mean_interval(g[g.d_m == d].flocking_flight_end) for d in d_values]
            mean = [e.value for e in est]
            err = [e.hi - e.value if np.isfinite(e.hi) else 0.0 for e in est]
            bars.bar(np.arange(len(d_values)) + (k - (len(groups) - 1) / 2) * width, mean, width,
                     yerr=err, capsize=2, label=f"{mode}, c_r = {c_r:g} m")  # fmt: skip
        bars.set_xticks(np.arange(len(d_values)), [f"d = {d:g} m" for d in d_values])
        bars.set_ylabel("in flocking flight before the first landing")
        bars.set_ylim(0, 135)
        bars.set_title(f"{reading}: {int(part.crashed.sum())} crashed of "
                       f"{100 * len(part)} drones in {len(part)} runs", fontsize=10)  # fmt: skip
        bars.grid(alpha=0.3)
        bars.legend(fontsize=6.5, ncol=2, loc="upper left")
    fig.tight_layout()
    return fig


def judge(est: Estimate) -> str:
    """The declared rule (module docstring) for the difference d = 2 m minus d = 6 m."""
    if not (np.isfinite(est.lo) and np.isfinite(est.hi)):
        return "not testable"
    if est.hi < 0:
        return "reproduced"
    if est.lo > 0 or (est.lo >= -EQUIVALENCE and est.hi <= EQUIVALENCE):
        return "refuted"
    return "not shown"


def _reading_text(runs: pd.DataFrame, reading: str) -> str:
    part = runs[runs.reading == reading]
    if not len(part):
        return f"{reading}: not testable (no runs)"
    lo_d, hi_d = part.d_m.min(), part.d_m.max()
    texts = []
    for mode, rows in part.groupby("mode", sort=False):
        by_d = ", ".join(f"{rows[rows.d_m == d].flocking_flight_end.mean():.0f}"
                         for d in sorted(rows.d_m.unique()))  # fmt: skip
        crashed = ", ".join(f"{int(rows[rows.d_m == d].crashed.sum())}"
                            for d in sorted(rows.d_m.unique()))  # fmt: skip
        est = difference(rows[rows.d_m == hi_d].flocking_flight_end,
                         rows[rows.d_m == lo_d].flocking_flight_end)  # fmt: skip
        cr = sorted(rows.c_r_m.unique())
        by_cr = ", ".join(f"{rows[rows.c_r_m == c].flocking_flight_end.mean():.0f}" for c in cr)
        texts.append(
            f"{mode}: in flocking flight at the end of the flight (before the first landing, "
            f"{rows.flight_end_s.min():.0f}-{rows.flight_end_s.max():.0f} s) "
            f"{by_d} drones for d = {', '.join(f'{d:g}' for d in sorted(rows.d_m.unique()))} m "
            f"(crashed in all runs: {crashed}), d = {lo_d:g} m minus d = {hi_d:g} m "
            f"{est.text('{:+.1f}', 'drones')}: {judge(est)}; by c_r = "
            f"{', '.join(f'{c:g}' for c in cr)} m: {by_cr}; landings "
            f"{rows.first_landing_s.min():.0f}-{rows.last_landing_s.max():.0f} s"
        )
    return f"{reading} reading ({part.replicate.max() + 1} seeds per point): " + "; ".join(texts)


def _contacts(runs: pd.DataFrame) -> str:
    """Whether the crashes came from contacts of two drones only: each collision event is a
    new contact of one pair, so disjoint pairs crash 2 drones per event, and a drone touching
    two others in one step makes crashed < 2 x events."""
    total = int(runs.crashed.sum())
    if not total:
        return "No drone crashed"
    events, pairs = int(runs.collision_events.sum()), runs.crashed == 2 * runs.collision_events
    if pairs.all():
        return (
            f"All {total} crashes come from {events} contacts of two drones (crashed = 2 x "
            "collision events in every run): no drone touched two others in one step"
        )
    return (
        f"{int((~pairs).sum())} of {len(runs)} runs had a drone touching two others in one "
        f"step (crashed is not 2 x collision events); {total} crashes, {events} contacts"
    )


def finding(runs: pd.DataFrame) -> str:
    return (
        "The paper: the number of drones in flocking flight drastically decreases as d "
        "decreases. Declared test (module docstring): d = 2 m minus d = 6 m in the drones in "
        "flocking flight before the first battery landing, reproduced if its 95 % interval "
        f"is below 0, refuted if above 0 or within ±{EQUIVALENCE:g} drones. Under the "
        "transition-width reading d only changes how sharply the flock brakes at the edge of "
        "the target area, so we expected no effect; under the spacing reading the drones fly "
        "d apart with the paper's noise. "
        + ". ".join([*(_reading_text(runs, reading) for reading in READINGS), _contacts(runs)])
        + "."
    )


@reporter("fig3")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "fig3", ("flight", "runs"))
    result.finding = finding(tables["runs"])
    return result
