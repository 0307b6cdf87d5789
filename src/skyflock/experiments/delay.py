"""``delay_margin``: first-order consensus with a communication delay (Olfati-Saber and
Murray 2004, IEEE TAC 49(9), Theorem 10), against simulation just below and above the margin.

x'(t) = -L x(t - tau) on an undirected graph with Laplacian L converges to the average for
every initial condition iff tau < tau* = pi / (2 lambda_max(L)) (whole-state delay: an agent
uses its own state with the same delay as its neighbours'). The eigenmode of lambda_max
becomes oscillatory at tau*: s = i pi / (2 tau*) solves s + lambda_max e^{-s tau} = 0.

This is not how skyflock's agent model places the delay (neighbours' data are delayed, the
agent's own state is current; docs/model.md section 3); the derivation for that placement is in
docs/stability.md. The graph here is the communication graph of the ``default`` preset's
initial placement, so the margin is the one of that swarm's topology.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.config import load_scenario
from skyflock.experiments.base import Result, experiment, figure, save_figure, save_table
from skyflock.metrics.swarmlab import laplacian
from skyflock.sim.init import placement


def delay_margin(lap: np.ndarray) -> float:
    """tau* = pi / (2 lambda_max(L)) in s (first-order consensus, whole-state delay)."""
    return math.pi / (2.0 * np.linalg.eigvalsh(lap)[-1])


def simulate_consensus(lap: np.ndarray, tau: float, duration: float, x0: np.ndarray,
                       steps_per_delay: int = 200) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Integrate x' = -L x(t - tau) (x = x0 for t <= 0) by explicit Euler with
    tau / dt = ``steps_per_delay`` (the delayed state is the one steps_per_delay + 1 steps
    back, a delay of tau + dt); returns times (s) and the disagreement |x - mean(x)|."""
    dt = tau / steps_per_delay
    n_steps = round(duration / dt)
    history = np.repeat(x0[None], steps_per_delay + 1, axis=0)  # ring of delayed states
    x = x0.copy()
    out = np.empty(n_steps + 1)
    out[0] = np.linalg.norm(x - x.mean())
    for k in range(n_steps):
        slot = k % (steps_per_delay + 1)  # holds x from steps_per_delay + 1 steps ago
        step = dt * (lap @ history[slot])
        history[slot] = x
        x = x - step
        out[k + 1] = np.linalg.norm(x - x.mean())
    return np.arange(n_steps + 1) * dt, out


@experiment(
    "delay_margin", "Consensus delay margin pi/(2 lambda_max): converge below, diverge above"
)
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    sc = load_scenario("default", ["swarm.count=40" if quick else "swarm.count=100"])
    lap = laplacian(placement(sc), sc.comms.range)
    if np.linalg.eigvalsh(lap)[1] < 1e-9:
        raise RuntimeError("the placement's communication graph is not connected")
    margin = delay_margin(lap)
    x0 = np.random.default_rng(0).normal(size=len(lap))
    result = Result("delay_margin")
    rows, curves = [], {}
    for factor in (0.5, 0.9, 1.1):
        t, spread = simulate_consensus(lap, factor * margin, 60 * margin, x0)
        curves[factor] = (t, spread)
        growth = math.log(spread[-1] / spread[0]) / t[-1]
        rows.append({"tau_over_margin": factor, "tau_s": factor * margin,
                     "disagreement_end": spread[-1], "growth_rate_per_s": growth,
                     "converges": bool(spread[-1] < spread[0])})  # fmt: skip
    table = pd.DataFrame(rows)
    table.insert(0, "margin_s", margin)
    table.insert(1, "lambda_max", float(np.linalg.eigvalsh(lap)[-1]))
    save_table(result, out, "runs", table)
    fig, ax = figure()
    for factor, (t, spread) in curves.items():
        ax.semilogy(t / margin, spread / spread[0], label=f"τ = {factor:g} τ*")
    ax.set_xlabel("time / τ*")
    ax.set_ylabel("disagreement |x − x̄| / initial")
    ax.set_title(f"First-order consensus on {len(lap)} drones, τ* = {margin * 1e3:.2f} ms")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    save_figure(result, out, fig)
    verdict = "; ".join(f"{'converges' if r['converges'] else 'diverges'} at "
                        f"{r['tau_over_margin']:g} τ*" for _, r in table.iterrows())  # fmt: skip
    result.finding = (
        f"With λ_max = {table['lambda_max'][0]:.1f} the margin is "
        f"τ* = π/(2 λ_max) = {margin * 1e3:.2f} ms; the simulation {verdict}."
    )
    return result
