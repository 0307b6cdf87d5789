"""Delay margins of first-order consensus and of the Olfati-Saber agent pair, in closed form,
and the reference integration of the delay equation (derivations in docs/stability.md).

x'(t) = -L x(t - tau) on an undirected graph with Laplacian L converges to the average for
every initial condition iff tau < tau* = pi / (2 lambda_max(L)) (Olfati-Saber and Murray 2004,
IEEE TAC 49(9), Theorem 10; whole-state delay: an agent uses its own state with the same delay
as its neighbours'). With skyflock's placement (neighbours' data delayed, own state current;
docs/model.md section 3) first-order consensus has no delay margin at all, and the
second-order agent pair (Olfati-Saber's lattice linearised, spring k_p, damping k_v) has

    tau*_pair = 2 atan(k_v sqrt(2 / k_p)) / sqrt(2 k_p)         (neighbour-only delay)

against tau* = atan(k_v w / k_p) / w, w^4 = 4 (k_p^2 + k_v^2 w^2), with a whole-state delay.
The ``delay_margin`` experiment checks them against simulation.
"""

from __future__ import annotations

import math

import numpy as np


def delay_margin(lap: np.ndarray) -> float:
    """tau* = pi / (2 lambda_max(L)) in s (first-order consensus, whole-state delay)."""
    return math.pi / (2.0 * np.linalg.eigvalsh(lap)[-1])


def simulate_consensus(lap: np.ndarray, tau: float, duration: float, x0: np.ndarray,
                       steps_per_delay: int = 200,
                       neighbour_only: bool = False) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Integrate x' = -L x(t - tau) (x = x0 for t <= 0) by explicit Euler with
    tau / dt = ``steps_per_delay`` (the delayed state is the one steps_per_delay + 1 steps
    back, a delay of tau + dt); returns times (s) and the disagreement |x - mean(x)|.
    With ``neighbour_only``, x' = -D x(t) + A x(t - tau) (own state current, as skyflock)."""
    degree = np.diag(lap) if neighbour_only else np.zeros(len(lap))
    coupling = lap - np.diag(degree)  # -A when neighbour_only, else L
    dt = tau / steps_per_delay
    n_steps = round(duration / dt)
    history = np.repeat(x0[None], steps_per_delay + 1, axis=0)  # ring of delayed states
    x = x0.copy()
    out = np.empty(n_steps + 1)
    out[0] = np.linalg.norm(x - x.mean())
    for k in range(n_steps):
        slot = k % (steps_per_delay + 1)  # holds x from steps_per_delay + 1 steps ago
        step = dt * (coupling @ history[slot] + degree * x)
        history[slot] = x
        x = x - step
        out[k + 1] = np.linalg.norm(x - x.mean())
    return np.arange(n_steps + 1) * dt, out


def pair_margin(k_p: float, k_v: float) -> float:
    """tau* (s) of the agent pair with a neighbour-only delay: the difference mode
    s^2 + (k_v s + k_p)(1 + e^{-s tau}) = 0 crosses the imaginary axis at w = sqrt(2 k_p)."""
    omega = math.sqrt(2.0 * k_p)
    return 2.0 * math.atan(k_v * omega / k_p) / omega


def pair_root(k_p: float, k_v: float, tau: float) -> complex:
    """The rightmost root (1/s) of the pair's difference mode s^2 + (k_v s + k_p)(1 + e^{-s tau})
    = 0, by Newton's method from the delay-free root -k_v + i sqrt(2 k_p - k_v^2)."""
    s = complex(-k_v, math.sqrt(max(2.0 * k_p - k_v * k_v, 0.0)))
    for _ in range(100):
        e = np.exp(-s * tau)
        f = s * s + (k_v * s + k_p) * (1.0 + e)
        step = f / (2.0 * s + k_v * (1.0 + e) - (k_v * s + k_p) * tau * e)
        s -= step
        if abs(step) < 1e-14:
            break
    return complex(s)


LINEAR_LIMIT = 0.1  # m: the pair's forces are close to linear within this of d


def growth_rate(t: np.ndarray, signal: np.ndarray, window: float = 2.0,
                limit: float = np.inf) -> float:  # fmt: skip
    """Exponential growth rate (1/s) of an oscillation: a line through the log of its
    envelope (the largest |signal| per ``window`` s), skipping the first two windows and
    stopping before the first window whose envelope exceeds ``limit`` (the linear regime)."""
    per = max(round(float(window / (t[1] - t[0]))), 1)
    n = len(signal) // per * per
    env = np.abs(signal[:n]).reshape(-1, per).max(axis=1)
    times = t[:n].reshape(-1, per)[:, 0]
    over = np.flatnonzero(env > limit)
    stop = max(int(over[0]) if over.size else len(env), 5)
    return float(np.polyfit(times[2:stop], np.log(env[2:stop]), 1)[0])


def whole_state_margin(k_p: float, k_v: float, lam: float) -> float:
    """tau* (s) of the mode s^2 + lam (k_v s + k_p) e^{-s tau} = 0 (second-order consensus,
    whole-state delay, Laplacian eigenvalue lam; the pair has lam = 2)."""
    a = (lam * k_v) ** 2
    omega = math.sqrt((a + math.sqrt(a * a + 4.0 * (lam * k_p) ** 2)) / 2.0)
    return math.atan(k_v * omega / k_p) / omega


def regular_mode_margin(k_p: float, k_v: float, degree: float, mu: float) -> float:
    """tau* (s) of s^2 + (k_v s + k_p)(degree - mu e^{-s tau}) = 0: second-order consensus
    with a neighbour-only delay on a degree-regular graph, adjacency eigenvalue mu
    (|mu| <= degree); inf if the mode never reaches the imaginary axis. On s = i w the
    crossing needs |degree - w^2 / (k_p + i k_v w)| = |mu|; the delay is the phase over w."""
    from scipy.optimize import brentq

    def gap(w):
        return abs(degree - w * w / (k_p + 1j * k_v * w)) - abs(mu)

    grid = np.geomspace(1e-6, 1e3, 20000) * math.sqrt(k_p)
    values = np.array([gap(w) for w in grid])
    best = math.inf
    for k in np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:])):
        w = brentq(gap, grid[k], grid[k + 1], xtol=1e-14)
        rotation = (degree - w * w / (k_p + 1j * k_v * w)) / mu  # = e^{-i w tau}
        best = min(best, (-np.angle(rotation)) % (2 * math.pi) / w)
    return best
