"""The delayed agent pair with inertia and delayed friction (DESIGN section 3, the linear
reading of Virágh et al. 2014's stability claim; derivation in docs/stability.md).

The relative coordinate z (m) of a pair of agents with velocity time constant ``inertia`` tau
(s), spring ``spring`` k (1/s: commanded velocity per metre) and friction ``friction`` c
(dimensionless: commanded velocity per m/s of velocity difference), with a communication
delay T (s), obeys one of two equations:

- ``"whole-state"`` (the design's form; each agent also uses its own state T old):
  tau z'' + z' = -k z(t - T) - c z'(t - T);
- ``"neighbour-only"`` (skyflock's placement, docs/model.md section 3: own state current,
  the partner's T old): tau z'' + z' = -(k/2) [z + z(t - T)] - (c/2) [z' + z'(t - T)].

k and c are the pair's gains: both forms read tau z'' + (1 + c) z' + k z = 0 without delay,
and each link carries k/2 and c/2. The characteristic function is P(s) + Q(s) e^{-sT} with

    whole-state:     P = tau s^2 + s,                    Q = k + c s,
    neighbour-only:  P = tau s^2 + s + (k + c s) / 2,    Q = (k + c s) / 2.

On s = i omega the modulus condition |P| = |Q| gives k(omega) in closed form and the phase
condition e^{-i omega T} = -P / Q gives T(omega) (Cooke and van den Driessche 1986 for the
crossing direction). The pair is stable iff k < k*(T) (``critical_spring``).
"""

from __future__ import annotations

import math

import numpy as np

PLACEMENTS = ("whole-state", "neighbour-only")


def _check(placement: str) -> None:
    if placement not in PLACEMENTS:
        raise ValueError(f"placement must be one of {PLACEMENTS}, not {placement!r}")


def lowest_frequency(friction, inertia=1.0, placement: str = "whole-state"):
    """Lowest crossing frequency omega (rad/s) on the boundary: sqrt(c^2 - 1) / tau for the
    whole-state form with c > 1 (where k(omega) reaches 0), else 0."""
    _check(placement)
    c = np.asarray(friction, dtype=float)
    if placement == "neighbour-only":
        return np.zeros_like(c + inertia)
    return np.sqrt(np.maximum(c * c - 1.0, 0.0)) / inertia


def boundary(omega, friction, inertia=1.0, placement: str = "whole-state"):
    """The stability boundary in the (T, k) plane, parametrised by the crossing frequency.

    Args:
        omega: crossing frequency (rad/s), any shape, above ``lowest_frequency``.
        friction, inertia: c (dimensionless) and tau (s), broadcast against omega.
        placement: ``"whole-state"`` or ``"neighbour-only"``.

    Returns:
        (k, T): spring (1/s) and delay (s) at which s = i omega solves the characteristic
        equation (first branch, 0 < omega T < 2 pi), arrays of the broadcast shape.
        whole-state: k = omega sqrt(tau^2 omega^2 + 1 - c^2); neighbour-only:
        k = tau omega^2 + (1 + c)/tau; both: omega T = atan2(c omega, k) + pi - arg P(i omega).
    """
    _check(placement)
    w = np.asarray(omega, dtype=float)
    c = np.asarray(friction, dtype=float)
    tau = np.asarray(inertia, dtype=float)
    if placement == "whole-state":
        k = w * np.sqrt(np.maximum(tau * tau * w * w + 1.0 - c * c, 0.0))
        real, imag = -tau * w * w, w  # P(i omega) = -tau omega^2 + i omega
    else:
        k = tau * w * w + (1.0 + c) / tau
        real, imag = k / 2.0 - tau * w * w, w * (1.0 + c / 2.0)
    # e^{-i omega T} = -P/Q: omega T = arg Q - arg(-P), with arg P in (0, pi) as Im P > 0
    phase = np.arctan2(c * w, k) + math.pi - np.arctan2(imag, real)
    return k, phase / w


