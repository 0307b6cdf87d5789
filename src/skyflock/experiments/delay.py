"""``delay_margin``: first-order consensus with a communication delay (Olfati-Saber and
Murray 2004, IEEE TAC 49(9), Theorem 10), against simulation just below and above the margin.

x'(t) = -L x(t - tau) on an undirected graph with Laplacian L converges to the average for
every initial condition iff tau < tau* = pi / (2 lambda_max(L)) (whole-state delay: an agent
uses its own state with the same delay as its neighbours'). The eigenmode of lambda_max
becomes oscillatory at tau*: s = i pi / (2 tau*) solves s + lambda_max e^{-s tau} = 0.

This is not how skyflock's agent model places the delay (neighbours' data are delayed, the
agent's own state is current; docs/model.md section 3). For that placement first-order
consensus has no delay margin at all, and the second-order agent pair (Olfati-Saber's lattice
linearised, k_p and k_v from ``olfati_saber.link_gains``) has

    tau*_pair = 2 atan(k_v sqrt(2 / k_p)) / sqrt(2 k_p)         (neighbour-only delay)

against tau* = atan(k_v w / k_p) / w, w^4 = 4 (k_p^2 + k_v^2 w^2), with a whole-state delay
(derivations in docs/stability.md; the closed forms are in ``skyflock.analysis.delay``). The
pair is simulated with skyflock itself (the ``olfati2006`` controller, 1 ms steps, every step
refreshed) just below and above tau*_pair. The graph of the consensus part is the
communication graph of the ``default`` preset's initial placement, so that margin is the one
of that swarm's topology.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis.delay import (
    LINEAR_LIMIT,
    delay_margin,
    growth_rate,
    pair_margin,
    pair_root,
    simulate_consensus,
    whole_state_margin,
)
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    save_table,
)
from skyflock.metrics.swarmlab import laplacian
from skyflock.sim.controllers.olfati_saber import link_gains
from skyflock.sim.init import placement


def simulate_pair(delay: float, duration: float, start_gap: float = 0.02,
                  extra: tuple[str, ...] = ()):  # fmt: skip
    """Two ``olfati2006`` agents (no target, ideal sensing, 1 ms steps, every step refreshed)
    starting at rest ``start_gap`` m beyond the lattice distance (small: phi_alpha is linear
    only within about 0.1 m of it), with a neighbour-only delay (s). ``extra`` overrides
    (applied last) change the controller or the mission. Returns record times (s) and the
    distance error |q_2 - q_1| - d (m)."""
    sc = load_scenario("olfati2006", list(extra))
    d = sc.controller.d
    spacing = d + start_gap  # a 2 x 2 grid with no jitter puts agents 0 and 1 this far apart
    traj = simulate("olfati2006", [
        "swarm.count=2", 'swarm.placement="grid"', f"swarm.extent={2 * spacing}",
        f"swarm.min_separation={spacing}", "swarm.speed=0", 'mission.kind="none"',
        "run.dt=0.001", "sensing.refresh_period=0.001",
        f"comms.delay={delay}", f"run.duration={duration}", "run.record_interval=0.01",
        *extra], metrics=False)  # fmt: skip
    gap = np.linalg.norm(traj.pos.values[:, 1] - traj.pos.values[:, 0], axis=-1) - d
    return traj.time.values, gap


def pair_runs(factors, duration: float) -> tuple[float, pd.DataFrame, dict]:
    """The pair's margin and runs at ``factors`` x margin (rounded to whole 1 ms steps)."""
    sc = load_scenario("olfati2006")
    k_p, k_v = link_gains(sc.controller, sc.controller.d)
    margin = pair_margin(k_p, k_v)
    rows, curves = [], {}
    for factor in factors:
        delay = round(factor * margin, 3)
        t, gap = simulate_pair(delay, duration)
        curves[factor] = (t, gap)
        tail = int(0.9 * len(gap))
        rows.append({"model": "agent pair, second order", "placement": "neighbour-only",
                     "margin_s": margin, "k_p": k_p, "k_v": k_v, "tau_s": delay,
                     "tau_over_margin": delay / margin,
                     "amplitude_start": float(abs(gap[0])),
                     "amplitude_end": float(np.abs(gap[tail:]).max()),
                     "converges": bool(np.abs(gap[tail:]).max() < abs(gap[0])),
                     "rate_theory_per_s": pair_root(k_p, k_v, delay).real,
                     "rate_simulated_per_s": growth_rate(t, gap, limit=LINEAR_LIMIT)})  # fmt: skip
    return margin, pd.DataFrame(rows), curves


