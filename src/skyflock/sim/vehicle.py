"""Vehicle model: inertia and limits (DESIGN section 2, step 6).

v' = v + (dt/tau)(v_d - v_meas), then |v' - v| <= a_max*dt, then |v'| <= v_max.
Virágh et al. 2014, Bioinspir. Biomim. 9:025012 (first-order velocity tracking).
"""

from __future__ import annotations

import numpy as np

from skyflock.sim.jit import kernel


@kernel
def vehicle_step(vel, rate, command, active, dt, tau, a_max, v_max, out):
    """Write into ``out`` (N, D) every active agent's velocity after one step, before noise.

    vel: (N, D) true velocity; rate: (N, D) GPS velocity error, so the measured velocity
    is vel + rate; command: (N, D) held desired velocity. All in m/s.
    """
    n, dim = vel.shape
    gain = dt / tau
    limit = a_max * dt
    for i in range(n):
        if not active[i]:
            continue
        dv2 = 0.0
        for a in range(dim):
            d = gain * (command[i, a] - vel[i, a] - rate[i, a])
            out[i, a] = d
            dv2 += d * d
        scale = limit / np.sqrt(dv2) if dv2 > limit * limit else 1.0
        s2 = 0.0
        for a in range(dim):
            v = vel[i, a] + out[i, a] * scale
            out[i, a] = v
            s2 += v * v
        if s2 > v_max * v_max:
            shrink = v_max / np.sqrt(s2)
            for a in range(dim):
                out[i, a] *= shrink
