"""Vásárhelyi et al. 2018 flocking (Sci. Robot. 3:eaat3536), as a desired-velocity kernel.

v_d = self-propulsion + repulsion + alignment (friction) + walls (shill agents), then the
speed limit. With a target, self-propulsion points to it with speed v_flock*s(x, R, d).

- repulsion: sum_j min(p_rep (r0_rep - r_ij), v_rep_max) (x_i - x_j)/r_ij for r_ij < r0_rep;
- alignment: v_ij = |v_i - v_j|, v_max_ij = max(v_frict, D(r_ij - r0_frict, a_frict, p_frict));
  where v_ij > v_max_ij, add c_frict (v_ij - v_max_ij) (v_j - v_i)/v_ij. r0_frict is an
  absolute distance (not relative to r0_rep);
- walls: a shill agent at the nearest wall point moving inwards at v_shill, same law with
  coefficient 1 and slack D(r - r0_shill, a_shill, p_shill); r is the signed distance to
  the wall (negative outside), so an agent outside the arena gets the full correction;
- speed limit: ``cap`` scales |v_d| down to v_max; ``normalize`` sets |v_d| to the
  preferred speed (v_flock, times s near a target), as the authors' reference code does;
  where the preferred speed is 0 (inside R of the target) it caps at v_max instead, so
  repulsion still acts while the flock holds at the target.
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import Vasarhelyi
from skyflock.geometry.jit import kernel
from skyflock.geometry.shapes import braking_curve, self_propulsion
from skyflock.sim.controllers.base import CIRCLE, SQUARE

(V_FLOCK, R0_REP, P_REP, V_REP_MAX, R0_FRICT, C_FRICT, V_FRICT, P_FRICT, A_FRICT,
 R0_SHILL, V_SHILL, P_SHILL, A_SHILL, V_MAX, MODE) = range(15)  # fmt: skip
SPEED_LIMITS = {"cap": 0, "normalize": 1}


def pack(cfg: Vasarhelyi) -> np.ndarray:
    """Parameter vector in the kernel's index order."""
    return np.array(
        [cfg.v_flock, cfg.r0_rep, cfg.p_rep, cfg.v_rep_max, cfg.r0_frict, cfg.c_frict,
         cfg.v_frict, cfg.p_frict, cfg.a_frict, cfg.r0_shill, cfg.v_shill, cfg.p_shill,
         cfg.a_shill, cfg.v_max, SPEED_LIMITS[cfg.speed_limit]], dtype=np.float64
    )  # fmt: skip


@kernel(inline="always")
def _friction(v_own, nb_vel, j, r, r0, c, slack, p, a, out):
    """Add c*(|dv| - v_allowed)(v_j - v_own)/|dv| where |dv| exceeds v_allowed; v_j is
    row j of nb_vel, read by index (a row view per neighbour costs its reference counting:
    ~14 of 43 ns per neighbour at N = 1000)."""
    dim = v_own.shape[0]
    dv2 = 0.0
    for k in range(dim):
        d = v_own[k] - nb_vel[j, k]
        dv2 += d * d
    allowed = max(slack, braking_curve(r - r0, a, p))
    if dv2 > allowed * allowed:
        dv = np.sqrt(dv2)
        f = c * (dv - allowed) / dv
        for k in range(dim):
            out[k] += f * (nb_vel[j, k] - v_own[k])


@kernel(inline="always")
def _wall(v, ux, uy, dist, prm, out):
    """Shill agent moving at v_shill along the inward unit vector (ux, uy), ``dist`` away."""
    vs = prm[V_SHILL]
    dx, dy = v[0] - vs * ux, v[1] - vs * uy
    dv2 = dx * dx + dy * dy
    for k in range(2, v.shape[0]):
        dv2 += v[k] * v[k]
    allowed = braking_curve(dist - prm[R0_SHILL], prm[A_SHILL], prm[P_SHILL])
    if dv2 > allowed * allowed:
        dv = np.sqrt(dv2)
        f = (dv - allowed) / dv
        out[0] -= f * dx
        out[1] -= f * dy
        for k in range(2, v.shape[0]):
            out[k] -= f * v[k]


@kernel(inline="always")
def _walls(x, v, prm, arena, out):
    """Walls as shill agents; signed distance to the wall (negative outside the arena)."""
    half = 0.5 * arena[1]
    if arena[0] == SQUARE:  # walls x = +half, x = -half, y = +half, y = -half, in this order
        for w in range(4):
            axis, side = w // 2, 1.0 if w % 2 else -1.0
            _wall(v, side if axis == 0 else 0.0, side if axis == 1 else 0.0,
                  half + side * x[axis], prm, out)  # fmt: skip
    elif arena[0] == CIRCLE:
        rho = np.sqrt(x[0] * x[0] + x[1] * x[1])
        if rho > 0.0:
            _wall(v, -x[0] / rho, -x[1] / rho, half - rho, prm, out)


@kernel(inline="always")
def desired_velocity(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s of one agent; see the module docstring."""
    dim = own_pos.shape[0]
    preferred = self_propulsion(own_pos, own_vel, prm[V_FLOCK], mission, out)
    r0_rep2 = prm[R0_REP] * prm[R0_REP]
    r0_frict2 = prm[R0_FRICT] * prm[R0_FRICT]
    for j in range(nb_pos.shape[0]):
        r2 = 0.0
        for k in range(dim):
            r2 += (own_pos[k] - nb_pos[j, k]) ** 2
        # r is needed only for repulsion and beyond r0_frict (where D > 0): skip the sqrt
        r = np.sqrt(r2) if (r2 < r0_rep2 or r2 > r0_frict2) else prm[R0_FRICT]
        if 0.0 < r2 < r0_rep2:
            push = min(prm[P_REP] * (prm[R0_REP] - r), prm[V_REP_MAX]) / r
            for k in range(dim):
                out[k] += push * (own_pos[k] - nb_pos[j, k])
        _friction(own_vel, nb_vel, j, r, prm[R0_FRICT], prm[C_FRICT], prm[V_FRICT],
                  prm[P_FRICT], prm[A_FRICT], out)  # fmt: skip
    _walls(own_pos, own_vel, prm, arena, out)
    speed = 0.0
    for k in range(dim):
        speed += out[k] * out[k]
    speed = np.sqrt(speed)
    normalize = prm[MODE] == 1.0 and preferred > 0.0
    limit = preferred if normalize else prm[V_MAX]
    if speed > 0.0 and (speed > limit or normalize):
        for k in range(dim):
            out[k] *= limit / speed


Params = Vasarhelyi
kernel = desired_velocity
