"""``lyapunov``: the energy H(t) of an Olfati-Saber flock without and with delay and noise,
and the Lyapunov equation A^T P + P A = -Q of a linearised closed loop.

H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma (docs/model.md section 9b) is non-increasing
for the ideal flock (Olfati-Saber 2006, Theorem 2); a delay or noise breaks that.

Linearisation (a scalar approximation): around the final lattice of the ideal run, each link
(i, j) within r is a spring of stiffness k = phi_alpha'(z) (dz / d|q|)^2 at its length (only
the along-link stiffness is kept; ``olfati_saber.link_gains``) and a damper of weight a_ij;
per axis x'' = -(k L_s + c1 I) x - (w L_a + c2 I) x'. The closed loop
A = [[0, I], [-(k L_s + c1 I), -(w L_a + c2 I)]] is Hurwitz iff A^T P + P A = -I has a
positive definite solution P (scipy).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.experiments.base import Result, experiment, figure, save_figure, save_table
from skyflock.sim.controllers.olfati_saber import link_gains
from skyflock.sim.neighbors import pairs_within

CASES = {"ideal": [], "delay 0.5 s": ["comms.delay=0.5"],
         "outer noise 0.05 m²/s³": ["noise.outer=0.05"]}  # fmt: skip


def linearised_loop(sc, positions: np.ndarray) -> np.ndarray:
    """The closed-loop matrix A (2N x 2N) of the scalar linearisation above."""
    c = sc.controller
    n = len(positions)
    ii, jj, rr = pairs_within(positions, np.ones(n, np.bool_), c.r, 0.0)
    stiff, damp = np.zeros((n, n)), np.zeros((n, n))
    for i, j, r in zip(ii, jj, rr, strict=True):
        k_p, k_v = link_gains(c, r)
        stiff[i, j] = stiff[j, i] = -k_p
        damp[i, j] = damp[j, i] = -k_v
    for m in (stiff, damp):
        m[np.arange(n), np.arange(n)] = -m.sum(axis=1)
    w = c.tracking_weight
    eye = np.eye(n)
    return np.block([[np.zeros((n, n)), eye],
                     [-(stiff + w * c.c1 * eye), -(damp + w * c.velocity_gain * eye)]])  # fmt: skip


@experiment("lyapunov", "Olfati-Saber energy H(t) with and without delay/noise; Lyapunov equation")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    from scipy.linalg import solve_continuous_lyapunov

    duration = 30 if quick else 120
    base = ["run.record_energy=true", f"run.duration={duration}", "swarm.speed=2.0"]
    result = Result("lyapunov")
    rows, curves = [], {}
    for label, extra in CASES.items():
        traj = simulate("olfati2006", [*base, *extra])
        energy = traj.energy.values
        curves[label] = (traj.time.values, energy)
        rise = float(np.maximum(np.diff(energy), 0).max())
        rows.append({"case": label, "H_start": energy[0], "H_end": energy[-1],
                     "largest_rise": rise, "non_increasing": rise <= 1e-6 * energy[0]})  # fmt: skip
        if label == "ideal":
            final = traj.pos.values[-1]
    save_table(result, out, "energy", pd.DataFrame(rows))
    sc = load_scenario("olfati2006")
    a = linearised_loop(sc, final)
    p = solve_continuous_lyapunov(a.T, -np.eye(len(a)))
    eig_a, eig_p = np.linalg.eigvals(a), np.linalg.eigvalsh(0.5 * (p + p.T))
    lyap = pd.DataFrame([{"agents": len(final), "max_real_eig_A": eig_a.real.max(),
                          "min_eig_P": eig_p.min(), "max_eig_P": eig_p.max(),
                          "residual": np.abs(a.T @ p + p @ a + np.eye(len(a))).max()}])  # fmt: skip
    save_table(result, out, "lyapunov_equation", lyap)
    fig, ax = figure()
    for label, (t, energy) in curves.items():
        wide = label == "ideal"  # drawn wide: the weak-noise curve lies on top of it
        ax.plot(t, energy, label=label, lw=5 if wide else 1.5, alpha=0.5 if wide else 1.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("H (m²/s²)")
    ax.set_yscale("log")
    ax.set_title("Olfati-Saber flock (olfati2006), 100 agents")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    save_figure(result, out, fig)
    table = pd.DataFrame(rows).set_index("case")
    ideal = "never rises" if table.loc["ideal", "non_increasing"] else "rises"
    result.finding = (
        f"H {ideal} for the ideal flock; with a 0.5 s delay it rises by up to "
        f"{table.loc['delay 0.5 s', 'largest_rise']:.3g} "
        f"and with outer noise by up to {table.iloc[2]['largest_rise']:.3g} m²/s² between "
        f"records. The linearised closed loop has max Re(eig A) = "
        f"{lyap.max_real_eig_A[0]:.3g} and the Lyapunov solution P has eigenvalues in "
        f"[{lyap.min_eig_P[0]:.3g}, {lyap.max_eig_P[0]:.3g}]"
        f" ({'positive definite: stable' if lyap.min_eig_P[0] > 0 else 'not positive definite'})."
    )
    return result
