"""Vehicle model: inertia and limits (DESIGN section 2, step 6).

v' = v + (dt/tau)(v_d - v_meas), then |v' - v| <= a_max*dt, then |v'| <= v_max.
Virágh et al. 2014, Bioinspir. Biomim. 9:025012 (first-order velocity tracking).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def vehicle_update(v, v_meas, v_des, dt, tau, a_max, v_max, out):
    """Write into ``out`` (D,) the velocity after one step, in m/s; before outer noise."""
    dim = v.shape[0]
    dv2 = 0.0
    for a in range(dim):
        out[a] = (dt / tau) * (v_des[a] - v_meas[a])
        dv2 += out[a] * out[a]
    dv = np.sqrt(dv2)
    scale = a_max * dt / dv if dv > a_max * dt else 1.0
    s2 = 0.0
    for a in range(dim):
        out[a] = v[a] + out[a] * scale
        s2 += out[a] * out[a]
    speed = np.sqrt(s2)
    if speed > v_max:
        for a in range(dim):
            out[a] *= v_max / speed
