"""The paper's Fig. 3: active drones against time.

``fig3`` runs the ``paper`` preset (``viragh_ctt``, the proposed collective target tracking) for
d in {2, 4, 6} m (the transition width of the tracking term's cut-off) and several target
sizes c_r, with battery drain and crash mode on, as a sweep, in two flights: to a static
target 500 m away (the preset's is 1.8 km, 900 s at v0 = 2 m/s, beyond the battery's
endurance of about 720 s; d only acts near the target, so the flock has to get there; the
radii c_r = 50, 200, 400 m stay below 500 m so that the flock starts outside the target
area), and after a target that "randomly changes direction" (the paper's words for its
battery runs: a random-waypoint target starting at the flock, 0.5-2 m/s, in a 3 km square).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    save_figure,
    save_table,
    sweep_dir,
    sweep_table,
)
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
D_STYLES = {2.0: "-", 4.0: "--", 6.0: ":"}


@styled
def plot_fig3(data: pd.DataFrame, rows: pd.DataFrame, quick: bool):
    """Active drones over time (mean over runs; inset: the battery landings) for each flight
    mode, and the crashed drones per run against d for each c_r and mode."""
    fig, axes = figure(19.0, 5.0, 1, 3)
    for ax, mode in zip(axes[0][:2], MODES, strict=True):
        zoom = ax.inset_axes([0.08, 0.12, 0.38, 0.45])
        part = data[data["mode"] == mode]
        means = part.groupby(["d_m", "c_r_m", "time_s"], as_index=False)["active"].mean()
        for (d, c_r), curve in means.groupby(["d_m", "c_r_m"]):
            for target in (ax, zoom):
                target.plot(curve["time_s"], curve["active"], D_STYLES[d],
                            label=f"d = {d:g} m, c_r = {c_r:g} m")  # fmt: skip
        half = means[means.active < 0.5 * means.active.max()].time_s
        if len(half):
            zoom.set_xlim(half.min() - 20, half.min() + 20)
        zoom.set_title("battery landings", fontsize=9)
        zoom.tick_params(labelsize=8)
        zoom.grid(alpha=0.3)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("active drones (mean over runs)")
        ax.set_title(f"viragh_ctt, {mode}" + (" (quick: small battery)" if quick else ""))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center right")
    bars = axes[0][2]
    crashes = rows.groupby(["mode", "mission.radius", "mission.slowdown"])["crashed"].mean()
    crashes = crashes.unstack([0, 1])
    width = 0.8 / max(len(crashes.columns), 1)
    for k, (mode, c_r) in enumerate(crashes.columns):
        bars.bar(np.arange(len(crashes)) + (k - (len(crashes.columns) - 1) / 2) * width,
                 crashes[(mode, c_r)], width, label=f"{mode}, c_r = {c_r:g} m")  # fmt: skip
    bars.set_xticks(np.arange(len(crashes)), [f"d = {d:g} m" for d in crashes.index])
    bars.set_ylabel("crashed drones per run (mean)")
    bars.set_title(f"{int(rows.crashed.sum())} crashed drones in {len(rows)} runs")
    bars.grid(alpha=0.3)
    bars.legend(fontsize=7)
    fig.tight_layout()
    return fig


@experiment("fig3", "Active drones against time for d in {2, 4, 6} m and several c_r (Fig. 3)")
def fig3(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    radii = (50.0, 400.0) if quick else (50.0, 200.0, 400.0)  # m; the start stays outside
    small = ("run.duration=300", "vehicle.battery_energy=25000", "vehicle.battery_reserve=0")
    common = small if quick else ("run.duration=1200",)
    axes = (Axis("mission.slowdown", "grid", (2.0, 4.0, 6.0)),
            Axis("mission.radius", "grid", radii))  # fmt: skip
    result = Result("fig3")
    tables, curves = [], []
    for k, (mode, extra) in enumerate(MODES.items()):
        sweep = Sweep("paper", (*extra, *common), axes, 1 if quick else 3, 3 + k,
                      trajectories=True)  # fmt: skip
        rows = sweep_table(out, f"fig3_{k}", sweep, quick, workers, scheduler)
        directory = sweep_dir(out, f"fig3_{k}", quick)
        for _, row in rows.iterrows():
            traj = load_trajectory(directory / "trajectories" / f"{row.task_id}.nc")
            curves.append(pd.DataFrame({"mode": mode, "d_m": row["mission.slowdown"],
                                        "c_r_m": row["mission.radius"],
                                        "replicate": row.replicate, "time_s": traj.time.values,
                                        "active": traj.active.values.sum(axis=1)}))  # fmt: skip
        tables.append(rows.assign(mode=mode))
    rows = pd.concat(tables, ignore_index=True)
    data = pd.concat(curves, ignore_index=True)
    save_table(result, out, "active", data)
    keep = ["mode", "mission.slowdown", "mission.radius", "replicate", "crashed", "landed",
            "active_end", "last_landing_s", "collision_events_total", "n_clusters",
            "min_distance_run", "tracking_error_m"]  # fmt: skip
    save_table(result, out, "runs", rows[[c for c in keep if c in rows]])
    save_figure(result, out, plot_fig3(data, rows, quick))
    result.finding = fig3_finding(rows)
    return result


def fig3_finding(rows: pd.DataFrame) -> str:
    """What d is expected to change, and what the crash and landing columns show."""
    by_d = rows.groupby("mission.slowdown")["crashed"].sum()
    by_mode = rows.groupby("mode")["crashed"].sum()
    by_size = rows.groupby("mission.radius")["crashed"].sum()
    drones = int(rows.active_end.sum() + rows.landed.sum() + rows.crashed.sum())
    d_effect = by_d.get(2.0, 0) > by_d.get(6.0, 0) + len(rows) / 3
    return (
        "Under our reading d is the width of the band where the tracking term ramps from 0 (at "
        "the target radius c_r = R) to its full speed, so d in {2, 4, 6} m only changes how "
        "sharply a flock about 100 m across brakes at the edge of the target area: we expect "
        "at most a few crashes more for the sharpest stop and no change in endurance, which the "
        "hover power sets. Measured: "
        f"{int(rows.crashed.sum())} of {drones} drones crashed in {len(rows)} runs: "
        f"{', '.join(f'{int(by_d.get(d, 0))}' for d in (2.0, 4.0, 6.0))} for d = 2, 4, 6 m; "
        f"{', '.join(f'{int(v)}' for v in by_size.values)} for c_r = "
        f"{', '.join(f'{r:g}' for r in by_size.index)} m; "
        f"{', '.join(f'{int(by_mode.get(m, 0))} with {m}' for m in MODES)}. The last drone "
        f"lands between {rows.last_landing_s.min():.0f} and {rows.last_landing_s.max():.0f} s "
        "(the battery). The paper reports that the number of flying drones falls drastically "
        "as d decreases; "
        + ("we see that." if d_effect else
           "we do not see that: crashes are rare, and the battery, not d, ends the flight.")
    )  # fmt: skip
