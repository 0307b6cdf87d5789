"""The paper's Table 1: each entry next to the value the ``paper`` preset uses and how it is
read, and the preset as shipped flown once (does it complete its mission?)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.config import load_scenario
from skyflock.experiments.framework import Result, experiment, read_tables, reporter, write_table

TABLE1 = [
    ("N", "Number of drones", "100", "swarm.count", "as given"),
    ("B_d", "Initial energy (J)", "0.5", "vehicle.battery_energy",
     "0.5 J lasts 3 ms at real power, so the quad_1kg battery (3S 2200 mAh, 20 % reserve) is used"),
    ("m", "Drone weight (kg)", "1", "vehicle.preset", "quad_1kg: power constants derived for 1 kg"),
    ("v0", "Preferred velocity far from the target (m/s)", "2",
     "controller.tracking_weight*controller.v_flock",
     "viragh_ctt tracking speed far from the target: beta * v_flock, beta = 0.5 (Fig. 2)"),
    ("alpha, beta", "Weights of the velocity components (Fig. 2)", "0.5, 0.5",
     "controller.alignment_weight,controller.tracking_weight",
     "viragh_ctt friction (alignment) and tracking weights"),
    ("c_r", "Characteristic size of the target area (km)", "[0, 5]", "mission.radius",
     "target radius R of the cut-off s(x, R, d); 100 m by default, swept in fig3"),
    ("d", 'Size of the "transition" area (m)', "{2, 4, 6}", "mission.slowdown",
     "width of the cut-off (DESIGN section 1); 4 m by default, swept in fig3"),
    ("E", "Gaussian outer noise (m^2/s^2)", "N(0, 1)", "noise.outer",
     "velocity diffusion of strength 1 m^2/s^3 (the paper's unit reads as a typo)"),
]  # fmt: skip


def _value(sc, path: str) -> str:
    """The value at ``section.key``; ``a*b`` multiplies two, ``a,b`` lists them."""
    if "," in path:
        return ", ".join(_value(sc, p) for p in path.split(","))
    if "*" in path:
        return str(math.prod(float(_value(sc, p)) for p in path.split("*")))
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
    write_table(out, "table1", "parameters", pd.DataFrame(rows))
    write_table(out, "table1", "mission", mission(sc))
    return report(out, quick)


def mission(sc) -> pd.DataFrame:
    """The ``paper`` preset as shipped (seed 0): does Table 1's system complete its mission?
    Arrival of the centroid within R + d, the centroid's mean speed until then (m/s), and
    every column that says whether the flock held (collisions, clusters, drones flying,
    energy left above the reserve)."""
    from skyflock import simulate
    from skyflock.metrics import summary

    m = summary(simulate(sc))
    reach = float(np.hypot(*sc.mission.target)) - sc.mission.radius - sc.mission.slowdown
    return pd.DataFrame([{
        "target_distance_m": float(np.hypot(*sc.mission.target)), "duration_s": sc.run.duration,
        "arrival_s": m["centroid_arrival_s"], "centroid_speed_m_s": reach / m["centroid_arrival_s"],
        "collision_events": m["collision_events_total"], "n_clusters": m["n_clusters"],
        "active_end": m["active_end"], "landed": m["landed"],
        "energy_left_J": m["energy_left_mean_J"]}])  # fmt: skip


@reporter("table1")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "table1", ("parameters", "mission"), figures=())
    m = tables["mission"].iloc[0]
    flew = (
        f"`skyflock run paper` (seed 0) reaches its target {m.target_distance_m:.0f} m away "
        f"after {m.arrival_s:.0f} s (the centroid at {m.centroid_speed_m_s:.2f} m/s on "
        f"average, against v0 = 2 m/s: the delayed neighbours drag, docs/model.md section "
        f"9e) with {int(m.collision_events)} collision events, {m.n_clusters:.2f} clusters over "
        f"the last third, {int(m.active_end)} of 100 drones flying at {m.duration_s:.0f} s and "
        f"{m.energy_left_J:.0f} J per drone left above the reserve"
    )
    if not (np.isfinite(m.arrival_s) and m.collision_events == 0 and m.n_clusters == 1):
        flew += " - the mission is NOT completed as one collision-free flock"
    result.finding = (
        "Every Table 1 entry maps to one configuration key; B_d and the unit of "
        f"E cannot be used as printed (see the interpretation column). {flew}."
    )
    return result