def crossing_frequency(spring, friction, inertia=1.0, placement: str = "whole-state"):
    """omega (rad/s) at which a root can cross the imaginary axis for spring k (1/s): the
    positive root of |P(i omega)|^2 = |Q(i omega)|^2; NaN when there is none (neighbour-only
    with k <= (1 + c)/tau). Whole-state: omega^2 = [c^2 - 1 + sqrt((1 - c^2)^2 + 4 tau^2 k^2)]
    / (2 tau^2); neighbour-only: omega^2 = (tau k - 1 - c) / tau^2."""
    _check(placement)
    k = np.asarray(spring, dtype=float)
    c = np.asarray(friction, dtype=float)
    tau = np.asarray(inertia, dtype=float)
    if placement == "whole-state":
        b = c * c - 1.0
        w2 = (b + np.sqrt(b * b + 4.0 * tau * tau * k * k)) / (2.0 * tau * tau)
    else:
        w2 = (tau * k - 1.0 - c) / (tau * tau)
    with np.errstate(invalid="ignore"):
        return np.where(w2 > 0.0, np.sqrt(np.where(w2 > 0.0, w2, 1.0)), np.nan)


def critical_delay(spring, friction, inertia=1.0, placement: str = "whole-state"):
    """T*(k) (s), closed form: the pair is stable for delays below it and unstable above
    (every crossing is destabilising); inf where no root ever crosses (neighbour-only with
    k <= (1 + c)/tau: stable at every delay)."""
    w = crossing_frequency(spring, friction, inertia, placement)
    finite = np.isfinite(w)
    _, delay = boundary(np.where(finite, w, 1.0), friction, inertia, placement)
    return np.where(finite, delay, np.inf)


def friction_delay_limit(friction, inertia=1.0):
    """Whole-state form: the delay T_c (s) beyond which no spring k > 0 is stable, inf for
    c <= 1. At k -> 0 the friction factor tau s + 1 + c e^{-sT} crosses at
    omega = sqrt(c^2 - 1)/tau, omega T_c = pi/2 + atan(1/(tau omega))."""
    c = np.asarray(friction, dtype=float)
    w = lowest_frequency(c, inertia)
    with np.errstate(divide="ignore"):
        limit = (math.pi / 2.0 + np.arctan(1.0 / (inertia * w))) / w
    return np.where(c > 1.0, limit, np.inf)


def delay_free_spring(friction, inertia=1.0):
    """Neighbour-only form: the spring (1/s) below which the pair is stable at every delay,
    (1 + c)/tau; it is also k*(T) as T -> inf."""
    return (1.0 + np.asarray(friction, dtype=float)) / inertia


def critical_spring(delay, friction, inertia=1.0, placement: str = "whole-state"):
    """k*(T) (1/s): the pair is stable for 0 < k < k*(T) and unstable above.

    Vectorised over ``delay`` (s), ``friction`` and ``inertia`` (broadcast). T(omega) on the
    boundary falls monotonically in omega and k(omega) rises, so k*(T) is k(omega) at the
    omega where T(omega) = T, found by bisection in log omega (64 halvings). inf at T <= 0;
    0 for the whole-state form beyond ``friction_delay_limit`` (no spring is stable there).
    """
    _check(placement)
    delay, c, tau = np.broadcast_arrays(*(np.asarray(a, dtype=float)
                                          for a in (delay, friction, inertia)))  # fmt: skip
    low = np.log(np.maximum(lowest_frequency(c, tau, placement) * (1 + 1e-12), 1e-9 / tau))
    high = np.log(1e9 / np.minimum(tau, 1.0) + 1e6 / np.maximum(delay, 1e-12))
    for _ in range(64):
        mid = 0.5 * (low + high)
        _, t_mid = boundary(np.exp(mid), c, tau, placement)
        above = t_mid > delay  # T falls with omega: the root is at higher omega
        low, high = np.where(above, mid, low), np.where(above, high, mid)
    k, _ = boundary(np.exp(0.5 * (low + high)), c, tau, placement)
    if placement == "whole-state":
        k = np.where(delay >= friction_delay_limit(c, tau), 0.0, k)
    k = np.where(delay <= 0.0, np.inf, k)
    return k[()] if k.ndim == 0 else k


