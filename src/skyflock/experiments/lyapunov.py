"""``lyapunov``: the energy H(t) of an Olfati-Saber flock without and with delay and noise,
and the Lyapunov equation A^T P + P A = -I of the linearised closed loop in relative
coordinates.

H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma (docs/model.md section 9b) is non-increasing
for the ideal flock (Olfati-Saber 2006, Theorem 2); a delay or noise breaks that.

The linearisation of Algorithm 1 about an alpha-lattice equilibrium and the Lyapunov check
are in ``skyflock.analysis.lyapunov``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis.lyapunov import (
    alpha_forces,
    constructed_lattices,
    lyapunov_check,
    relative_loop,
    relax,
    stacked_pair_rate,
)
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.controllers import OlfatiSaber
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
)
from skyflock.geometry.neighbors import pairs_within
from skyflock.metrics import summary

PRESET = "olfati2006"
# The preset's c1 = 0.2 s^-2 presses 100 agents so hard towards the target that about 20
# pairs end at one point (the sigma-gradient n_ij vanishes at zero distance); with a
# quarter of it the lattice keeps its spacing (minimum distance about 6 m for d = 7 m).
ANCHOR = "controller.c1=0.05"
CASES = {"ideal": [ANCHOR], "delay 0.5 s": [ANCHOR, "comms.delay=0.5"],
         "outer noise 0.05 m²/s³": [ANCHOR, "noise.outer=0.05"],
         "ideal, preset c1 = 0.2 s⁻²": []}  # fmt: skip
STACKED = 0.01  # m: two agents closer than this sit at one point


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


SEEDS = {"full": (0, 1, 2, 3, 4), "quick": (0, 1)}  # replicates of every case


@experiment("lyapunov", "Olfati-Saber energy H(t) with and without delay/noise; Lyapunov equation")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    duration = 45 if quick else 120  # noise lifts H once the flock holds (~36 s)
    base = ["run.record_energy=true", f"run.duration={duration}", "swarm.speed=2.0"]
    result = Result("lyapunov")
    rows, curves = [], {}
    for label, extra in CASES.items():
        sc = load_scenario(PRESET, extra)
        for seed in SEEDS["quick" if quick else "full"]:
            traj = simulate(PRESET, [*base, *extra, f"run.seed={seed}"])
            s = summary(traj)
            energy = traj.energy.values
            if seed == 0:
                curves[label] = (traj.time.values, energy)
            rise = float(np.maximum(np.diff(energy), 0).max())
            rows.append({"case": label, "seed": seed, "c1": sc.controller.c1,
                         "H_start": energy[0], "H_end": energy[-1], "largest_rise": rise,
                         "non_increasing": rise <= 1e-6 * energy[0],
                         "collision_events": s["collision_events_total"],
                         "min_distance_steady_m": s["min_distance"],
                         "clusters_steady": s["n_clusters"],
                         "stacked_pairs_end": _stacked_pairs(traj)})  # fmt: skip
            rows[-1]["state"] = lattice_state(rows[-1], sc.vehicle.collision_distance)
            if label == "ideal" and seed == 0:
                final = traj.pos.values[-1]
    table = pd.DataFrame(rows)
    save_table(result, out, "energy", table)
    sc = load_scenario(PRESET, [ANCHOR])
    lyap, spectra = stability_table(sc.controller, final)
    save_table(result, out, "lyapunov_equation", lyap)
    first = table[table.seed == 0].set_index("case").state
    save_figure(result, out, plot(curves, spectra, first))
    return report(out, quick)


@reporter("lyapunov")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "lyapunov", ("energy", "lyapunov_equation"))
    sc = load_scenario(PRESET, [ANCHOR])
    result.finding = finding(tables["energy"], tables["lyapunov_equation"].set_index("case"),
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


def _span(values: pd.Series, fmt: str) -> str:
    low, high = values.min(), values.max()
    return fmt.format(low) if fmt.format(low) == fmt.format(high) else (
        f"{fmt.format(low)}-{fmt.format(high)}")  # fmt: skip


def finding(energy: pd.DataFrame, lyap: pd.DataFrame, pair_rate: float) -> str:
    """The sentence for docs/results.md, from every column of both tables (each energy case
    over its replicate seeds)."""
    parts = []
    for label, rows in energy.groupby("case", sort=False):
        n = len(rows)
        kept = int((rows.state == "lattice").sum())
        states = ", ".join(f"{k} {state}" for state, k in rows.state.value_counts().items())
        never = int(rows.non_increasing.sum())
        rise = ("H never rises" if never == n else
                f"H never rises in {never} of {n}; it rises by up to "
                f"{rows.largest_rise.max():.3g} m²/s² between records")  # fmt: skip
        parts.append(
            f"{label} (c1 = {rows.c1.iloc[0]:g} s⁻², {n} seeds): {rise} (from "
            f"{_span(rows.H_start, '{:.3g}')} to {_span(rows.H_end, '{:.3g}')} m²/s²); "
            f"{states}: collision events {_span(rows.collision_events, '{:d}')}, over "
            f"the last third {_span(rows.clusters_steady, '{:.3g}')} cluster(s) and "
            f"minimum distance {_span(rows.min_distance_steady_m, '{:.2f}')} m, pairs "
            f"at one point at the end {_span(rows.stacked_pairs_end, '{:d}')}"
            + ("" if kept in (0, n) else f" (the lattice held in {kept} of {n})")
        )
    text = "Energy: " + "; ".join(parts) + "."
    merged = energy[energy.non_increasing & (energy.stacked_pairs_end > 0)]
    if len(merged):
        cases = "; ".join(f"'{case}' ({len(rows)} of {int((energy.case == case).sum())} seeds)"
                          for case, rows in merged.groupby("case", sort=False))  # fmt: skip
        text += (f" In {cases} H never rises, yet agents end on top of each other: a "
                 "non-increasing H does not make a lattice.")  # fmt: skip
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
        "The flock lattice is the ideal run's final lattice (seed 0) relaxed to the "
        f"alpha-equilibrium (agents moved by up to {moved:.2f} m). Closed form for the stacked "
        f"pair: {pair_rate:.3g} 1/s."
    )
