"""Olfati-Saber 2006 flocking (IEEE TAC 51(3):401-420), Algorithms 1 and 2, as an
acceleration kernel.

With q the (measured) positions, p the velocities and the sigma-norm
||z||_s = (sqrt(1 + eps |z|^2) - 1) / eps:

    u_i = sum_j phi_a(||q_j - q_i||_s) n_ij                      (alpha-lattice gradient)
        + w_align sum_j a_ij (p_j - p_i)                         (velocity consensus)
        + w_track f_gamma(q_i, p_i)                              (gamma agent, with a target)

n_ij = (q_j - q_i) / sqrt(1 + eps |q_j - q_i|^2); a_ij = rho_h(||q_j - q_i||_s / r_a);
phi_a(z) = rho_h(z / r_a) phi(z - d_a), phi(z) = ((a + b) s1(z + c) + (a - b)) / 2,
s1(z) = z / sqrt(1 + z^2), c = |a - b| / sqrt(4ab), r_a = ||r||_s, d_a = ||d||_s;
rho_h(z) = 1 on [0, h), (1 + cos(pi (z - h)/(1 - h)))/2 on [h, 1], 0 beyond.
f_gamma = -c1 (q_i - q_r) - c2 (p_i - p_r) (linear) or -c1 s1(q_i - q_r) - c2 (p_i - p_r)
(bounded, s1 applied to the vector). The target (q_r, p_r) is the mission's, static or moving;
without a target the gamma term is off (Algorithm 1). The core turns u into the desired
velocity v_d = v_meas + tau u (DESIGN section 2, step 5).

Obstacles and arena walls act through beta-agents (Algorithm 3, Sec. VII): for each
obstacle the point q_b of its surface nearest the agent, moving with p_b (the agent's
velocity projected on the tangent plane, scaled by mu = R / |q_i - y| for round obstacles), adds

    c1_b phi_b(||q_b - q_i||_s) n_ib + c2_b rho_h(||q_b - q_i||_s / d_b) (p_b - p_i)

with phi_b(z) = rho_h(z / d_b) (s1(z - d_b) - 1), d_b = ||d'||_s, for |q_b - q_i| < r' = 1.2 d'.
A square arena is four planes, a circle arena a round wall seen from inside. An agent that
is on the wrong side of a surface (it cannot happen in the ideal model) sees a beta-agent
0.3 d' behind it, so it is pushed back out rather than further in.
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import OlfatiSaber
from skyflock.geometry.jit import kernel
from skyflock.sim.controllers.base import (
    CIRCLE,
    CYLINDER,
    OBSTACLE_SIZE,
    OBSTACLES_AT,
    SQUARE,
    TARGET,
)

(A, B, EPS, H, D_ALPHA, R_ALPHA, C_SHIFT, C1, C2, BOUNDED, W_ALIGN, W_TRACK, C1_BETA, C2_BETA,
 D_BETA, R_BETA) = range(16)  # fmt: skip
SIZE = 16  # length of the parameter vector
GAMMAS = {"linear": 0.0, "bounded": 1.0}
BEHIND = 0.25  # wrong side of a surface: the beta-agent sits BEHIND * r' = 0.3 d' behind


def sigma_norm_of(z: float, eps: float) -> float:
    """||z||_sigma of a distance z (m)."""
    return (np.sqrt(1.0 + eps * z * z) - 1.0) / eps


def pack(cfg: OlfatiSaber) -> np.ndarray:
    """Parameter vector in the kernel's index order (sigma-norms precomputed)."""
    c = abs(cfg.a - cfg.b) / np.sqrt(4.0 * cfg.a * cfg.b)
    return np.array(
        [cfg.a, cfg.b, cfg.epsilon, cfg.h, sigma_norm_of(cfg.d, cfg.epsilon),
         sigma_norm_of(cfg.r, cfg.epsilon), c, cfg.c1, cfg.velocity_gain, GAMMAS[cfg.gamma],
         cfg.alignment_weight, cfg.tracking_weight, cfg.c1_beta, cfg.obstacle_damping,
         sigma_norm_of(cfg.obstacle_clearance, cfg.epsilon), 1.2 * cfg.obstacle_clearance],
        dtype=np.float64,
    )  # fmt: skip


