"""Battery drain by the rotary-wing power model (DESIGN section 2, step 10).

P(V) = P0 (1 + 3 V^2 / U_tip^2) + P_i (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^(1/2)
       + 1/2 d0 rho s A V^3,

with V the airspeed (m/s) and P in W: Zeng, Xu and Zhang 2019, IEEE Trans. Wireless Commun.
18(4):2329-2345, Eq. 12. The battery loses P(|v - w|) dt / efficiency per step; a drone
whose energy reaches its reserve lands: it becomes inactive with zero velocity.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.record.recording import BATTERY, CRASH  # noqa: F401 (State.off_cause codes)
from skyflock.sim.state import Var

STATE = (
    Var("battery", ("N",), np.float64, None, "J, energy left (inf without a power model)",
        record="battery", stage="power"),
    Var("off_time", ("N",), np.float64, np.nan, "s, when the drone left the flock (NaN: "
        "still flying)"),
    Var("off_cause", ("N",), np.int64, 0, "why: record.recording FLYING, BATTERY or CRASH"),
)  # fmt: skip


def initial_values(sc: Scenario, model, z, made) -> dict[str, np.ndarray]:
    """Full batteries (inf without a power model)."""
    full = np.inf if model.power is None else sc.vehicle.battery_energy
    return {"battery": np.full(z.N, full)}


class Power(NamedTuple):
    """Parameters of the battery stage: the rotary-wing power model, SI units."""

    dt: float  # s, integration step
    profile: float  # W, P0: blade profile power in hover
    induced: float  # W, P_i: induced power in hover
    tip_speed: float  # m/s, U_tip
    v_hover: float  # m/s, v0: mean rotor induced velocity in hover
    parasite: float  # kg/m, d0 rho s A / 2
    efficiency: float  # battery-to-propulsion
    reserve: float  # J, battery level at which a drone lands


def params(sc: Scenario) -> Power | None:
    """The :class:`Power` of a scenario; None (no drain) without a power model."""
    v = sc.vehicle
    if v.power_model != "rotary_wing":
        return None
    return Power(
        dt=sc.run.dt,
        profile=v.profile_power,
        induced=v.induced_power,
        tip_speed=v.tip_speed,
        v_hover=v.hover_induced_velocity,
        parasite=0.5 * v.fuselage_drag_ratio * v.air_density * v.rotor_solidity * v.rotor_area,
        efficiency=v.efficiency,
        reserve=v.battery_reserve,
    )


@kernel(inline="always")
def rotor_power(speed, p0, p_i, tip_speed, v0, parasite):
    """P(V) in W for airspeed ``speed`` (m/s); ``parasite`` = d0 rho s A / 2 (kg/m)."""
    v2 = speed * speed
    blade = p0 * (1.0 + 3.0 * v2 / (tip_speed * tip_speed))
    ratio = v2 / (2.0 * v0 * v0)
    induced = p_i * np.sqrt(np.sqrt(1.0 + ratio * ratio) - ratio)
    return blade + induced + parasite * v2 * speed


@kernel
def deactivate(st, i, t, cause):
    """Take agent i out of the flock at time t (s): inactive, at rest, cause recorded."""
    st.active[i] = False
    st.off_time[i] = t
    st.off_cause[i] = cause
    for a in range(st.vel.shape[1]):
        st.vel[i, a] = 0.0
        st.new_vel[i, a] = 0.0


@kernel
def drain(p, st, k):
    """Stage of step k: battery drain of every active agent; those at their reserve land
    at the end of the step, t = (k + 1) dt. ``p``: :class:`Power`.

    The airspeed is |v - w| with v the velocity flown during the step (st.vel, before the
    update) and w the wind there (st.wind, zero without wind); st.battery (N,) is in J.
    """
    n, dim = st.vel.shape
    t_end = (k + 1) * p.dt
    for i in range(n):
        if not st.active[i]:
            continue
        v2 = 0.0
        for a in range(dim):
            v2 += (st.vel[i, a] - st.wind[i, a]) ** 2
        power = rotor_power(np.sqrt(v2), p.profile, p.induced, p.tip_speed, p.v_hover,
                            p.parasite)  # fmt: skip
        st.battery[i] -= power * p.dt / p.efficiency
        if st.battery[i] <= p.reserve:
            deactivate(st, i, t_end, BATTERY)
