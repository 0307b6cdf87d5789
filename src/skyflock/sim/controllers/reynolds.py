"""Reynolds 1987 boids ("Flocks, herds and schools", SIGGRAPH 21(4):25-34) as a
desired-velocity kernel: the baseline with the three classic rules.

v_d = v_i + k_sep sum_{r_ij < r_sep} (1 - r_ij/r_sep) (x_i - x_j)/r_ij      (separation)
          + w_align (mean_{r_ij < r_align} v_j - v_i)                       (alignment)
          + w_coh (mean_{r_ij < r_coh} x_j - x_i)                           (cohesion)
          + k_target s(|x_T - x_i|, R, d) (x_T - x_i)/|x_T - x_i|           (mission target)

then |v_d| is clamped to [v_min, v_max] (a boid never stops: v_min is its cruise floor).
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import Reynolds
from skyflock.geometry.jit import kernel
from skyflock.geometry.shapes import smooth_cutoff
from skyflock.sim.controllers.base import TARGET

R_SEP, R_ALIGN, R_COH, K_SEP, W_ALIGN, W_COH, K_TARGET, V_MIN, V_MAX = range(9)


def pack(cfg: Reynolds) -> np.ndarray:
    """Parameter vector in the kernel's index order."""
    return np.array([cfg.r_sep, cfg.r_align, cfg.r_coh, cfg.k_sep, cfg.w_align, cfg.w_coh,
                     cfg.k_target, cfg.v_min, cfg.v_max], dtype=np.float64)  # fmt: skip


@kernel(inline="always")
def desired_velocity(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s of one agent; see the module docstring."""
    dim = own_pos.shape[0]
    sep = np.zeros(dim)
    vel_sum = np.zeros(dim)
    pos_sum = np.zeros(dim)
    n_align = 0
    n_coh = 0
    for j in range(nb_pos.shape[0]):
        r2 = 0.0
        for k in range(dim):
            r2 += (own_pos[k] - nb_pos[j, k]) ** 2
        r = np.sqrt(r2)
        if 0.0 < r < prm[R_SEP]:
            push = (1.0 - r / prm[R_SEP]) / r
            for k in range(dim):
                sep[k] += push * (own_pos[k] - nb_pos[j, k])
        if r < prm[R_ALIGN]:
            n_align += 1
            for k in range(dim):
                vel_sum[k] += nb_vel[j, k]
        if r < prm[R_COH]:
            n_coh += 1
            for k in range(dim):
                pos_sum[k] += nb_pos[j, k]
    for k in range(dim):
        out[k] = own_vel[k] + prm[K_SEP] * sep[k]
        if n_align > 0:
            out[k] += prm[W_ALIGN] * (vel_sum[k] / n_align - own_vel[k])
        if n_coh > 0:
            out[k] += prm[W_COH] * (pos_sum[k] / n_coh - own_pos[k])
    if mission[0] == TARGET:
        d2 = 0.0
        for k in range(dim):
            d2 += (mission[3 + k] - own_pos[k]) ** 2
        dist = np.sqrt(d2)
        if dist > 1e-9:
            pull = prm[K_TARGET] * smooth_cutoff(dist, mission[1], mission[2]) / dist
            for k in range(dim):
                out[k] += pull * (mission[3 + k] - own_pos[k])
    speed2 = 0.0
    for k in range(dim):
        speed2 += out[k] * out[k]
    speed = np.sqrt(speed2)
    if speed > prm[V_MAX]:
        scale = prm[V_MAX] / speed
    elif 1e-9 < speed < prm[V_MIN]:
        scale = prm[V_MIN] / speed
    else:
        scale = 1.0
    for k in range(dim):
        out[k] *= scale


Params = Reynolds
kernel = desired_velocity
