"""Shared response curves of the velocity-based flocking models."""

from __future__ import annotations

import numpy as np

from skyflock.sim.jit import kernel


@kernel(inline="always")
def braking_curve(r, a, p):
    """D(r, a, p): the largest speed from which one can stop within distance r, in m/s.

    0 for r <= 0; r*p for 0 < r < a/p^2; sqrt(2*a*r - a^2/p^2) beyond (continuous at a/p^2).
    Vásárhelyi et al. 2018, Sci. Robot. 3:eaat3536, Eq. 4. r in m, a in m/s^2, p in 1/s.
    """
    if r <= 0.0:
        return 0.0
    if r * p * p < a:
        return r * p
    return np.sqrt(2.0 * a * r - a * a / (p * p))


@kernel
def smooth_cutoff(x, radius, width):
    """s(x, R, d): 0 for x <= R, (1 - cos(pi (x - R)/d))/2 on (R, R + d), 1 beyond.

    The paper's Eq. 8 with its phase corrected (DESIGN section 1): continuous and C^1.
    """
    if x <= radius:
        return 0.0
    if x >= radius + width:
        return 1.0
    return 0.5 * (1.0 - np.cos(np.pi * (x - radius) / width))
