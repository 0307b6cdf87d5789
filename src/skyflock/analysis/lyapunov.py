"""The Olfati-Saber closed loop linearised about an alpha-lattice equilibrium, and the
Lyapunov equation A^T P + P A = -I in relative coordinates (the ``lyapunov`` experiment's
check).

Linearisation (Olfati-Saber 2006, Algorithm 1, in D dimensions). The alpha-force of j on i is
(phi_alpha(z) / rho) x with x = q_j - q_i, s = |x|, rho = sqrt(1 + eps s^2) and
z = ||x||_sigma. Its Jacobian is k_across (I - u u^T) + k_along u u^T, u = x / s, with

    k_across = phi_alpha(z) / rho                        (tension over length, 1/s^2)
    k_along  = phi_alpha'(z) (s / rho)^2 + phi_alpha(z) / rho^3.

About a state with a common velocity the derivative of the consensus weights a_ij multiplies
p_j - p_i = 0 and drops out, so per state (dq, dp) in R^{2ND}

    A = [[0, I], [J, -w_align (L_a kron I_D)]],

J the (ND, ND) Jacobian of the alpha-forces, L_a the Laplacian of rho_h(z / r_alpha). The
gamma term would add -w_track c1 I to J and -w_track c2 I to the damping: it stiffens and
damps every mode, relative ones included, so a check with it measures the anchor, not the
lattice (the check before issue 11 could not fail). The check here drops it (Algorithm 1)
and linearises about an alpha-lattice equilibrium (F_alpha(q) = 0). There the rigid
motions are neutral: translations dq = 1 kron t with the common velocity dp = 1 kron t
(the consensus subspace, a Jordan block at 0) and rotations dq = Omega (q - mean q) (V is
invariant under them). They span an A-invariant subspace W; with Q an orthonormal basis of
its complement, A_rel = Q^T A Q has exactly the remaining eigenvalues of A (A is block
triangular in the basis [W, Q]). A_rel^T P + P A_rel = -I has a positive definite solution iff
A_rel is Hurwitz (Lyapunov); by the inertia theorem P has as many negative eigenvalues as
A_rel has unstable ones. With an eigenvalue on the imaginary axis there is no unique P: the
verdict is "marginal" (e.g. a disconnected lattice, whose components translate and rotate
on their own, or a square lattice, whose shear costs no energy).
"""

from __future__ import annotations

import numpy as np

from skyflock.config.controllers import OlfatiSaber
from skyflock.geometry.neighbors import pairs_within
from skyflock.sim.controllers.olfati_saber import pack

TOL = 1e-6  # |Re eig| <= TOL max|eig|: on the imaginary axis (a Jordan block at 0 splits ~1e-8)


