"""Vehicle model: inertia, integral action and limits (DESIGN section 2, step 6).

a = (v_d - v_meas)/tau + I, clamped to |a| <= a_max; v' = v + a dt, then |v'| <= v_max.
The integral I <- I + k_i (v_d - v_meas) dt is clamped to |I| <= a_max (anti-windup); with
k_i = 0 it stays 0 and this is Virágh et al. 2014's first-order velocity tracking
(Bioinspir. Biomim. 9:025012).
"""

from __future__ import annotations

import numpy as np

from skyflock.geometry.jit import kernel


@kernel(inline="always")
def clamp_norm(vec, i, limit):
    """Scale row i of ``vec`` down to length ``limit`` if it is longer."""
    s2 = 0.0
    for a in range(vec.shape[1]):
        s2 += vec[i, a] * vec[i, a]
    if s2 > limit * limit:
        shrink = limit / np.sqrt(s2)
        for a in range(vec.shape[1]):
            vec[i, a] *= shrink


@kernel
def vehicle_step(vel, rate, command, active, dt, tau, a_max, v_max, integ, k_i, out):
    """Write into ``out`` (N, D) every active agent's velocity after one step, before wind
    and noise; update the integral ``integ`` (N, D) in m/s^2.

    vel: (N, D) true velocity; rate: (N, D) GPS velocity error, so the measured velocity
    is vel + rate; command: (N, D) held desired velocity. All in m/s; k_i in 1/s^2.
    """
    n, dim = vel.shape
    for i in range(n):
        if not active[i]:
            continue
        for a in range(dim):
            err = command[i, a] - vel[i, a] - rate[i, a]
            out[i, a] = err / tau + integ[i, a]  # acceleration, m/s^2
            if k_i > 0.0:
                integ[i, a] += k_i * err * dt
        clamp_norm(out, i, a_max)
        if k_i > 0.0:
            clamp_norm(integ, i, a_max)
        for a in range(dim):
            out[i, a] = vel[i, a] + out[i, a] * dt
        clamp_norm(out, i, v_max)