@experiment(
    "delay_margin",
    "Delay margins of consensus and of the agent pair: converge below, diverge above",
)
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    result = Result("delay_margin")
    consensus, curves = consensus_runs(quick)
    pair_margin_s, pair, pair_curves = pair_runs((0.75, 1.25), 40.0 if quick else 80.0)
    sc = load_scenario("olfati2006")
    k_p, k_v = link_gains(sc.controller, sc.controller.d)
    margins = pd.DataFrame([
        {"model": "first-order consensus", "placement": "whole-state",
         "margin_s": consensus.margin_s[0], "source": "Olfati-Saber & Murray 2004"},
        {"model": "first-order consensus", "placement": "neighbour-only", "margin_s": math.inf,
         "source": "docs/stability.md (any connected graph)"},
        {"model": "agent pair, second order", "placement": "whole-state",
         "margin_s": whole_state_margin(k_p, k_v, 2.0), "source": "docs/stability.md"},
        {"model": "agent pair, second order", "placement": "neighbour-only",
         "margin_s": pair_margin_s, "source": "docs/stability.md, as skyflock"}])  # fmt: skip
    save_table(result, out, "margins", margins)
    save_table(result, out, "runs", pd.concat([consensus, pair], ignore_index=True))
    fig, axes = figure(13.0, 4.8, 1, 2)
    margin = consensus.margin_s[0]
    for (factor, placed), (t, spread) in curves.items():
        axes[0][0].semilogy(t / margin, spread / spread[0], label=f"τ = {factor:g} τ*, {placed}",
                            linestyle="-" if placed == "whole-state" else "--")  # fmt: skip
    axes[0][0].set_xlabel("time / τ*")
    axes[0][0].set_ylabel("disagreement |x − x̄| / initial")
    axes[0][0].set_title(f"First-order consensus, N = "
                         f"{consensus.n_agents[0]}: τ* = {margin * 1e3:.2f} ms")  # fmt: skip
    for (t, gap), row in zip(pair_curves.values(), pair.itertuples(), strict=True):
        axes[0][1].plot(t, gap, lw=0.8, label=f"τ = {row.tau_s * 1e3:.0f} ms = "
                        f"{row.tau_over_margin:.2f} τ*")  # fmt: skip
    axes[0][1].set_xlabel("time (s)")
    axes[0][1].set_ylabel("pair distance − d (m)")
    axes[0][1].set_title(f"skyflock Olfati-Saber pair, neighbour-only delay: "
                         f"τ* = {pair_margin_s * 1e3:.1f} ms")  # fmt: skip
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.tight_layout()
    save_figure(result, out, fig)
    return report(out, quick)


@reporter("delay_margin")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "delay_margin", ("margins", "runs"))
    margins = tables["margins"].set_index(["model", "placement"])["margin_s"]
    runs = tables["runs"]
    consensus = runs[runs.model == "first-order consensus"]
    pair = runs[runs.model == "agent pair, second order"]
    k_p, k_v = pair.k_p.iloc[0], pair.k_v.iloc[0]
    margin = consensus.margin_s.iloc[0]
    verdict = "; ".join(f"{r.model} ({r.placement}) {'converges' if r.converges else 'diverges'}"
                        f" at {r.tau_over_margin:.2f} τ*" for r in runs.itertuples())  # fmt: skip
    result.finding = (
        f"First-order consensus with a whole-state delay: λ_max = "
        f"{consensus.lambda_max.iloc[0]:.1f}, τ* = π/(2 λ_max) = {margin * 1e3:.2f} ms. The "
        f"Olfati-Saber pair (k_p = {k_p:.2f} s⁻², k_v = {k_v:.3f} s⁻¹) has τ* = "
        f"{margins['agent pair, second order', 'neighbour-only'] * 1e3:.1f} ms with skyflock's "
        f"neighbour-only delay, "
        f"{margins['agent pair, second order', 'whole-state'] * 1e3:.1f} ms with a whole-state "
        f"delay. Simulated: {verdict}."
    )
    return result


def consensus_runs(quick: bool) -> tuple[pd.DataFrame, dict]:
    """x' = -L x(t - tau) on the default placement's graph at 0.5, 0.9, 1.1 tau*, and the
    neighbour-only placement at 1.1 and 5 tau* (it converges at any delay)."""
    sc = load_scenario("default", ["swarm.count=40" if quick else "swarm.count=100"])
    lap = laplacian(placement(sc), sc.comms.range)
    if np.linalg.eigvalsh(lap)[1] < 1e-9:
        raise RuntimeError("the placement's communication graph is not connected")
    margin = delay_margin(lap)
    x0 = np.random.default_rng(0).normal(size=len(lap))
    rows, curves = [], {}
    for factor, placed in ((0.5, "whole-state"), (0.9, "whole-state"), (1.1, "whole-state"),
                           (1.1, "neighbour-only"), (5.0, "neighbour-only")):  # fmt: skip
        t, spread = simulate_consensus(lap, factor * margin, 60 * margin, x0,
                                       neighbour_only=placed == "neighbour-only")  # fmt: skip
        curves[(factor, placed)] = (t, spread)
        rows.append({"model": "first-order consensus", "placement": placed,
                     "margin_s": margin, "lambda_max": float(np.linalg.eigvalsh(lap)[-1]),
                     "n_agents": len(lap), "tau_s": factor * margin, "tau_over_margin": factor,
                     "amplitude_start": spread[0], "amplitude_end": spread[-1],
                     "converges": bool(spread[-1] < spread[0])})  # fmt: skip
    return pd.DataFrame(rows), curves
