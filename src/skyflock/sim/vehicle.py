"""Vehicle model: inertia, integral action and limits (DESIGN section 2, step 6).

a = (v_d - v_meas)/tau + I, clamped to |a| <= a_max; v' = v + a dt, then |v'| <= v_max.
The integral I <- I + k_i (v_d - v_meas) dt is clamped to |I| <= a_max (anti-windup); with
k_i = 0 it stays 0 and this is Virágh et al. 2014's first-order velocity tracking
(Bioinspir. Biomim. 9:025012).

In the classic mode (``run.mode = "classic"``, Vicsek et al. 1995) tau = dt and there are no
limits and no integral: the agent flies its desired velocity from the next step on.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.sim.state import Var

STATE = (Var("integ", ("N", "D"), np.float64, 0.0, "m/s^2, integral action of the velocity loop"),)


class Vehicle(NamedTuple):
    """Parameters of the vehicle stage, SI units."""

    dt: float  # s, integration step
    tau: float  # s, velocity time constant (dt in the classic mode)
    a_max: float  # m/s^2, acceleration limit (inf in the classic mode)
    v_max: float  # m/s, airframe speed limit (inf in the classic mode)
    k_i: float  # 1/s^2, integral gain of the velocity loop (0 in the classic mode)


def params(sc: Scenario) -> Vehicle:
    """The :class:`Vehicle` of a scenario."""
    dt, v = sc.run.dt, sc.vehicle
    classic = sc.run.mode == "classic"  # tau = dt: v' = v_d in one step; no limits
    return Vehicle(
        dt=dt,
        tau=dt if classic else v.tau,
        a_max=np.inf if classic else v.a_max,
        v_max=np.inf if classic else v.v_max,
        k_i=0.0 if classic else v.integral_gain,
    )


@kernel(inline="always")
def shrink(s2, limit):
    """The factor that scales a vector of squared length s2 down to length ``limit`` (1.0
    when it is not longer). Scalars only: an inlined helper that takes arrays costs their
    reference counting at every agent."""
    return limit / np.sqrt(s2) if s2 > limit * limit else 1.0


@kernel
def vehicle_step(p, st):
    """Stage: every active agent's velocity after one step, before wind and noise.

    Reads st.vel (N, D) true velocity, st.own_rate (N, D) its GPS velocity error (the
    measured velocity is their sum) and st.command (N, D) the held desired velocity, all in
    m/s; writes st.new_vel (N, D) in m/s and updates the integral st.integ (N, D) in m/s^2.
    ``p``: :class:`Vehicle`.
    """
    accelerate(p, st.active, st.vel, st.own_rate, st.command, st.integ, st.new_vel)


@kernel
def accelerate(p, active, vel, rate, command, integ, out):
    """:func:`vehicle_step` on the arrays it reads and writes (what the time loop calls: a
    call that passes the whole State costs ~0.3 us, numba passes each of its ~30 arrays)."""
    n, dim = vel.shape
    for i in range(n):
        if not active[i]:
            continue
        s2 = 0.0
        for a in range(dim):
            err = command[i, a] - vel[i, a] - rate[i, a]
            out[i, a] = err / p.tau + integ[i, a]  # acceleration, m/s^2
            s2 += out[i, a] * out[i, a]
            if p.k_i > 0.0:
                integ[i, a] += p.k_i * err * p.dt
        f = shrink(s2, p.a_max)
        if p.k_i > 0.0:
            s2 = 0.0
            for a in range(dim):
                s2 += integ[i, a] * integ[i, a]
            g = shrink(s2, p.a_max)
            for a in range(dim):
                integ[i, a] *= g
        s2 = 0.0
        for a in range(dim):
            out[i, a] = vel[i, a] + (out[i, a] * f) * p.dt
            s2 += out[i, a] * out[i, a]
        f = shrink(s2, p.v_max)
        for a in range(dim):
            out[i, a] *= f
