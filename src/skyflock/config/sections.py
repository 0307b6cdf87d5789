"""Section presets: named sets of vehicle and weather fields.

A scenario names one with ``vehicle.preset`` or ``weather.preset``; the preset fills the
fields of that section that the scenario does not give, so single fields can still be
overridden. The power constants follow Zeng, Xu and Zhang 2019 (IEEE Trans. Wireless
Commun. 18(4):2329-2345, Table I and Eq. 12); the weather values are skyflock's own
choices, documented in docs/model.md (section 14).
"""

from __future__ import annotations

import math
from typing import Any

GRAVITY = 9.81  # m/s^2


def rotary_wing_constants(
    weight: float,
    rotor_area: float,
    tip_speed: float,
    solidity: float,
    flat_plate_area: float,
    profile_drag: float = 0.012,
    induced_correction: float = 0.1,
    air_density: float = 1.225,
) -> dict[str, float]:
    """Power-model fields from the airframe (Zeng et al. 2019, Eq. 12 and Table I).

    P0 = delta/8 rho s A U_tip^3, P_i = (1 + k) W^1.5 / sqrt(2 rho A),
    v0 = sqrt(W / (2 rho A)), d0 = S_FP / (s A). weight W in N, areas in m^2, U_tip in m/s.
    """
    return {
        "profile_power": profile_drag / 8 * air_density * solidity * rotor_area * tip_speed**3,
        "induced_power": (1 + induced_correction)
        * weight**1.5
        / math.sqrt(2 * air_density * rotor_area),
        "tip_speed": tip_speed,
        "hover_induced_velocity": math.sqrt(weight / (2 * air_density * rotor_area)),
        "fuselage_drag_ratio": flat_plate_area / (solidity * rotor_area),
        "air_density": air_density,
        "rotor_solidity": solidity,
        "rotor_area": rotor_area,
    }


# A 3S 2200 mAh pack: 11.1 V * 2.2 Ah * 3600 s/h
QUAD_BATTERY = 11.1 * 2.2 * 3600.0  # J

VEHICLE_PRESETS: dict[str, dict[str, Any]] = {
    # Zeng et al.'s published constants (W = 20 N, R = 0.4 m, Omega = 300 rad/s); the
    # battery (100 Wh) is skyflock's choice, as the paper gives none.
    "zeng2019": {
        "power_model": "rotary_wing",
        "profile_power": 79.86,
        "induced_power": 88.63,
        "tip_speed": 120.0,
        "hover_induced_velocity": 4.03,
        "fuselage_drag_ratio": 0.6,
        "air_density": 1.225,
        "rotor_solidity": 0.05,
        "rotor_area": 0.503,
        "efficiency": 1.0,
        "battery_energy": 3.6e5,
        "battery_reserve": 0.0,
    },
    # A 1 kg quadcopter: four 0.12 m rotors, tip speed 84 m/s, solidity 0.1, flat-plate
    # area 0.01 m^2, 70 % battery-to-shaft efficiency, a 3S 2200 mAh pack, 20 % reserve.
    "quad_1kg": {
        "power_model": "rotary_wing",
        **rotary_wing_constants(
            weight=1.0 * GRAVITY,
            rotor_area=4 * math.pi * 0.12**2,
            tip_speed=84.0,
            solidity=0.1,
            flat_plate_area=0.01,
        ),
        "efficiency": 0.7,
        "battery_energy": QUAD_BATTERY,
        "battery_reserve": 0.2 * QUAD_BATTERY,
    },
}

WEATHER_PRESETS: dict[str, dict[str, Any]] = {
    "calm": {"wind_speed": 0.0, "turbulence": "none"},
    "breeze": {"wind_speed": 3.0, "turbulence": "dryden", "outer_noise_extra": 0.05},
    "windy": {"wind_speed": 8.0, "turbulence": "dryden", "outer_noise_extra": 0.2,
              "gps_noise_extra": 0.002, "link_loss": 0.02},
    "storm": {"wind_speed": 15.0, "turbulence": "dryden", "turbulence_scale": 1.5,
              "outer_noise_extra": 1.0, "gps_noise_extra": 0.01, "link_loss": 0.1},
    "rain": {"wind_speed": 4.0, "turbulence": "dryden", "outer_noise_extra": 0.3,
             "gps_noise_extra": 0.01, "link_loss": 0.15},
}  # fmt: skip

SECTION_PRESETS = {"vehicle": VEHICLE_PRESETS, "weather": WEATHER_PRESETS}

DESCRIPTIONS = {
    "zeng2019": "vehicle: Zeng, Xu and Zhang 2019 rotary-wing power constants, 100 Wh battery",
    "quad_1kg": "vehicle: 1 kg quadcopter scaled from mass and rotor area, 3S 2200 mAh",
    "calm": "weather: no wind, no gusts",
    "breeze": "weather: 3 m/s wind with Dryden gusts",
    "windy": "weather: 8 m/s wind, gusts, a little sensor and link degradation",
    "storm": "weather: 15 m/s wind, 1.5x gusts, strong outer noise, 10 % extra link loss",
    "rain": "weather: 4 m/s wind, gusts, sensor noise and 15 % extra link loss",
}


def expand_section_presets(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with each named section preset filling the fields its section lacks.

    Unknown preset names are left for the schema to reject.
    """
    out = dict(data)
    for section, presets in SECTION_PRESETS.items():
        raw = out.get(section)
        if isinstance(raw, dict) and raw.get("preset") in presets:
            out[section] = {**presets[raw["preset"]], **raw}
    return out
