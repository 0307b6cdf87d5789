"""``friction_margin``: the stability chart of the delayed pair with inertia and delayed
friction (DESIGN section 3, the linear reading of Virágh et al. 2014), against simulated
pairs just inside and just outside its boundary. Derivation in docs/stability.md.

The pair's relative coordinate obeys tau z'' + z' = -k z(t - T) - c z'(t - T) when each agent
also uses its own state T old (the design's "whole-state" form), and
tau z'' + z' = -(k/2)[z + z(t - T)] - (c/2)[z' + z'(t - T)] with skyflock's placement (own
state current, the partner's T old: "neighbour-only"). ``analysis.stability`` gives the
critical spring k*(T) for given friction c and inertia tau = 1 s (the default vehicle).

Checks:
- the linear delay equation integrated directly (``stability.integrate_pair``, Runge-Kutta
  with the delayed history) at 0.8 k* and 1.2 k*, envelope growth rate against the rightmost
  characteristic root (``stability.rightmost_root``, Chebyshev collocation and Newton);
- skyflock itself, neighbour-only: two ``olfati2006`` agents with the gamma term reduced to
  own-velocity damping (c1 = 0, c2 = 1/tau), so that the command the core sends the vehicle
  is v_d = v + tau u = tau (k_p (|q_j - q_i| - d) + k_v (p_j - p_i)): a velocity command with
  per-link spring tau k_p and friction tau k_v, fed to the vehicle's first-order lag tau.
  Pair gains k = 2 tau k_p, c = 2 tau k_v; a = b and the alignment weight set them, h = 0.9
  puts the bump function at 1 on the lattice distance. Rates against the root of skyflock's
  own explicit-Euler scheme (``stability.euler_root``, 1 ms steps).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis import stability
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
)

FRICTIONS = (0.0, 0.25, 0.5, 1.0, 2.0)  # c, dimensionless
FACTORS = (0.8, 1.2)  # spring / k*: just inside, just outside
STEP = 0.001  # s: skyflock's step for the pairs, refreshed every step
START_GAP = 0.001  # m beyond d: phi_alpha is linear to 0.2 % within 0.02 m of d
LINEAR_LIMIT = 0.02  # m: the fit stops where the envelope leaves this
FIT_START = 10.0  # s: skyflock's fits start here, after the faster roots' transients
DDE_FIT_START = 20.0  # s: later for the delay equation, whose slow real root can beat longer
NO_STABLE_SPRING = 0.5  # 1/s: the spring run where no spring is stable (k* = 0)
QUICK = {"dde_frictions": (0.0, 1.0), "dde_delays": (1.0,), "dde_duration": 40.0,
         "sky_frictions": (0.5, 2.0), "sky_delays": (1.0,), "sky_duration": 30.0}  # fmt: skip
FULL = {"dde_frictions": FRICTIONS, "dde_delays": (0.5, 1.0, 1.5), "dde_duration": 60.0,
        "sky_frictions": FRICTIONS, "sky_delays": (0.5, 1.0), "sky_duration": 80.0}  # fmt: skip


def vehicle_inertia() -> float:
    """tau (s) of the pairs: the vehicle time constant of the ``olfati2006`` preset."""
    from skyflock.config import load_scenario

    return float(load_scenario("olfati2006").vehicle.tau)


def chart(inertia: float, delays: np.ndarray) -> pd.DataFrame:
    """k*(T) (1/s) for every placement and friction in FRICTIONS at ``delays`` (s)."""
    rows = []
    for placement in stability.PLACEMENTS:
        for c in FRICTIONS:
            k = stability.critical_spring(delays, c, inertia, placement)
            rows += [{"placement": placement, "friction": c, "delay_s": t,
                      "critical_spring_per_s": v}
                     for t, v in zip(delays, k, strict=True)]  # fmt: skip
    return pd.DataFrame(rows)


def margins(inertia: float) -> pd.DataFrame:
    """Per placement and friction: k* at 0.5, 1 and 2 s, the widening over c = 0 at 1 s, the
    spring stable at every delay and the delay beyond which no spring is stable."""
    rows = []
    for placement in stability.PLACEMENTS:
        bare = stability.critical_spring(1.0, 0.0, inertia, placement)
        for c in FRICTIONS:
            k = stability.critical_spring(np.array([0.5, 1.0, 2.0]), c, inertia, placement)
            every = stability.delay_free_spring(c, inertia) if placement != "whole-state" else 0
            limit = stability.friction_delay_limit(c, inertia) if placement == "whole-state" \
                else np.inf  # fmt: skip
            rows.append({"placement": placement, "friction": c, "k_star_0.5s_per_s": k[0],
                         "k_star_1s_per_s": k[1], "widening_1s": k[1] / bare,
                         "k_star_2s_per_s": k[2], "stable_every_delay_below_per_s": every,
                         "no_stable_spring_beyond_s": limit})  # fmt: skip
    return pd.DataFrame(rows)


def points(frictions, delays, placements, inertia: float):
    """(placement, c, T, k*, k, k/k*) of the runs: FACTORS x k* where k* > 0, else one run at
    NO_STABLE_SPRING (k/k* = inf)."""
    out = []
    for placement in placements:
        for c in frictions:
            for t in delays:
                k_star = float(stability.critical_spring(t, c, inertia, placement))
                if k_star > 0:
                    out += [(placement, c, t, k_star, f * k_star, f) for f in FACTORS]
                else:
                    out.append((placement, c, t, 0.0, NO_STABLE_SPRING, np.inf))
    return out


def dde_runs(spec: dict, inertia: float) -> pd.DataFrame:
    """The linear delay equation integrated directly at every point."""
    rows = []
    for placement, c, t, k_star, k, f in points(spec["dde_frictions"], spec["dde_delays"],
                                                 stability.PLACEMENTS, inertia):  # fmt: skip
        times, z = stability.integrate_pair(k, c, inertia, t, placement, spec["dde_duration"])
        root = stability.rightmost_root(k, c, inertia, t, placement)
        rows.append(row("linear delay equation", placement, c, t, k_star, k, f, root,
                        root.real, times, z, DDE_FIT_START, np.inf))  # fmt: skip
    return pd.DataFrame(rows)


def row(source, placement, c, t, k_star, k, f, root, expected, times, z, start, limit) -> dict:
    """One run's table row: the point, the root, and the envelope rate fitted from ``start``
    (s) while the envelope stays below ``limit`` (m); ``expected`` is the rate to match."""
    tail = np.abs(z[int(0.9 * len(z)) :]).max()
    return {"source": source, "placement": placement, "friction": c, "delay_s": t,
            "critical_spring_per_s": k_star, "spring_per_s": k, "spring_over_critical": f,
            "inside": bool(f < 1), "root_real_per_s": root.real, "root_imag_per_s": root.imag,
            "expected_rate_per_s": expected,
            "fitted_rate_per_s": stability.envelope_rate(times, z, start, limit),
            "amplitude_start_m": abs(z[0]), "amplitude_end_m": tail,
            "decays": bool(tail < abs(z[0]))}  # fmt: skip


def pair_overrides(spring: float, friction: float,
                   inertia: float) -> tuple[list[str], float, float]:  # fmt: skip
    """skyflock overrides of ``olfati2006`` whose pair has gains k = ``spring`` (1/s) and c =
    ``friction`` with the neighbour-only delay and inertia tau (module docstring); returns
    them with the link's (k_p in 1/s^2, k_v in 1/s) from ``olfati_saber.link_gains``."""
    from skyflock.config import load_scenario
    from skyflock.sim.controllers.olfati_saber import link_gains

    base = ["controller.h=0.9", "controller.c1=0", f"controller.c2={1.0 / inertia}",
            "controller.tracking_weight=1", 'mission.kind="target"']  # fmt: skip
    unit = load_scenario("olfati2006", [*base, "controller.a=1", "controller.b=1"]).controller
    k_p1, k_v1 = link_gains(unit, unit.d)  # k_p is linear in a = b, k_v in the weight
    a, weight = spring / (2 * inertia * k_p1), friction / (2 * inertia * k_v1)
    extra = [*base, f"controller.a={a!r}", f"controller.b={a!r}",
             f"controller.alignment_weight={weight!r}"]  # fmt: skip
    cfg = load_scenario("olfati2006", extra).controller
    k_p, k_v = link_gains(cfg, cfg.d)
    return extra, k_p, k_v