def _bump(x: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """rho_h(x) and its derivative (Olfati-Saber 2006, Eq. 10), elementwise."""
    fading = (x >= h) & (x <= 1.0)
    arg = np.pi * (x - h) / (1.0 - h)
    rho = np.where(x < h, 1.0, np.where(fading, 0.5 * (1.0 + np.cos(arg)), 0.0))
    return rho, np.where(fading, -0.5 * np.pi / (1.0 - h) * np.sin(arg), 0.0)


def action_and_slope(cfg: OlfatiSaber, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi_alpha(z) (m/s^2) and phi_alpha'(z) (1/s^2 per sigma-metre) at sigma-norm distances
    z, elementwise; the controller's ``action`` with its derivative."""
    prm = pack(cfg)
    d_alpha, r_alpha, c = prm[4], prm[5], prm[6]
    y = z - d_alpha + c
    phi = 0.5 * ((cfg.a + cfg.b) * y / np.sqrt(1.0 + y * y) + (cfg.a - cfg.b))
    dphi = 0.5 * (cfg.a + cfg.b) / (1.0 + y * y) ** 1.5
    rho, drho = _bump(z / r_alpha, cfg.h)
    return rho * phi, drho / r_alpha * phi + rho * dphi


def _links(cfg: OlfatiSaber, q: np.ndarray):
    """Pairs within r: i, j, distance s (m), rho = sqrt(1 + eps s^2), z = ||q_ij||_sigma."""
    ii, jj, rr = pairs_within(q, np.ones(len(q), np.bool_), cfg.r, 0.0)
    root = np.sqrt(1.0 + cfg.epsilon * rr**2)
    return ii, jj, rr, root, (root - 1.0) / cfg.epsilon


def alpha_forces(cfg: OlfatiSaber, q: np.ndarray) -> np.ndarray:
    """(N, D) alpha-lattice gradient term sum_j phi_alpha(||q_ij||_sigma) n_ij, in m/s^2."""
    ii, jj, _, root, z = _links(cfg, q)
    phi, _ = action_and_slope(cfg, z)
    pull = (phi / root)[:, None] * (q[jj] - q[ii])
    out = np.zeros_like(q)
    np.add.at(out, ii, pull)
    np.add.at(out, jj, -pull)
    return out


def alpha_jacobian(cfg: OlfatiSaber, q: np.ndarray) -> np.ndarray:
    """(ND, ND) Jacobian of ``alpha_forces`` by q (agent-major, 1/s^2); see the module
    docstring. Two agents at one point have u = 0 and k_along = k_across = phi_alpha(0)."""
    n, dim = q.shape
    ii, jj, rr, root, z = _links(cfg, q)
    phi, slope = action_and_slope(cfg, z)
    across = phi / root
    along = slope * (rr / root) ** 2 + phi / root**3
    u = np.divide(q[jj] - q[ii], rr[:, None], out=np.zeros((len(rr), dim)),
                  where=rr[:, None] > 0)  # fmt: skip
    blocks = across[:, None, None] * np.eye(dim) + (along - across)[:, None, None] * (
        u[:, :, None] * u[:, None, :])  # fmt: skip
    jac = np.zeros((n, n, dim, dim))
    np.add.at(jac, (ii, jj), blocks)
    np.add.at(jac, (jj, ii), blocks)
    np.add.at(jac, (ii, ii), -blocks)
    np.add.at(jac, (jj, jj), -blocks)
    return jac.transpose(0, 2, 1, 3).reshape(n * dim, n * dim)


def relax(cfg: OlfatiSaber, q: np.ndarray, tol: float = 1e-9,
          max_iter: int = 500) -> np.ndarray:  # fmt: skip
    """The alpha-lattice equilibrium (max |F_alpha| <= tol m/s^2) that the gradient flow
    q' = F_alpha(q) of Algorithm 1's potential reaches from q (N, D), in m.

    Implicit Euler steps (I / h - J) dq = F_alpha with h growing as |F_alpha| falls
    (switched evolution relaxation): a gradient flow far from the equilibrium, Newton's
    method near it. Like the flow, it descends V and so settles in a minimum, not a saddle.
    """
    q = np.array(q, dtype=float)
    force = alpha_forces(cfg, q)
    start = np.abs(force).max()
    for _ in range(max_iter):
        size = np.abs(force).max()
        if size <= tol:
            return q
        lhs = np.eye(q.size) * size / (0.1 * start) - alpha_jacobian(cfg, q)
        q += np.linalg.solve(lhs, force.ravel()).reshape(q.shape)
        force = alpha_forces(cfg, q)
    raise RuntimeError(f"no alpha-lattice equilibrium after {max_iter} steps (|F| = {size:.3g})")


def closed_loop(cfg: OlfatiSaber, q: np.ndarray) -> np.ndarray:
    """(2ND, 2ND) matrix A of Algorithm 1 (no gamma term) linearised about positions q
    (N, D) with a common velocity; see the module docstring."""
    n, dim = q.shape
    ii, jj, _, _, z = _links(cfg, q)
    weight = cfg.alignment_weight * _bump(z / pack(cfg)[5], cfg.h)[0]
    lap = np.zeros((n, n))
    np.add.at(lap, (ii, jj), -weight)
    np.add.at(lap, (jj, ii), -weight)
    lap[np.diag_indices(n)] = -lap.sum(axis=1)
    eye = np.eye(n * dim)
    return np.block([[np.zeros_like(eye), eye],
                     [alpha_jacobian(cfg, q), -np.kron(lap, np.eye(dim))]])  # fmt: skip


def rigid_modes(q: np.ndarray) -> np.ndarray:
    """(ND, m) orthonormal basis of the translations and rotations of positions q (N, D):
    m = D + D(D - 1)/2, less the rotations that do not move q (e.g. agents at one point)."""
    n, dim = q.shape
    modes = [np.kron(np.ones(n), e) for e in np.eye(dim)]
    centred = q - q.mean(axis=0)
    for a in range(dim):
        for b in range(a + 1, dim):
            turn = np.zeros((dim, dim))
            turn[a, b], turn[b, a] = -1.0, 1.0
            modes.append((centred @ turn.T).ravel())
    u, s, _ = np.linalg.svd(np.array(modes).T, full_matrices=False)
    return u[:, s > 1e-9 * s.max()]


def relative_loop(cfg: OlfatiSaber, q: np.ndarray) -> np.ndarray:
    """Q^T A Q: Algorithm 1's closed loop (no gamma term) about the alpha-equilibrium q
    (N, D) with the rigid motions removed (translation and common velocity, rotation)."""
    from scipy.linalg import null_space

    n, dim = q.shape
    rigid = rigid_modes(q)
    drift = np.kron(np.ones((n, 1)) / np.sqrt(n), np.eye(dim))  # common velocity
    neutral = np.block([[rigid, np.zeros((n * dim, dim))], [np.zeros_like(rigid), drift]])
    basis = null_space(neutral.T)
    return basis.T @ closed_loop(cfg, q) @ basis


def lyapunov_check(a: np.ndarray) -> dict:
    """Solve a^T P + P a = -I (scipy) and read the eigenvalues of a and P.

    Returns max Re eig(a) (1/s), the counts of unstable and marginal eigenvalues, the
    eigenvalue range and negative count of P (s), the residual, the verdict ("stable" iff P
    is positive definite, "unstable", or "marginal" when an eigenvalue sits on the imaginary
    axis and P is not unique: NaN) and the eigenvalues themselves.
    """
    from scipy.linalg import solve_continuous_lyapunov

    eig = np.linalg.eigvals(a)
    edge = TOL * np.abs(eig).max()
    out = {"max_real_eig_A": float(eig.real.max()),
           "unstable_modes": int((eig.real > edge).sum()),
           "marginal_modes": int((np.abs(eig.real) <= edge).sum()),
           "min_eig_P": np.nan, "max_eig_P": np.nan, "negative_eig_P": np.nan,
           "residual": np.nan, "verdict": "marginal", "eigenvalues": eig}  # fmt: skip
    if out["marginal_modes"]:
        return out
    p = solve_continuous_lyapunov(a.T, -np.eye(len(a)))
    eig_p = np.linalg.eigvalsh(0.5 * (p + p.T))
    out.update(min_eig_P=float(eig_p.min()), max_eig_P=float(eig_p.max()),
               negative_eig_P=int((eig_p < 0).sum()),
               residual=float(np.abs(a.T @ p + p @ a + np.eye(len(a))).max()),
               verdict="stable" if eig_p.min() > 0 else "unstable")  # fmt: skip
    return out


def constructed_lattices(d: float) -> dict[str, np.ndarray]:
    """Positions (N, 2) in m of the constructed equilibria of Algorithm 1 at spacing d.

    - two agents at one point: n_ij = 0, an equilibrium, but phi_alpha(0) < 0 repels
      linearly with the separation: unstable (the state the preset's anchor presses pairs into);
    - a 3 x 3 square lattice: diagonals sqrt(2) d > r carry no link and links at d no
      tension, so shearing it costs no energy: marginal;
    - two triangles of side d out of each other's range: each drifts and turns on its own.
    """
    tri = d * np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    return {"stacked pair": np.zeros((2, 2)),
            "3 x 3 square lattice": d * np.array([[i, j] for i in range(3) for j in range(3)],
                                                 float),
            "two triangles 100 m apart": np.vstack([tri, tri + 100.0])}  # fmt: skip


def stacked_pair_rate(cfg: OlfatiSaber) -> float:
    """Growth rate (1/s) of the separation of two agents at one point: -w + sqrt(w^2 -
    2 phi_alpha(0)), from s'' = -2 phi_alpha(0) s - 2 w s' (w = w_align, rho_h(0) = 1)."""
    phi0 = float(action_and_slope(cfg, np.array(0.0))[0])
    w = cfg.alignment_weight
    return -w + np.sqrt(w * w - 2.0 * phi0)
