"""The GPS error process (inner noise), DESIGN section 2 step 4.

Per agent and axis, a damped oscillator driven by white noise, stepped every t_s = h:

    rate <- rate - lambda*h*rate - k*h*err + sqrt(2*lambda*sigma_gps*h) * xi
    err  <- err + h*rate

``err`` (m) is added to the measured position, ``rate`` (m/s) to the measured velocity.
In the continuous limit the stationary variances per axis are Var(rate) = sigma_gps and
Var(err) = sigma_gps / k; :func:`stationary_covariance` gives the exact values of the
discrete process, which is what the simulator starts from and what the tests check.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from skyflock import rng
from skyflock.config.rules import gps_transition
from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.sim.state import Var

STATE = (
    Var("own_err", ("N", "D"), np.float64, None, "m, GPS error of the drone's own measurement"),
    Var("own_rate", ("N", "D"), np.float64, None, "m/s, its rate"),
    Var("sent_err", ("N", "D"), np.float64, None, "m, GPS error of the broadcast copy"),
    Var("sent_rate", ("N", "D"), np.float64, None, "m/s, its rate"),
)


def initial_values(sc: Scenario, model, z, made) -> dict[str, np.ndarray]:
    """Both GPS error processes drawn from their stationary distribution (stream "gps":
    the own process first, then the broadcast one)."""
    gen = rng.stream(sc.run.seed, "gps")
    s = sc.sensing
    args = (s.refresh_period, s.gps_damping, s.gps_spring, sc.gps_noise)
    own_err, own_rate = initial_errors(gen, (z.N, z.D), *args)
    sent_err, sent_rate = initial_errors(gen, (z.N, z.D), *args)
    return {"own_err": own_err, "own_rate": own_rate, "sent_err": sent_err,
            "sent_rate": sent_rate}  # fmt: skip


class Gps(NamedTuple):
    """Parameters of the GPS stage: the error process, stepped at every refresh."""

    refresh_steps: int  # steps per refresh period t_s (the process steps at k % this == 0)
    h: float  # s, process step (= t_s)
    damping: float  # 1/s, lambda
    spring: float  # 1/s^2, k
    gain: float  # m/s per sqrt-step: sqrt(2*lambda*sigma_gps*h)


def params(sc: Scenario) -> Gps:
    """The :class:`Gps` of a scenario (sigma_gps includes the weather's extra noise)."""
    s = sc.sensing
    return Gps(
        refresh_steps=round(s.refresh_period / sc.run.dt),
        h=s.refresh_period,
        damping=s.gps_damping,
        spring=s.gps_spring,
        gain=float(np.sqrt(2 * s.gps_damping * sc.gps_noise * s.refresh_period)),
    )


def transition(h: float, damping: float, spring: float, noise: float):
    """Matrices (A, b) of one step [err, rate] <- A [err, rate] + b xi."""
    c = np.sqrt(2.0 * damping * noise * h)
    return gps_transition(h, damping, spring), np.array([h * c, c])


def stationary_covariance(h: float, damping: float, spring: float, noise: float) -> np.ndarray:
    """Exact stationary covariance (2, 2) of [err, rate] for the discrete process.

    Solves P = A P A^T + b b^T. Units: m^2, m^2/s, m^2/s^2.
    """
    a, b = transition(h, damping, spring, noise)
    lhs = np.eye(4) - np.kron(a, a)
    p = np.linalg.solve(lhs, np.outer(b, b).ravel()).reshape(2, 2)
    return 0.5 * (p + p.T)


def initial_errors(rng: np.random.Generator, shape, h, damping, spring, noise):
    """Draw (err, rate) arrays of ``shape`` from the stationary distribution."""
    cov = stationary_covariance(h, damping, spring, noise)
    if noise == 0.0:
        return np.zeros(shape), np.zeros(shape)
    chol = np.linalg.cholesky(cov)
    z = rng.standard_normal((2, *shape))
    return chol[0, 0] * z[0], chol[1, 0] * z[0] + chol[1, 1] * z[1]


@kernel(inline="always")
def gps_update(p, st, xi):
    """Stage (at every refresh): one step of each agent's two GPS error processes.

    The own process (st.own_err, st.own_rate: what the agent adds to its own measurement)
    and the broadcast one (st.sent_err, st.sent_rate: what its message carries), (N, D)
    each in m and m/s, are driven by xi (2, N, D) standard normals. ``p``: :class:`Gps`.
    """
    gps_step(st.own_err, st.own_rate, xi[0], p.h, p.damping, p.spring, p.gain)
    gps_step(st.sent_err, st.sent_rate, xi[1], p.h, p.damping, p.spring, p.gain)


@kernel
def gps_step(err, rate, xi, h, damping, spring, gain):
    """Advance one GPS error process in place: err, rate, xi (N, D) in m, m/s and standard
    normals; h in s, damping in 1/s, spring in 1/s^2; ``gain`` = sqrt(2*lambda*sigma_gps*h)."""
    n, dim = err.shape
    for i in range(n):
        for a in range(dim):
            r = rate[i, a] - damping * h * rate[i, a] - spring * h * err[i, a] + gain * xi[i, a]
            rate[i, a] = r
            err[i, a] += h * r