def skyflock_runs(spec: dict, inertia: float) -> tuple[pd.DataFrame, dict]:
    """skyflock's Olfati-Saber pair (module docstring) at every neighbour-only point."""
    from skyflock.experiments.delay import simulate_pair

    rows, curves = [], {}
    for placement, c, t, k_star, k, f in points(spec["sky_frictions"], spec["sky_delays"],
                                                 ("neighbour-only",), inertia):  # fmt: skip
        extra, k_p, k_v = pair_overrides(k, c, inertia)
        times, gap = simulate_pair(t, spec["sky_duration"], START_GAP, tuple(extra))
        root = stability.rightmost_root(k, c, inertia, t, placement)
        now, delayed = stability.pair_matrices(2 * inertia * k_p, 2 * inertia * k_v, inertia,
                                               placement)  # fmt: skip
        discrete = stability.euler_root(now, delayed, t, STEP, root)
        curves[(placement, c, t, f)] = (times, gap)
        rows.append(row("skyflock olfati_saber pair", placement, c, t, k_star, k, f, root,
                        discrete.real, times, gap, FIT_START, LINEAR_LIMIT)
                    | {"k_p_per_s2": k_p, "k_v_per_s": k_v})  # fmt: skip
    return pd.DataFrame(rows), curves


@experiment(
    "friction_margin",
    "Critical spring against delay for the delayed pair with inertia and delayed friction, "
    "with pairs just inside and outside the boundary",
)
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    result = Result("friction_margin")
    spec = QUICK if quick else FULL
    inertia = vehicle_inertia()
    delays = np.round(np.linspace(0.01, 2.0, 200), 6)
    table = chart(inertia, delays)
    summary = margins(inertia)
    dde = dde_runs(spec, inertia)
    sky, sky_curves = skyflock_runs(spec, inertia)
    runs = pd.concat([dde, sky], ignore_index=True)
    save_table(result, out, "margins", summary)
    save_table(result, out, "chart", table)
    save_table(result, out, "runs", runs)
    save_figure(result, out, plot(table, runs, sky_curves, inertia))
    return report(out, quick)


