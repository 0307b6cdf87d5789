"""Shared response curves of the velocity-based flocking models."""

from __future__ import annotations

import numpy as np

from skyflock.geometry.jit import kernel
from skyflock.geometry.layout import TARGET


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


TINY = 1e-9  # m/s or m: below this a heading is undefined and self-propulsion is 0


@kernel(inline="always")
def self_propulsion(own_pos, own_vel, speed, mission, out):
    """Write speed * (unit heading) into out (D,) and return the preferred speed (m/s).

    The heading is the agent's own velocity, or the direction to the mission target
    (mission[3:3+D]) when there is one; near a target the speed is shaped by the cut-off
    s(x, R, d) with R = mission[1], d = mission[2] (Vásárhelyi et al. 2018's target seeking).
    """
    dim = own_pos.shape[0]
    norm2 = 0.0
    for k in range(dim):
        out[k] = mission[3 + k] - own_pos[k] if mission[0] == TARGET else own_vel[k]
        norm2 += out[k] * out[k]
    norm = np.sqrt(norm2)
    if mission[0] == TARGET:
        speed *= smooth_cutoff(norm, mission[1], mission[2])
    for k in range(dim):
        out[k] = speed * out[k] / norm if norm > TINY else 0.0
    return speed


@kernel(inline="always")
def cap_speed(out, limit):
    """Scale the vector out (D,) down to |out| <= limit (m/s)."""
    speed2 = 0.0
    for k in range(out.shape[0]):
        speed2 += out[k] * out[k]
    if speed2 > limit * limit:
        scale = limit / np.sqrt(speed2)
        for k in range(out.shape[0]):
            out[k] *= scale