def link_gains(cfg: OlfatiSaber, distance: float) -> tuple[float, float]:
    """Linearised link at an equilibrium distance (m): (k_p in 1/s^2, k_v in 1/s) such that
    u_i = k_p (|q_j - q_i| - distance) along the link + k_v (p_j - p_i).

    k_p = phi_alpha'(z) (dz/d|q|)^2 with z = ||q_j - q_i||_sigma (phi_alpha is 0 at the
    lattice distance, so only the along-link stiffness is kept); k_v = w_align a_ij.
    """
    prm = pack(cfg)
    z = sigma_norm_of(distance, cfg.epsilon)
    dz = 1e-6
    slope = (action(z + dz, prm) - action(z - dz, prm)) / (2 * dz)
    grad = distance / np.sqrt(1.0 + cfg.epsilon * distance**2)  # dz / d|q|
    return float(slope * grad**2), float(cfg.alignment_weight * bump(z / prm[R_ALPHA], cfg.h))


@kernel(inline="always")
def bump(z, h):
    """rho_h(z): 1 on [0, h), a half-cosine down to 0 on [h, 1], 0 beyond."""
    if z < 0.0 or z > 1.0:
        return 0.0
    if z < h:
        return 1.0
    return 0.5 * (1.0 + np.cos(np.pi * (z - h) / (1.0 - h)))


@kernel(inline="always")
def action(z, prm):
    """phi_alpha(z) for a sigma-norm distance z."""
    a, b, c = prm[A], prm[B], prm[C_SHIFT]
    y = z - prm[D_ALPHA] + c
    phi = 0.5 * ((a + b) * y / np.sqrt(1.0 + y * y) + (a - b))
    return bump(z / prm[R_ALPHA], prm[H]) * phi


@kernel(inline="always")
def lattice(own_pos, own_vel, nb_pos, nb_vel, prm, out):
    """Write the alpha-lattice gradient and the weighted consensus term into ``out``."""
    dim = own_pos.shape[0]
    eps = prm[EPS]
    for k in range(dim):
        out[k] = 0.0
    for j in range(nb_pos.shape[0]):
        d2 = 0.0
        for k in range(dim):
            d2 += (nb_pos[j, k] - own_pos[k]) ** 2
        root = np.sqrt(1.0 + eps * d2)
        z = (root - 1.0) / eps  # sigma-norm of q_j - q_i
        if z > prm[R_ALPHA]:
            continue
        grad = action(z, prm) / root  # phi_alpha times the 1/sqrt(1 + eps|q|^2) of n_ij
        adj = prm[W_ALIGN] * bump(z / prm[R_ALPHA], prm[H])
        for k in range(dim):
            out[k] += grad * (nb_pos[j, k] - own_pos[k]) + adj * (nb_vel[j, k] - own_vel[k])


@kernel(inline="always")
def navigation(own_pos, own_vel, target, prm, out):
    """Add the weighted gamma term towards ``target`` = [x, y, z, vx, vy, vz] to ``out``.

    -c1 (q_i - q_r) - c2 (p_i - p_r), or with sigma_1 on the position error when bounded.
    """
    dim = own_pos.shape[0]
    dist2 = 0.0
    for k in range(dim):
        dist2 += (own_pos[k] - target[k]) ** 2
    scale = 1.0 / np.sqrt(1.0 + dist2) if prm[BOUNDED] == 1.0 else 1.0
    for k in range(dim):
        out[k] -= prm[W_TRACK] * (prm[C1] * scale * (own_pos[k] - target[k])
                                  + prm[C2] * (own_vel[k] - target[3 + k]))  # fmt: skip