def pair_matrices(spring: float, friction: float, inertia: float = 1.0,
                  placement: str = "whole-state") -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(A_now, A_delayed), (2, 2) each: y' = A_now y(t) + A_delayed y(t - T) for
    y = (z, z') in (m, m/s), the module docstring's equations in first-order form."""
    _check(placement)
    k, c, tau = spring, friction, inertia
    share = 0.5 if placement == "neighbour-only" else 0.0  # of k, c acting on the current state
    now = np.array([[0.0, 1.0], [-share * k / tau, -(1.0 + share * c) / tau]])
    delayed = np.array([[0.0, 0.0], [-(1.0 - share) * k / tau, -(1.0 - share) * c / tau]])
    return now, delayed


def characteristic(s, spring, friction, inertia=1.0, delay=0.0,
                   placement: str = "whole-state"):  # fmt: skip
    """P(s) + Q(s) e^{-sT} (s: complex, 1/s) of the module docstring, over tau (so it equals
    det(s I - A_now - A_delayed e^{-sT}) of ``pair_matrices``)."""
    _check(placement)
    s = np.asarray(s, dtype=complex)
    k, c, tau = spring, friction, inertia
    q = k + c * s
    p = tau * s * s + s
    if placement == "neighbour-only":
        p, q = p + q / 2.0, q / 2.0
    return (p + q * np.exp(-s * delay)) / tau


def chebyshev(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points x_j = cos(pi j / n), j = 0..n, and the (n+1, n+1) differentiation
    matrix on them (Trefethen 2000, Spectral Methods in MATLAB, cheb.m)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    weight = np.ones(n + 1)
    weight[0] = weight[-1] = 2.0
    weight *= (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    diff = np.outer(weight, 1.0 / weight) / (dx + np.eye(n + 1))
    diff -= np.diag(diff.sum(axis=1))
    return x, diff


def roots(now: np.ndarray, delayed: np.ndarray, delay: float, nodes: int = 40) -> np.ndarray:
    """Characteristic roots (1/s) of y' = A_now y(t) + A_delayed y(t - T), rightmost first.

    The solution operator's generator on C([-T, 0]) is collocated at ``nodes`` + 1 Chebyshev
    points (Breda, Maset and Vermiglio 2005, SIAM J. Sci. Comput. 27(2)); its eigenvalues
    approximate the rightmost roots, and each of the rightmost ones is polished by Newton's
    method on det(s I - A_now - A_delayed e^{-sT}). Roots that do not polish are dropped.
    """
    dim = len(now)
    if delay <= 0.0:
        return np.sort_complex(np.linalg.eigvals(now + delayed))[::-1]
    _, diff = chebyshev(nodes)
    gen = np.kron(diff * (2.0 / delay), np.eye(dim))  # theta = T (x - 1) / 2 in [-T, 0]
    gen[:dim] = 0.0
    gen[:dim, :dim] = now  # theta = 0: the equation itself
    gen[:dim, -dim:] = delayed  # theta = -T
    guesses = np.linalg.eigvals(gen)
    guesses = guesses[np.argsort(-guesses.real)][: 6 * dim]
    found = []
    for s in guesses:
        for _ in range(50):
            e = np.exp(-s * delay)
            mat = s * np.eye(dim) - now - delayed * e
            slope = np.eye(dim) + delay * delayed * e
            try:
                step = 1.0 / np.trace(np.linalg.solve(mat, slope))
            except (np.linalg.LinAlgError, ZeroDivisionError):
                break  # det(mat) = 0 to working precision: s is a root
            s = s - step
            if abs(step) < 1e-13 * max(1.0, abs(s)):
                break
        e = np.exp(-s * delay)
        residual = abs(np.linalg.det(s * np.eye(dim) - now - delayed * e))
        if residual < 1e-8 * (1.0 + abs(s)) ** dim:
            found.append(complex(s.real, abs(s.imag)))  # one of each conjugate pair
    found.sort(key=lambda r: -r.real)
    distinct = [r for i, r in enumerate(found)
                if all(abs(r - q) > 1e-9 * (1.0 + abs(r)) for q in found[:i])]  # fmt: skip
    return np.array(distinct)


def euler_root(now: np.ndarray, delayed: np.ndarray, delay: float, step: float,
               guess: complex) -> complex:  # fmt: skip
    """The root s (1/s) of the explicit-Euler discretisation y_{n+1} = y_n + h (A_now y_n +
    A_delayed y_{n-L}), h = ``step`` s, L = T/h whole: z = e^{s h} solves
    det((z - 1)/h I - A_now - A_delayed z^{-L}) = 0. Newton's method from ``guess`` (the
    continuous root); the envelope of the discrete solution grows as e^{Re(s) t}.
    This is skyflock's own scheme with a refresh every step (sim/step.py, docs/model.md)."""
    dim = len(now)
    s = complex(guess)
    for _ in range(50):
        grow, e = np.exp(s * step), np.exp(-s * delay)
        mat = (grow - 1.0) / step * np.eye(dim) - now - delayed * e
        slope = grow * np.eye(dim) + delay * delayed * e
        change = 1.0 / np.trace(np.linalg.solve(mat, slope))
        s -= change
        if abs(change) < 1e-13 * max(1.0, abs(s)):
            break
    return complex(s.real, abs(s.imag))


