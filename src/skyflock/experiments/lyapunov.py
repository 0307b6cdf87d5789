"""``lyapunov``: the energy H(t) of an Olfati-Saber flock without and with delay and noise,
and the Lyapunov equation A^T P + P A = -I of the linearised closed loop in relative
coordinates.

H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma (docs/model.md section 9b) is non-increasing
for the ideal flock (Olfati-Saber 2006, Theorem 2); a delay or noise breaks that.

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

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.schema import OlfatiSaber
from skyflock.experiments.base import Result, experiment, figure, save_figure, save_table
from skyflock.metrics import summary
from skyflock.sim.controllers.olfati_saber import pack
from skyflock.sim.neighbors import pairs_within

PRESET = "olfati2006"
# The preset's c1 = 0.2 s^-2 presses 100 agents so hard towards the target that about 20
# pairs end at one point (the sigma-gradient n_ij vanishes at zero distance); with a
# quarter of it the lattice keeps its spacing (minimum distance about 6 m for d = 7 m).
ANCHOR = "controller.c1=0.05"
CASES = {"ideal": [ANCHOR], "delay 0.5 s": [ANCHOR, "comms.delay=0.5"],
         "outer noise 0.05 m²/s³": [ANCHOR, "noise.outer=0.05"],
         "ideal, preset c1 = 0.2 s⁻²": []}  # fmt: skip
TOL = 1e-6  # |Re eig| <= TOL max|eig|: on the imaginary axis (a Jordan block at 0 splits ~1e-8)
STACKED = 0.01  # m: two agents closer than this sit at one point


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


def stability_table(cfg: OlfatiSaber, final: np.ndarray):
    """The Lyapunov-equation rows (relative coordinates, Algorithm 1) and each row's
    eigenvalues: the final lattice ``final`` (N, D) relaxed to its alpha-equilibrium, then
    the constructed lattices."""
    rows, spectra = [], {}
    lattice = relax(cfg, final)
    for case, q in {"flock lattice": lattice, **constructed_lattices(cfg.d)}.items():
        check = lyapunov_check(relative_loop(cfg, q))
        spectra[case] = check.pop("eigenvalues")
        rows.append({"case": case, "agents": len(q),
                     "equilibrium_residual": float(np.abs(alpha_forces(cfg, q)).max()),
                     "relaxed_by_m": float(np.abs(q - final).max()) if q is lattice else 0.0,
                     **check})  # fmt: skip
    return pd.DataFrame(rows), spectra


def _stacked_pairs(traj) -> int:
    """Pairs of active agents within STACKED of each other at the last record."""
    act = traj.active.values[-1]
    return len(pairs_within(traj.pos.values[-1], act, STACKED, 0.0)[2])


def lattice_state(row: dict, collision_distance: float) -> str:
    """What became of the lattice over the last third: "lattice" if it held, else
    "collapsed" (agents closer than the collision distance, or stacked at the end) and/or
    "fragmented" (more than one cluster)."""
    collapsed = row["stacked_pairs_end"] > 0 or row["min_distance_steady_m"] < collision_distance
    fragmented = row["clusters_steady"] > 1.0 + 1e-9
    broken = [word for word, bad in (("collapsed", collapsed), ("fragmented", fragmented)) if bad]
    return " and ".join(broken) or "lattice"


@experiment("lyapunov", "Olfati-Saber energy H(t) with and without delay/noise; Lyapunov equation")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    duration = 45 if quick else 120  # noise lifts H once the flock holds (~36 s)
    base = ["run.record_energy=true", f"run.duration={duration}", "swarm.speed=2.0"]
    result = Result("lyapunov")
    rows, curves = [], {}
    for label, extra in CASES.items():
        traj = simulate(PRESET, [*base, *extra])
        s = summary(traj)
        energy = traj.energy.values
        curves[label] = (traj.time.values, energy)
        rise = float(np.maximum(np.diff(energy), 0).max())
        sc = load_scenario(PRESET, extra)
        rows.append({"case": label, "c1": sc.controller.c1,
                     "H_start": energy[0], "H_end": energy[-1], "largest_rise": rise,
                     "non_increasing": rise <= 1e-6 * energy[0],
                     "collision_events": s["collision_events_total"],
                     "min_distance_steady_m": s["min_distance"],
                     "clusters_steady": s["n_clusters"],
                     "stacked_pairs_end": _stacked_pairs(traj)})  # fmt: skip
        rows[-1]["state"] = lattice_state(rows[-1], sc.vehicle.collision_distance)
        if label == "ideal":
            final = traj.pos.values[-1]
    table = pd.DataFrame(rows)
    save_table(result, out, "energy", table)
    sc = load_scenario(PRESET, [ANCHOR])
    lyap, spectra = stability_table(sc.controller, final)
    save_table(result, out, "lyapunov_equation", lyap)
    save_figure(result, out, plot(curves, spectra, table.set_index("case").state))
    result.finding = finding(table.set_index("case"), lyap.set_index("case"),
                             stacked_pair_rate(sc.controller))  # fmt: skip
    return result


def plot(curves: dict, spectra: dict, states: pd.Series):
    """H(t) per case (left; a case whose lattice did not hold is marked in the legend and
    dashed) and the eigenvalues of each relative closed loop (right)."""
    fig, axes = figure(13.0, 4.8, 1, 2)
    ax, bx = axes[0]
    for label, (t, energy) in curves.items():
        wide = label == "ideal"  # drawn wide: the weak-noise curve lies on top of it
        kept = states[label] == "lattice"
        ax.plot(t, energy, label=label if kept else f"{label}: {states[label]}",
                lw=5 if wide else 1.5, alpha=0.5 if wide else 1.0,
                ls="-" if kept else "--")  # fmt: skip
    ax.set_xlabel("time (s)")
    ax.set_ylabel("H (m²/s²)")
    ax.set_yscale("log")
    ax.set_title(f"Olfati-Saber flock ({PRESET}, 100 agents, {ANCHOR.partition('.')[2]} s⁻² "
                 "unless noted)")  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    for (label, eig), marker in zip(spectra.items(), "o^sx", strict=True):
        bx.plot(eig.real, eig.imag, marker, ms=4 if marker != "o" else 3, alpha=0.7,
                label=label, fillstyle="none")  # fmt: skip
    bx.axvline(0.0, color="k", lw=1)
    bx.set_xscale("symlog", linthresh=0.1)
    bx.set_xlabel("Re λ (1/s)")
    bx.set_ylabel("Im λ (1/s)")
    bx.set_title("relative closed loop (Algorithm 1, rigid motions removed)")
    bx.grid(alpha=0.3)
    bx.legend(fontsize=8)
    fig.tight_layout()
    return fig


def finding(energy: pd.DataFrame, lyap: pd.DataFrame, pair_rate: float) -> str:
    """The sentence for docs/results.md, from every column of both tables."""
    parts = []
    for label, row in energy.iterrows():
        rise = ("never rises" if row.non_increasing else
                f"rises by up to {row.largest_rise:.3g} m²/s² between records")  # fmt: skip
        parts.append(f"{label} (c1 = {row.c1:g} s⁻²): H {rise} ({row.H_start:.3g} to "
                     f"{row.H_end:.3g} m²/s²); {row.state}: collision events "
                     f"{row.collision_events}, over the last third {row.clusters_steady:.3g} "
                     f"cluster(s) and minimum distance {row.min_distance_steady_m:.2f} m, pairs "
                     f"at one point at the end {row.stacked_pairs_end}")  # fmt: skip
    text = "Energy: " + "; ".join(parts) + "."
    merged = energy[energy.non_increasing & (energy.stacked_pairs_end > 0)]
    if len(merged):
        text += (f" In {', '.join(merged.index)} H never rises, yet agents end on top of each "
                 "other: a non-increasing H does not make a lattice.")  # fmt: skip
    lines = []
    for case, row in lyap.iterrows():
        p_range = ("no unique P" if row.verdict == "marginal" else
                   f"P in [{row.min_eig_P:.3g}, {row.max_eig_P:.3g}] s with "
                   f"{int(row.negative_eig_P)} negative eigenvalues")  # fmt: skip
        lines.append(f"{case} ({row.agents} agents, residual "
                     f"force {row.equilibrium_residual:.1e} m/s²): max Re λ = "
                     f"{row.max_real_eig_A:.3g} 1/s, unstable modes {row.unstable_modes}, "
                     f"marginal modes {row.marginal_modes}, {p_range}: {row.verdict}")  # fmt: skip
    checks = "; ".join(lines)
    moved = lyap.loc["flock lattice", "relaxed_by_m"]
    return text + (
        " Lyapunov equation in relative coordinates (Algorithm 1: no gamma term, whose c1 and "
        "c2 stiffen and damp every mode; translation, common velocity and rotation removed): "
        f"{checks}. "
        "The flock lattice is the ideal run's final lattice relaxed to the alpha-equilibrium "
        f"(agents moved by up to {moved:.2f} m). Closed form for the stacked pair: "
        f"{pair_rate:.3g} 1/s."
    )
