"""The paper's Table 1 (the ``paper`` preset) and Fig. 3 (active drones against time).

``table1`` prints each Table 1 entry next to the value the ``paper`` preset uses and how it is
read. ``fig3`` runs the preset for d in {2, 4, 6} m (the transition width of the smooth
cut-off) and several target sizes c_r, with battery drain and crash mode on, as a sweep.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.config import load_scenario
from skyflock.experiments.base import (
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

TABLE1 = [
    ("N", "Number of drones", "100", "swarm.count", "as given"),
    ("B_d", "Initial energy (J)", "0.5", "vehicle.battery_energy",
     "0.5 J lasts 3 ms at real power, so the quad_1kg battery (3S 2200 mAh, 20 % reserve) is used"),
    ("m", "Drone weight (kg)", "1", "vehicle.preset", "quad_1kg: power constants derived for 1 kg"),
    ("v0", "Preferred velocity far from the target (m/s)", "2", "controller.v_flock",
     "Vasarhelyi self-propulsion and target-seeking speed"),
    ("c_r", "Characteristic size of the target area (km)", "[0, 5]", "mission.radius",
     "target radius R of the cut-off s(x, R, d); 100 m by default, swept in fig3"),
    ("d", 'Size of the "transition" area (m)', "{2, 4, 6}", "mission.slowdown",
     "width of the cut-off (DESIGN section 1); 4 m by default, swept in fig3"),
    ("E", "Gaussian outer noise (m^2/s^2)", "N(0, 1)", "noise.outer",
     "velocity diffusion of strength 1 m^2/s^3 (the paper's unit reads as a typo)"),
]  # fmt: skip


def _value(sc, path: str) -> str:
    section, key = path.split(".")
    return str(getattr(getattr(sc, section), key))


@experiment("table1", "The paper's Table 1 next to the values of the paper preset")
def table1(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    sc = load_scenario("paper")
    rows = [{"symbol": s, "description": d, "paper": p, "skyflock key": k,
             "skyflock value": _value(sc, k), "interpretation": i}
            for s, d, p, k, i in TABLE1]  # fmt: skip
    rows.append({"symbol": "-", "description": "battery energy actually used (J)",
                 "paper": "0.5", "skyflock key": "vehicle.battery_energy",
                 "skyflock value": f"{sc.vehicle.battery_energy:.0f}",
                 "interpretation": f"reserve {sc.vehicle.battery_reserve:.0f} J"})  # fmt: skip
    result = Result("table1")
    save_table(result, out, "parameters", pd.DataFrame(rows))
    result.finding = (
        "Every Table 1 entry maps to one configuration key; B_d and the unit of "
        "E cannot be used as printed (see the interpretation column)."
    )
    return result


@experiment("fig3", "Active drones against time for d in {2, 4, 6} m and several c_r (Fig. 3)")
def fig3(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    radii = (50.0, 500.0) if quick else (50.0, 200.0, 1000.0)
    fixed = ("run.duration=1200",) if not quick else ("run.duration=300",
                                                      "vehicle.battery_energy=25000",
                                                      "vehicle.battery_reserve=0")  # fmt: skip
    sweep = Sweep("paper", fixed, (Axis("mission.slowdown", "grid", (2.0, 4.0, 6.0)),
                                   Axis("mission.radius", "grid", radii)), 1, 3,
                  trajectories=True)  # fmt: skip
    result = Result("fig3")
    rows = sweep_table(out, "fig3", sweep, quick, workers, scheduler)
    directory = sweep_dir(out, "fig3", quick)
    curves = []
    for _, row in rows.iterrows():
        traj = load_trajectory(directory / "trajectories" / f"{row.task_id}.nc")
        curves.append(pd.DataFrame({"d_m": row["mission.slowdown"],
                                    "c_r_m": row["mission.radius"],
                                    "time_s": traj.time.values,
                                    "active": traj.active.values.sum(axis=1)}))  # fmt: skip
    data = pd.concat(curves, ignore_index=True)
    save_table(result, out, "active", data)
    fig, ax = figure()
    styles = {2.0: "-", 4.0: "--", 6.0: ":"}
    for (d, c_r), part in data.groupby(["d_m", "c_r_m"]):
        ax.plot(part["time_s"], part["active"], styles[d], label=f"d = {d:g} m, c_r = {c_r:g} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("active drones")
    ax.set_title("paper preset: battery drain and crashes" + (" (quick: small battery)"
                                                              if quick else ""))  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    save_figure(result, out, fig)
    crashed = rows.groupby("mission.slowdown")["crashed"].mean()
    last = data.groupby(["d_m", "c_r_m"]).apply(lambda p: p.active.iloc[-1], include_groups=False)
    result.finding = (
        f"Mean crashes per run for d = 2, 4, 6 m: "
        f"{', '.join(f'{crashed.get(d, np.nan):.1f}' for d in (2.0, 4.0, 6.0))}; drones "
        f"flying at the end: {int(last.min())}-{int(last.max())}. The paper reports that the "
        f"number of flying drones falls drastically as d decreases; "
        + ("we see that." if crashed.get(2.0, 0) > crashed.get(6.0, 0) + 1 else
           "we do not see a clear trend with d here.")
    )  # fmt: skip
    return result