def rightmost_root(spring: float, friction: float, inertia: float = 1.0, delay: float = 0.0,
                   placement: str = "whole-state", nodes: int = 40) -> complex:  # fmt: skip
    """The rightmost characteristic root (1/s, imaginary part >= 0) of the pair, computed
    numerically (``roots``), independent of the closed-form boundary."""
    now, delayed = pair_matrices(spring, friction, inertia, placement)
    return complex(roots(now, delayed, delay, nodes)[0])


def integrate_pair(spring: float, friction: float, inertia: float, delay: float,
                   placement: str, duration: float, step: float = 0.01,
                   start: float = 1.0) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Integrate the pair's delay equation directly (classical Runge-Kutta, method of steps).

    The history is z = ``start`` (m), z' = 0 for t <= 0. The step is T/ceil(T/step) so that
    the delay is a whole number of steps; the delayed state at half steps comes from cubic
    Hermite interpolation of the stored states and slopes (fourth order overall).

    Returns:
        times (n,) in s and z (n,) in m.
    """
    _check(placement)
    k, c, tau = spring, friction, inertia
    share = 0.5 if placement == "neighbour-only" else 0.0

    def slope(y, old):  # (z, z') -> (z', z''), straight from the equation
        accel = (-y[1] - k * (share * y[0] + (1 - share) * old[0])
                 - c * (share * y[1] + (1 - share) * old[1])) / tau  # fmt: skip
        return np.array([y[1], accel])

    lag = max(math.ceil(delay / step - 1e-9), 1)
    h = delay / lag
    n = round(duration / h)
    ys = np.empty((n + 1 + lag, 2))
    fs = np.zeros((n + 1 + lag, 2))  # slopes; the constant history has none
    ys[: lag + 1] = (start, 0.0)  # index lag is t = 0
    for i in range(lag, lag + n):
        a, b = ys[i - lag], ys[i - lag + 1]  # delayed states at t - T and t - T + h
        end = fs[i - lag + 1] if i > 2 * lag - 1 else 0.0  # the history's own slope at t = 0
        mid = 0.5 * (a + b) + h * (fs[i - lag] - end) / 8.0
        y = ys[i]
        k1 = slope(y, a)
        fs[i] = k1
        k2 = slope(y + 0.5 * h * k1, mid)
        k3 = slope(y + 0.5 * h * k2, mid)
        k4 = slope(y + h * k3, b)
        ys[i + 1] = y + h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
    fs[lag + n] = slope(ys[lag + n], ys[n])
    return np.arange(n + 1) * h, ys[lag:, 0]


def envelope(t: np.ndarray, signal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The peaks of |signal| (its local maxima): their times (s) and values, (m,) each."""
    mag = np.abs(np.asarray(signal, dtype=float))
    peak = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] > mag[2:])) + 1
    return np.asarray(t)[peak], mag[peak]


def envelope_rate(t: np.ndarray, signal: np.ndarray, start: float = 0.0,
                  limit: float = np.inf) -> float:  # fmt: skip
    """Growth rate (1/s) of an oscillation's envelope: a least-squares line through the log
    of the peaks of |signal| from ``start`` (s) on, stopping at the first peak above
    ``limit`` (the end of the linear range). Raises if fewer than 3 peaks remain."""
    times, peaks = envelope(t, signal)
    keep = times >= start
    times, peaks = times[keep], peaks[keep]
    over = np.flatnonzero(peaks > limit)
    stop = over[0] if over.size else len(peaks)
    if stop < 3:
        raise ValueError(f"only {stop} envelope peaks after t = {start} s")
    return float(np.polyfit(times[:stop], np.log(peaks[:stop]), 1)[0])
