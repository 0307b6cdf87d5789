"""Virágh et al. 2014 self-propelled flocking (Bioinspir. Biomim. 9:025012), reconstructed.

The paper's full text was not at hand. The terms below are read from its abstract (a
self-propelled model with a viscous-friction-like alignment), from later implementations of
the same model family and from DESIGN section 3; docs/model.md section 9e lists each choice.
With r_ij = |x_j - x_i| and u_ij = (x_j - x_i)/r_ij over the received neighbours j:

- self-propulsion v_flock v_i/|v_i| (towards the target with speed v_flock s(x, R, d) when
  there is one, as in ``vasarhelyi``);
- repulsion, a linear half-spring with a cap:
  D sum_{r_ij < r0} min(r0 - r_ij, r_max) (-u_ij);
- viscous-friction alignment, alpha C_f sum_j (v_j - v_i) / max(r_min, r_ij - r_off)^2
  (C_f in m^2, so the term is a velocity; r_off = 0 is the plain 1/r^2 law);
- shill walls, C_w s(delta_i, R_w - d_w, d_w) (v_flock n_in - v_i), delta_i the agent's
  distance from the arena centre (the Chebyshev norm of (x, y) in a square, so delta = R_w on
  every wall), R_w the half side or the radius, n_in = -(x, y)/|(x, y)| pointing to the centre
  (horizontal: z gets the -v_z part only);
- the sum capped at v_max.

``viragh_ctt`` (collective target tracking) reuses ``interactions`` and ``shill_wall``.
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import Viragh2014
from skyflock.geometry.jit import kernel
from skyflock.geometry.shapes import cap_speed, self_propulsion, smooth_cutoff
from skyflock.sim.controllers.base import CIRCLE, SQUARE

(V_FLOCK, R0_REP, P_REP, R_REP_MAX, C_FRICT, R_FRICT_MIN, R_FRICT_OFFSET, W_ALIGN, WALL_GAIN,
 WALL_WIDTH, V_MAX) = range(11)  # fmt: skip
SIZE = 11


def pack(cfg: Viragh2014) -> np.ndarray:
    """Parameter vector in the kernel's index order."""
    return np.array(
        [cfg.v_flock, cfg.r0_rep, cfg.p_rep, cfg.r_rep_max, cfg.c_frict, cfg.r_frict_min,
         cfg.r_frict_offset, cfg.alignment_weight, cfg.wall_gain, cfg.wall_width, cfg.v_max],
        dtype=np.float64,
    )  # fmt: skip


@kernel(inline="always")
def interactions(own_pos, own_vel, nb_pos, nb_vel, prm, out):
    """Add the capped linear repulsion and the weighted 1/r^2 friction of every neighbour
    (k, D) to out (D,), in m/s."""
    dim = own_pos.shape[0]
    r0 = prm[R0_REP]
    frict = prm[W_ALIGN] * prm[C_FRICT]
    for j in range(nb_pos.shape[0]):
        r2 = 0.0
        for k in range(dim):
            r2 += (own_pos[k] - nb_pos[j, k]) ** 2
        r = np.sqrt(r2)
        if 0.0 < r < r0:
            push = prm[P_REP] * min(r0 - r, prm[R_REP_MAX]) / r
            for k in range(dim):
                out[k] += push * (own_pos[k] - nb_pos[j, k])
        if frict > 0.0:
            w = frict / max(prm[R_FRICT_MIN], r - prm[R_FRICT_OFFSET]) ** 2
            for k in range(dim):
                out[k] += w * (nb_vel[j, k] - own_vel[k])


@kernel(inline="always")
def shill_wall(own_pos, own_vel, speed, gain, width, arena, out):
    """Add C_w s(delta, R_w - d_w, d_w)(speed n_in - v) for a square or circular arena."""
    if gain == 0.0 or (arena[0] != SQUARE and arena[0] != CIRCLE):
        return
    rho = np.sqrt(own_pos[0] * own_pos[0] + own_pos[1] * own_pos[1])
    if rho == 0.0:
        return
    delta = max(abs(own_pos[0]), abs(own_pos[1])) if arena[0] == SQUARE else rho
    half = 0.5 * arena[1]
    s = gain * smooth_cutoff(delta, half - width, width)
    if s == 0.0:
        return
    out[0] += s * (-speed * own_pos[0] / rho - own_vel[0])
    out[1] += s * (-speed * own_pos[1] / rho - own_vel[1])
    for k in range(2, own_pos.shape[0]):
        out[k] -= s * own_vel[k]


@kernel(inline="always")
def desired_velocity(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s of one agent; see the module docstring."""
    self_propulsion(own_pos, own_vel, prm[V_FLOCK], mission, out)
    interactions(own_pos, own_vel, nb_pos, nb_vel, prm, out)
    shill_wall(own_pos, own_vel, prm[V_FLOCK], prm[WALL_GAIN], prm[WALL_WIDTH], arena, out)
    cap_speed(out, prm[V_MAX])


Params = Viragh2014
kernel = desired_velocity
