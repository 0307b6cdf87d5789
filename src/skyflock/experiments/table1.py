"""The paper's Table 1: each entry next to the value the ``paper`` preset uses and how it is
read."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from skyflock.config import load_scenario
from skyflock.experiments.framework import Result, experiment, save_table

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
    result = Result("table1")
    save_table(result, out, "parameters", pd.DataFrame(rows))
    result.finding = (
        "Every Table 1 entry maps to one configuration key; B_d and the unit of "
        "E cannot be used as printed (see the interpretation column)."
    )
    return result
