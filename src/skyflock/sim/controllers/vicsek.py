"""Vicsek et al. 1995 (Phys. Rev. Lett. 75:1226) in the realistic agent model.

theta_i = arg( v_i + sum_j v_j ) + xi_i,   xi_i uniform on [-eta/2, eta/2],   v_d = v0 (cos, sin)

The mean is over the received neighbours and the agent itself (headings as unit vectors).
In 3-D the noise turns the heading about the vertical axis and the vertical component of the
mean heading is kept (a documented simplification). The noise is a counter-based draw on
(the controller's key, refresh index, agent) from the kernel context, independent of
threads. The classic discrete model is this kernel with ``run.mode = "classic"``
(velocity = command, no delay or noise sources) in a periodic box; see docs/model.md
section 9d.
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import Vicsek
from skyflock.geometry.jit import kernel
from skyflock.geometry.rngkernel import hash_uniform

V0, ETA = range(2)
REFRESH, AGENT, KEY = range(3)  # the kernel context ``ctx`` (controllers.base)


def pack(cfg: Vicsek) -> np.ndarray:
    """Parameter vector in the kernel's index order."""
    return np.array([cfg.v0, cfg.eta], dtype=np.float64)


@kernel(inline="always")
def desired_velocity(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s of one agent; see the module docstring."""
    dim = own_pos.shape[0]
    for k in range(dim):
        out[k] = 0.0
    for j in range(-1, nb_vel.shape[0]):
        v = own_vel if j < 0 else nb_vel[j]
        norm = 0.0
        for k in range(dim):
            norm += v[k] * v[k]
        norm = np.sqrt(norm)
        if norm > 1e-9:
            for k in range(dim):
                out[k] += v[k] / norm
    horizontal = np.sqrt(out[0] * out[0] + out[1] * out[1])
    total = 0.0
    for k in range(dim):
        total += out[k] * out[k]
    total = np.sqrt(total)
    if total <= 1e-12:
        return  # no heading to follow: hover
    u = hash_uniform(ctx[KEY], ctx[REFRESH], ctx[AGENT], 7)
    theta = np.arctan2(out[1], out[0]) + prm[ETA] * (u - 0.5)
    vertical = out[2] / total if dim == 3 else 0.0
    flat = horizontal / total
    out[0] = prm[V0] * flat * np.cos(theta)
    out[1] = prm[V0] * flat * np.sin(theta)
    if dim == 3:
        out[2] = prm[V0] * vertical


Params = Vicsek
kernel = desired_velocity