@kernel(inline="always")
def beta_agent(q, p, qb, pb, prm, out):
    """Add the interaction with the beta-agent (qb, pb) (D,) to ``out`` when within r'."""
    dim = q.shape[0]
    d2 = 0.0
    for k in range(dim):
        d2 += (qb[k] - q[k]) ** 2
    if d2 >= prm[R_BETA] * prm[R_BETA]:
        return
    root = np.sqrt(1.0 + prm[EPS] * d2)
    z = (root - 1.0) / prm[EPS]
    weight = bump(z / prm[D_BETA], prm[H])
    y = z - prm[D_BETA]
    push = prm[C1_BETA] * weight * (y / np.sqrt(1.0 + y * y) - 1.0) / root
    for k in range(dim):
        out[k] += push * (qb[k] - q[k]) + prm[C2_BETA] * weight * (pb[k] - p[k])


@kernel(inline="always")
def round_surface(q, p, centre, radius, axes, outside, prm, out, qb, pb):
    """Beta-agent of a round surface (sphere: ``axes`` = D; cylinder or circle wall: 2).

    ``outside`` is 1.0 when the free space is outside the surface (an obstacle), -1.0 when
    inside (a circular arena).
    """
    dim = q.shape[0]
    r2 = 0.0
    for k in range(axes):
        r2 += (q[k] - centre[k]) ** 2
    r = np.sqrt(r2)
    if r < 1e-9:
        return
    normal_speed = 0.0
    for k in range(axes):
        normal_speed += p[k] * (q[k] - centre[k]) / r
    wrong_side = outside * (r - radius) < 0.0
    mu = 1.0 if wrong_side else radius / r
    for k in range(dim):
        if k < axes:
            a = (q[k] - centre[k]) / r
            if wrong_side:
                qb[k] = q[k] - outside * a * BEHIND * prm[R_BETA]
            else:
                qb[k] = centre[k] + mu * (q[k] - centre[k])
            pb[k] = mu * (p[k] - normal_speed * a)
        else:
            qb[k] = q[k]
            pb[k] = p[k]
    beta_agent(q, p, qb, pb, prm, out)


@kernel(inline="always")
def obstacles(q, p, prm, arena, out):
    """Add the beta-agents of the arena walls and of every obstacle to ``out``."""
    n_obs = int(arena[2])
    if n_obs == 0 and arena[0] != SQUARE and arena[0] != CIRCLE:
        return
    dim = q.shape[0]
    qb = np.empty(dim)
    pb = np.empty(dim)
    half = 0.5 * arena[1]
    if arena[0] == SQUARE:  # four planes x = +-half, y = +-half
        for axis in range(2):
            for side in (-1.0, 1.0):
                for k in range(dim):
                    qb[k] = q[k]
                    pb[k] = p[k]
                beyond = side * q[axis] > half
                qb[axis] = q[axis] + side * BEHIND * prm[R_BETA] if beyond else side * half
                pb[axis] = 0.0
                beta_agent(q, p, qb, pb, prm, out)
    elif arena[0] == CIRCLE:
        round_surface(q, p, np.zeros(3), half, 2, -1.0, prm, out, qb, pb)
    for k in range(n_obs):
        ob = arena[OBSTACLES_AT + OBSTACLE_SIZE * k : OBSTACLES_AT + OBSTACLE_SIZE * (k + 1)]
        axes = 2 if ob[0] == CYLINDER else dim
        round_surface(q, p, ob[1:4], ob[4], axes, 1.0, prm, out, qb, pb)


@kernel(inline="always")
def acceleration(own_pos, own_vel, nb_pos, nb_vel, nb_age, prm, arena, mission, ctx, out):
    """Control input u (D,) in m/s^2 of one agent; see the module docstring."""
    lattice(own_pos, own_vel, nb_pos, nb_vel, prm, out)
    obstacles(own_pos, own_vel, prm, arena, out)
    if mission[0] == TARGET and prm[W_TRACK] > 0.0:
        navigation(own_pos, own_vel, mission[3:], prm, out)


Params = OlfatiSaber
kernel = acceleration