@reporter("friction_margin")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "friction_margin", ("margins", "chart", "runs"))
    result.finding = finding(tables["margins"], tables["chart"], tables["runs"], vehicle_inertia())
    return result


def plot(table: pd.DataFrame, runs: pd.DataFrame, curves: dict, inertia: float):
    """Both charts with the simulated points, the skyflock envelopes, rates against roots."""
    import matplotlib
    from matplotlib.lines import Line2D

    colours = dict(zip(FRICTIONS, matplotlib.colormaps["viridis"](np.linspace(0, 0.9, 5)),
                       strict=True))  # fmt: skip
    markers = {"linear delay equation": ("o", 6), "skyflock olfati_saber pair": ("s", 9)}
    fig, axes = figure(13.0, 10.0, 2, 2)
    titles = {"whole-state": "Whole-state delay (design): τz̈ + ż = −k z(t−T) − c ż(t−T)",
              "neighbour-only": "Neighbour-only delay (skyflock): own state current"}  # fmt: skip
    for ax, placement in zip(axes[0], stability.PLACEMENTS, strict=True):
        handles = []
        for c in FRICTIONS:
            line = table[(table.placement == placement) & (table.friction == c)]
            k = line.critical_spring_per_s.where(line.critical_spring_per_s > 0, 1e-3)
            handles += ax.semilogy(line.delay_s, k, color=colours[c], label=f"c = {c:g}")
            if placement == "neighbour-only":
                ax.axhline(stability.delay_free_spring(c, inertia), color=colours[c], lw=0.7,
                           ls=":")  # fmt: skip
        if placement == "neighbour-only":
            handles.append(Line2D([], [], color="grey", lw=0.7, ls=":",
                                  label="(1 + c)/τ: stable at any delay below"))  # fmt: skip
        else:
            limit = float(stability.friction_delay_limit(max(FRICTIONS), inertia))
            ax.annotate(f"c = {max(FRICTIONS):g}: no stable k\nbeyond T = {limit:.2f} s",
                        (limit, 0.15), (limit + 0.08, 0.25), fontsize="small",
                        arrowprops={"arrowstyle": "->", "lw": 0.7})  # fmt: skip
        here = runs[runs.placement == placement]
        for source, (marker, size) in markers.items():
            for inside in (True, False):
                pick = here[(here.source == source) & (here.inside == inside)]
                if pick.empty:
                    continue
                edge = [colours[c] for c in pick.friction]
                ax.scatter(pick.delay_s, pick.spring_per_s, marker=marker, s=size**2, zorder=3,
                           edgecolors=edge, facecolors=edge if inside else "none")  # fmt: skip
                handles.append(Line2D([], [], ls="", marker=marker, markersize=size,
                                      color="grey", markerfacecolor="grey" if inside else "none",
                                      label=f"{source}, k = {FACTORS[0 if inside else 1]:g} "
                                            "k*"))  # fmt: skip
        ax.set_ylim(0.1, 200)
        ax.set_xlim(0, 2)
        ax.set_xlabel("delay T (s)")
        ax.set_ylabel("critical spring k* (1/s)")
        ax.set_title(titles[placement] + f", τ = {inertia:g} s", fontsize="medium")
        ax.legend(handles=handles, fontsize="small", ncol=2, loc="upper right")
    ax = axes[1][0]
    shown = max(t for _, _, t, _ in curves)
    handles = {}
    for (_, c, t, f), (times, gap) in curves.items():
        if t == shown:
            peak_t, peaks = stability.envelope(times, gap)
            ax.semilogy(peak_t, peaks / abs(gap[0]), color=colours[c], marker=".", ms=3,
                        ls="-" if f < 1 else "--")  # fmt: skip
            handles[c] = Line2D([], [], color=colours[c], label=f"c = {c:g}")
    fit_end = LINEAR_LIMIT / START_GAP
    ax.axhline(fit_end, color="grey", lw=0.7, ls=":")
    ax.text(0.98, fit_end / 1.2, f"{LINEAR_LIMIT * 100:g} cm from d: the fits stop",
            transform=ax.get_yaxis_transform(), ha="right", va="top", fontsize="small",
            color="grey")  # fmt: skip
    ax.set_ylim(top=max(ax.get_ylim()[1], 8 * fit_end))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("envelope of |pair distance − d| / initial")
    ax.set_title(f"skyflock pairs, neighbour-only, T = {shown:g} s: envelope (peaks of |z|),\n"
                 f"solid k = {FACTORS[0]:g} k*, dashed k = {FACTORS[1]:g} k*",
                 fontsize="medium")  # fmt: skip
    ax.legend(handles=list(handles.values()), fontsize="small", ncol=len(handles),
              loc="upper left")  # fmt: skip
    ax = axes[1][1]
    for source, (marker, size) in markers.items():
        pick = runs[runs.source == source]
        ax.scatter(pick.expected_rate_per_s, pick.fitted_rate_per_s, marker=marker, s=size**2,
                   facecolors="none", edgecolors=[colours[c] for c in pick.friction],
                   label=source)  # fmt: skip
    span = np.abs(runs[["expected_rate_per_s", "fitted_rate_per_s"]].to_numpy()).max() * 1.1
    ax.plot([-span, span], [-span, span], color="grey", lw=0.8, label="equal")
    ax.axhline(0, color="grey", lw=0.5)
    ax.axvline(0, color="grey", lw=0.5)
    ax.set_xlabel("rightmost root Re s (1/s; skyflock: of its 1 ms Euler scheme)")
    ax.set_ylabel("fitted envelope growth rate (1/s)")
    ax.set_title("Simulated growth against the characteristic root", fontsize="medium")
    ax.legend(fontsize="small")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def finding(summary: pd.DataFrame, chart_table: pd.DataFrame, runs: pd.DataFrame,
            inertia: float) -> str:  # fmt: skip
    """What the margins, the chart and the runs show, read from the tables."""
    whole = summary[summary.placement == "whole-state"].set_index("friction")
    own = summary[summary.placement == "neighbour-only"].set_index("friction")
    top = max(FRICTIONS)

    def listing(part, column, fmt="{:.2f}"):
        return ", ".join(fmt.format(part.loc[c, column]) for c in FRICTIONS)

    frictions = ", ".join(f"{c:g}" for c in FRICTIONS)
    ok = runs.decays == runs.inside
    dde, sky = (runs[runs.source == s] for s in ("linear delay equation",
                                                 "skyflock olfati_saber pair"))  # fmt: skip
    none_stable = runs[~np.isfinite(runs.spring_over_critical)]

    def tally(part):
        inside, outside = part[part.inside], part[~part.inside]
        return (f"{int(inside.decays.sum())} of {len(inside)} inside decay and "
                f"{int((~outside.decays).sum())} of {len(outside)} outside grow")  # fmt: skip

    def error(part):
        return float((part.fitted_rate_per_s - part.expected_rate_per_s).abs().max())

    by_friction = chart_table.pivot_table("critical_spring_per_s", ["placement", "delay_s"],
                                          "friction")  # fmt: skip
    widens = bool((np.diff(by_friction.loc["neighbour-only"].to_numpy(), axis=1) > 0).all())
    grid = np.linspace(0.0, 3.0, 301)
    best = grid[np.argmax(stability.critical_spring(1.0, grid, inertia, "whole-state"))]
    text = (
        f"Pair with inertia τ = {inertia:g} s, friction c = {frictions}. Design's whole-state "
        f"form: k* at T = 1 s is {listing(whole, 'k_star_1s_per_s')} 1/s (×"
        f"{listing(whole, 'widening_1s')} of the frictionless value): friction widens the "
        f"stable range up to c = {best:.2f} at T = 1 s and narrows it beyond (c = {top:g} is "
        f"{'below' if whole.loc[top, 'widening_1s'] < 1 else 'above'} c = 0), and with c = "
        f"{top:g} no spring is stable beyond T = {whole.loc[top, 'no_stable_spring_beyond_s']:.2f}"
        f" s; at small delays k*·T → 1 + c. skyflock's neighbour-only form: k* at T = 1 s is "
        f"{listing(own, 'k_star_1s_per_s')} 1/s (×{listing(own, 'widening_1s')}), friction "
        f"{'widens it at every charted delay' if widens else 'does not widen it everywhere'}"
        ", and k < (1 + c)/τ is stable at every delay. Simulated: "
        f"linear delay equation {tally(dde)}, fitted growth within {error(dde):.1e} 1/s of the "
        f"rightmost root; skyflock's Olfati-Saber pair (c1 = 0, c2 = 1/τ, 1 ms steps) "
        f"{tally(sky)}, within {error(sky):.1e} 1/s of the root of its Euler scheme "
        f"(the continuous root differs by up to "
        f"{(sky.expected_rate_per_s - sky.root_real_per_s).abs().max():.1e} 1/s)."
    )
    if len(none_stable):
        text += (f" Where no spring is stable (whole-state, c = {top:g}, T = "
                 f"{', '.join(f'{t:g}' for t in none_stable.delay_s)} s) the pair at "
                 f"k = {NO_STABLE_SPRING:g} 1/s grows at "
                 f"{', '.join(f'{r:.3f}' for r in none_stable.fitted_rate_per_s)}"
                 " 1/s.")  # fmt: skip
    if not ok.all():
        bad = runs[~ok]
        text += (" Disagreement: " + "; ".join(
            f"{r.source} {r.placement} c = {r.friction:g}, T = {r.delay_s:g} s at "
            f"{r.spring_over_critical:g} k* {'decays' if r.decays else 'grows'}"
            for r in bad.itertuples()) + ".")  # fmt: skip
    return text
