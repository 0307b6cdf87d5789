"""Virágh et al. 2014 collective target tracking (Bioinspir. Biomim. 9:025012), reconstructed.

The tracking algorithm that the paper's abstract paraphrases ("cooperatively tracking an
object, which aligns the velocities of neighboring agents"): no self-propulsion; agent i
estimates the flock centre from what it has, by least squares (the paper's Eq. 6: the mean
of its own measured position and its received neighbours' positions),

    c_i = (x_i + sum_j x_j) / (k_i + 1),

and steers that estimate to the target with the cut-off of Eq. 8 (phase corrected):

    v_track = beta v0 s(|x_T - c_i|, R, d) (x_T - c_i)/|x_T - c_i|,

R = mission.radius (Table 1's "characteristic size of the target area"), d =
mission.slowdown (its "transition" width), v0 = v_flock. Added to it: the repulsion and the
alpha-weighted viscous-friction alignment of ``viragh2014``, its shill walls (at speed v0),
and an optional shape term v_shape s(|c_i - x_i|, r_shape, shape_width)(c_i - x_i)/|c_i - x_i|.
The sum is capped at v_max. An agent that does not know the target (mission.known_by) has no
tracking term and follows its neighbours through the friction term. Inside R of the target
every term but repulsion and friction vanishes, so the flock comes to rest there.
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import ViraghCTT
from skyflock.geometry.jit import kernel
from skyflock.geometry.shapes import cap_speed, smooth_cutoff
from skyflock.sim.controllers import viragh2014 as flocking
from skyflock.sim.controllers.base import TARGET

W_TRACK, V_SHAPE, R_SHAPE, SHAPE_WIDTH = range(flocking.SIZE, flocking.SIZE + 4)


def pack(cfg: ViraghCTT) -> np.ndarray:
    """Parameter vector in the kernel's index order (``viragh2014``'s, then four more)."""
    extra = [cfg.tracking_weight, cfg.v_shape, cfg.r_shape, cfg.shape_width]
    return np.concatenate([flocking.pack(cfg), np.array(extra, dtype=np.float64)])


@kernel(inline="always")
def toward(start, end, speed, radius, width, out):
    """Add speed s(|end - start|, radius, width) (end - start)/|end - start| to out (D,)."""
    dim = start.shape[0]
    d2 = 0.0
    for k in range(dim):
        d2 += (end[k] - start[k]) ** 2
    dist = np.sqrt(d2)
    if dist > 0.0 and speed > 0.0:
        pull = speed * smooth_cutoff(dist, radius, width) / dist
        for k in range(dim):
            out[k] += pull * (end[k] - start[k])


@kernel(inline="always")
def centre_estimate(own_pos, nb_pos, out):
    """Least-squares point (Eq. 6) of the agent and its received neighbours: their mean (D,)."""
    n = nb_pos.shape[0]
    for k in range(own_pos.shape[0]):
        total = own_pos[k]
        for j in range(n):
            total += nb_pos[j, k]
        out[k] = total / (n + 1)


@kernel(inline="always")
def desired_velocity(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Desired velocity (D,) in m/s of one agent; see the module docstring."""
    dim = own_pos.shape[0]
    centre = np.empty(dim)
    centre_estimate(own_pos, nb_pos, centre)
    for k in range(dim):
        out[k] = 0.0
    if mission[0] == TARGET:
        toward(centre, mission[3 : 3 + dim], prm[W_TRACK] * prm[flocking.V_FLOCK], mission[1],
               mission[2], out)  # fmt: skip
    toward(own_pos, centre, prm[V_SHAPE], prm[R_SHAPE], prm[SHAPE_WIDTH], out)
    flocking.interactions(own_pos, own_vel, nb_pos, nb_vel, prm, out)
    flocking.shill_wall(own_pos, own_vel, prm[flocking.V_FLOCK], prm[flocking.WALL_GAIN],
                        prm[flocking.WALL_WIDTH], arena, out)  # fmt: skip
    cap_speed(out, prm[flocking.V_MAX])


Params = ViraghCTT
kernel = desired_velocity
