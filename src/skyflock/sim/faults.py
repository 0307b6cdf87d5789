"""Actuator faults and their online least-squares estimation (DESIGN section 2, step 7;
the paper's Eq. 11-13, written as a regression).

Fault: from ``faults.start`` on, a faulty drone's realised acceleration is
a_r = alpha_f + beta_f a_c, with a_c the acceleration its autopilot commands (after the
a_max clamp), alpha_f (D,) in m/s^2 and beta_f a scalar.

Estimation: every drone regresses its measured acceleration y = (v'_meas - v_meas) / dt
(the GPS rate error is the same at both ends of a step, so it cancels; wind and outer
noise stay in y as regression noise) on its command u = a_c:

    y_a = alpha_a + beta u_a   for each axis a   (theta = (alpha_1..alpha_D, beta)),

by batch least squares over a sliding window of the last W steps, or by recursive least
squares with forgetting factor lambda per step. beta is identifiable only when u varies:
if the pooled variance of u (over the window, or exponentially weighted) is below
``faults.min_excitation`` the estimate is reported as NaN (not identifiable) instead.

Compensation: with a valid estimate (and beta_hat > 0.1), the command sent to the
actuators is (a - alpha_hat) / beta_hat, so the realised acceleration is close to a.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel
from skyflock.sim.state import Var

NO_ESTIMATOR, BATCH, RLS = 0, 1, 2
ESTIMATORS = {"none": NO_ESTIMATOR, "batch": BATCH, "rls": RLS}
P_START = 1e3  # RLS: initial covariance (weak prior around alpha = 0, beta = 1)
P_MAX = 1e6  # RLS: cap on the covariance trace while unexcited

STATE = (
    Var("faulty", ("N",), np.bool_, None, "the drone's actuators are faulty"),
    Var("fault_alpha", ("N", "D"), np.float64, None, "m/s^2, additive fault"),
    Var("fault_beta", ("N",), np.float64, None, "multiplicative fault (dimensionless)"),
    Var("fault_u", ("N", "D"), np.float64, 0.0, "m/s^2, the last acceleration sent to the "
        "actuators"),
    Var("est", ("N", "D+1"), np.float64, np.nan, "estimate (alpha_hat in m/s^2, beta_hat); "
        "NaN: not identifiable", record="estimate", stage="estimator"),
    Var("est_ok", ("N",), np.bool_, False, "the estimate is valid"),
    Var("ring_u", ("W", "N", "D"), np.float64, 0.0, "m/s^2, batch window of commands"),
    Var("ring_y", ("W", "N", "D"), np.float64, 0.0, "m/s^2, batch window of measured "
        "accelerations"),
    Var("sums", ("N", "D+D+3"), np.float64, 0.0, "batch sufficient statistics"),
    Var("theta", ("N", "D+1"), np.float64, None, "RLS parameters (alpha, beta)"),
    Var("cov", ("R", "D+1", "D+1"), np.float64, None, "RLS covariance (R = N with rls, else 0)"),
    Var("ew", ("N", "3"), np.float64, 0.0, "RLS weighted count, sum u, sum u^2"),
)  # fmt: skip


def initial_values(sc: Scenario, model, z, made) -> dict[str, np.ndarray]:
    """The faulty drones and their faults; the RLS prior (alpha = 0, beta = 1, P_START I)."""
    f = sc.faults
    faulty = np.zeros(z.N, dtype=np.bool_)
    faulty[list(f.agents)] = True
    alpha = np.zeros((z.N, z.D))
    alpha[faulty] = f.additive or np.zeros(z.D)
    theta = np.zeros((z.N, z.D + 1))
    theta[:, z.D] = 1.0
    return {"faulty": faulty, "fault_alpha": alpha,
            "fault_beta": np.where(faulty, f.multiplicative, 1.0), "theta": theta,
            "cov": np.tile(P_START * np.eye(z.D + 1), (z.R, 1, 1))}  # fmt: skip


class Faults(NamedTuple):
    """Parameters of the fault stage (injection and compensation), SI units.

    Which drones are faulty and their (alpha_f, beta_f) are per-agent state
    (``State.faulty``, ``fault_alpha``, ``fault_beta``).
    """

    dt: float  # s, integration step
    start: float  # s, time the faults switch on
    compensate: bool  # send (a - alpha_hat) / beta_hat when the estimate is valid


class Estimator(NamedTuple):
    """Parameters of the fault-estimation stage. The batch window is the length of
    ``State.ring_u``."""

    dt: float  # s, integration step
    method: int  # BATCH or RLS
    forgetting: float  # RLS forgetting factor per step
    min_excitation: float  # (m/s^2)^2, pooled variance of u below which beta is not identifiable


def params(sc: Scenario) -> Faults | None:
    """The :class:`Faults` of a scenario; None (the stage is left out) when faults are
    neither injected nor estimated."""
    f = sc.faults
    return Faults(dt=sc.run.dt, start=f.start, compensate=f.compensate) if f.active else None


def estimator_params(sc: Scenario) -> Estimator | None:
    """The :class:`Estimator` of a scenario; None (the stage is left out) without one."""
    f = sc.faults
    if f.estimator == "none":
        return None
    return Estimator(dt=sc.run.dt, method=ESTIMATORS[f.estimator], forgetting=f.forgetting,
                     min_excitation=f.min_excitation)  # fmt: skip


@kernel
def actuate(p, st, k):
    """Stage of step k: compensation and faults on the commanded velocities in st.new_vel
    (N, D) in m/s, after the vehicle step; stores the actuator command a_c (m/s^2) of each
    drone in st.fault_u (N, D). ``p``: :class:`Faults`."""
    n, dim = st.vel.shape
    on = k * p.dt >= p.start
    for i in range(n):
        if not st.active[i]:
            continue
        usable = p.compensate and st.est_ok[i] and st.est[i, dim] > 0.1
        for a in range(dim):
            acc = (st.new_vel[i, a] - st.vel[i, a]) / p.dt
            if usable:
                acc = (acc - st.est[i, a]) / st.est[i, dim]
            st.fault_u[i, a] = acc
            if on and st.faulty[i]:
                acc = st.fault_alpha[i, a] + st.fault_beta[i] * acc
            st.new_vel[i, a] = st.vel[i, a] + acc * p.dt


@kernel
def estimate(p, st, k):
    """Stage of step k: one sample (u = st.fault_u, y = measured acceleration, (N, D) in
    m/s^2) into every drone's estimator; writes st.est (N, D + 1) and st.est_ok (N,).
    ``p``: :class:`Estimator`."""
    if p.method == BATCH:
        batch_update(p, st, k)
    elif p.method == RLS:
        rls_update(p, st)


@kernel
def batch_update(p, st, k):
    """Sliding-window sums of the regression, then the closed-form LS solution.

    sums per drone: [n, S_u (D), S_y (D), S_uu, S_uy]; the ring holds the last W samples.
    The sums are rebuilt from the ring each time it wraps, so rounding does not drift.
    """
    n_agents, dim = st.vel.shape
    w = st.ring_u.shape[0]
    slot = k % w
    for i in range(n_agents):
        if not st.active[i]:
            continue
        s = st.sums[i]
        if s[0] >= w:  # drop the oldest sample
            _add(s, st.ring_u[slot, i], st.ring_y[slot, i], -1.0)
        for a in range(dim):
            st.ring_u[slot, i, a] = st.fault_u[i, a]
            st.ring_y[slot, i, a] = (st.new_vel[i, a] - st.vel[i, a]) / p.dt
        _add(s, st.ring_u[slot, i], st.ring_y[slot, i], 1.0)
        if slot == w - 1:  # rebuild exactly from the ring
            for c in range(s.shape[0]):
                s[c] = 0.0
            for r in range(w):
                _add(s, st.ring_u[r, i], st.ring_y[r, i], 1.0)
        _solve_batch(p, st, i, s)


@kernel(inline="always")
def _add(s, u, y, sign):
    dim = u.shape[0]
    s[0] += sign
    for a in range(dim):
        s[1 + a] += sign * u[a]
        s[1 + dim + a] += sign * y[a]
        s[1 + 2 * dim] += sign * u[a] * u[a]
        s[2 + 2 * dim] += sign * u[a] * y[a]


@kernel(inline="always")
def _solve_batch(p, st, i, s):
    dim = st.vel.shape[1]
    count = s[0]
    if count < 2:
        st.est_ok[i] = False
        return
    spread = s[1 + 2 * dim]
    cross = s[2 + 2 * dim]
    for a in range(dim):
        spread -= s[1 + a] * s[1 + a] / count
        cross -= s[1 + a] * s[1 + dim + a] / count
    excitation = spread / (count * dim)  # pooled variance of u, (m/s^2)^2
    st.est_ok[i] = excitation >= p.min_excitation
    if not st.est_ok[i]:
        for c in range(dim + 1):
            st.est[i, c] = np.nan
        return
    beta = cross / spread
    st.est[i, dim] = beta
    for a in range(dim):
        st.est[i, a] = (s[1 + dim + a] - beta * s[1 + a]) / count


@kernel
def rls_update(p, st):
    """Recursive least squares with forgetting: one scalar update per axis per step.

    Each axis update uses lambda^(1/D), so the forgetting is lambda per step. An
    exponentially weighted variance of u (same factor) decides identifiability.
    """
    n_agents, dim = st.vel.shape
    p_dim = dim + 1
    lam = p.forgetting ** (1.0 / dim)
    phi = np.zeros(p_dim)
    gain = np.zeros(p_dim)
    row = np.zeros(p_dim)
    for i in range(n_agents):
        if not st.active[i]:
            continue
        theta, cov = st.theta[i], st.cov[i]
        for a in range(dim):
            u = st.fault_u[i, a]
            y = (st.new_vel[i, a] - st.vel[i, a]) / p.dt
            for c in range(p_dim):
                phi[c] = 0.0
            phi[a] = 1.0
            phi[dim] = u
            denom = lam
            for r in range(p_dim):
                gain[r] = 0.0
                for c in range(p_dim):
                    gain[r] += cov[r, c] * phi[c]
                denom += phi[r] * gain[r]
            err = y
            for c in range(p_dim):
                err -= phi[c] * theta[c]
            for r in range(p_dim):
                gain[r] /= denom
                theta[r] += gain[r] * err
            for c in range(p_dim):  # phi^T P, before P changes
                row[c] = 0.0
                for r in range(p_dim):
                    row[c] += phi[r] * cov[r, c]
            trace = 0.0
            for r in range(p_dim):
                for c in range(p_dim):
                    cov[r, c] = (cov[r, c] - gain[r] * row[c]) / lam
                trace += cov[r, r]
            if trace > P_MAX:
                for r in range(p_dim):
                    for c in range(p_dim):
                        cov[r, c] *= P_MAX / trace
            # exponentially weighted moments of u for the identifiability test
            st.ew[i, 0] = lam * st.ew[i, 0] + 1.0
            st.ew[i, 1] = lam * st.ew[i, 1] + u
            st.ew[i, 2] = lam * st.ew[i, 2] + u * u
        weight = st.ew[i, 0]
        mean = st.ew[i, 1] / weight
        excitation = st.ew[i, 2] / weight - mean * mean
        st.est_ok[i] = excitation >= p.min_excitation and weight > 2.0 * dim
        for c in range(p_dim):
            st.est[i, c] = theta[c] if st.est_ok[i] else np.nan
