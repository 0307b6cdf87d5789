"""A controller written outside skyflock: Cucker-Smale alignment with a short-range repulsion.

Cucker and Smale (2007, IEEE TAC 52(5):852-862) align each agent with every neighbour it
hears, weighted by psi(r) = K / (1 + (r / r0)^2)^beta, which decays with the distance r.
As a desired-velocity law under skyflock's delay and noise:

    v_d = v_i + sum_j psi(r_ij) (v_j - v_i) / (k + 1)                      (alignment)
              + p_rep sum_{r_ij < r_rep} (r_rep - r_ij) (x_i - x_j) / r_ij    (repulsion)
              + c_seek (v_seek s(|x_T - x_i|, R, d) u_T - v_i)                 (target, if known)

with u_T the unit vector to the target, then capped at v_max. Run it with

    skyflock --plugin examples/cucker_smale.py run default \
        --set 'controller={module = "examples/cucker_smale.py", name = "cucker_smale"}'

docs/controllers.md builds this file step by step.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from skyflock.extend import TARGET, ControllerConfig, Field, cap_speed, compiled, smooth_cutoff


class Params(ControllerConfig):
    """Parameters of the Cucker-Smale controller."""

    name: Literal["cucker_smale"] = "cucker_smale"
    coupling: float = Field(1.0, ge=0, le=1, description="K, the alignment gain, in [0, 1].")
    scale: float = Field(40.0, gt=0, description="r0, the distance where psi halves, in m.")
    decay: float = Field(0.5, ge=0, description="beta, the decay exponent of psi (dimensionless).")
    r_rep: float = Field(20.0, gt=0, description="Repulsion range, in m.")
    p_rep: float = Field(0.3, ge=0, description="Repulsion gain, in 1/s.")
    v_seek: float = Field(2.0, ge=0, description="Speed towards a known target, in m/s.")
    seek_gain: float = Field(
        0.5, ge=0, le=1, description="c_seek, the pull towards that velocity, in [0, 1]."
    )
    v_max: float = Field(6.0, gt=0, description="Cap on the desired speed, in m/s.")


# the default pack: the numbers of Params in field order
COUPLING, SCALE, DECAY, R_REP, P_REP, V_SEEK, SEEK_GAIN, V_MAX = range(8)


@compiled
def kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s of one agent (see the module docstring)."""
    dim = own_pos.shape[0]
    k = nb_pos.shape[0]
    for a in range(dim):
        out[a] = own_vel[a]
    for j in range(k):
        r2 = 0.0
        for a in range(dim):
            r2 += (nb_pos[j, a] - own_pos[a]) ** 2
        r = np.sqrt(r2)
        psi = params[COUPLING] / (1.0 + (r / params[SCALE]) ** 2) ** params[DECAY]
        push = params[P_REP] * (params[R_REP] - r) / r if 0.0 < r < params[R_REP] else 0.0
        for a in range(dim):
            out[a] += psi * (nb_vel[j, a] - own_vel[a]) / (k + 1)
            out[a] += push * (own_pos[a] - nb_pos[j, a])
    if mission[0] == TARGET:
        d2 = 0.0
        for a in range(dim):
            d2 += (mission[3 + a] - own_pos[a]) ** 2
        dist = np.sqrt(d2)
        speed = params[V_SEEK] * smooth_cutoff(dist, mission[1], mission[2])
        for a in range(dim):
            aim = speed * (mission[3 + a] - own_pos[a]) / dist if dist > 0.0 else 0.0
            out[a] += params[SEEK_GAIN] * (aim - own_vel[a])
    cap_speed(out, params[V_MAX])
