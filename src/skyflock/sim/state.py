"""Parameters apart from state; state as arrays per field (STYLE 1).

``Model`` holds the frozen numbers of the agent model (compiled code reads its fields by
name). ``State`` holds the per-agent arrays that the step pipeline updates in place.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# the counter layout lives with the Recording; the kernels read it as ``state.ACC_*``
from skyflock.record.recording import (  # noqa: F401
    ACC_COLL_EVENTS,
    ACC_COLL_STEPS,
    ACC_LINKS_OK,
    ACC_PAIRS_IN_RANGE,
    ACC_REFRESHES,
    ACC_SIZE,
    ACC_VIEW_AGE_STEPS,
    ACC_VIEW_SIZE,
)


class Model(NamedTuple):
    """Scalar parameters of the agent model, SI units (DESIGN section 2)."""

    dt: float  # s
    tau: float  # s
    a_max: float  # m/s^2
    v_max: float  # m/s, airframe limit
    refresh_steps: int  # t_s / dt
    delay_steps: int  # t_del / dt
    comm_range: float  # m
    link: int  # comms.LINKS code
    loss_p: float
    loss_range: float  # m
    link_key: int  # stream key of the link draws
    search_range: float  # m, radius of the neighbour search (sinr: also interferers)
    tx_w: float  # W, sinr transmit power
    noise_w: float  # W, noise floor
    threshold: float  # linear SINR threshold
    gain_1m: float  # free-space power gain at 1 m
    exponent: float  # path-loss exponent
    interference_range: float  # m
    fading: int  # comms.FADINGS code
    rician_k: float
    tx_probability: float
    tx_key: int
    fade_key: int
    fade_key2: int
    medium: tuple  # comms.Medium: medium access and neighbour table
    extra_loss: float  # weather: extra drop probability per link and refresh
    extra_key: int  # stream key of those draws
    gps_h: float  # s, GPS process step (= t_s)
    gps_damping: float  # 1/s
    gps_spring: float  # 1/s^2
    gps_gain: float  # m/s per sqrt-step: sqrt(2*lambda*sigma_gps*t_s)
    outer_gain: float  # m/s: sqrt(2*sigma_out*dt)
    collision_distance: float  # m
    skin: float  # m, Verlet skin of the collision candidate list
    accel_output: bool  # the controller returns an acceleration
    controller_key: int  # the controller's random stream key (the kernel context's ctx[2])
    period: float  # m, side of the periodic box (arena shape "periodic"), 0 otherwise
    crash: bool  # colliding drones leave the flock
    power_on: bool  # batteries drain (rotary-wing power model)
    p_profile: float  # W, P0
    p_induced: float  # W, P_i
    tip_speed: float  # m/s, U_tip
    v_hover: float  # m/s, v0
    parasite: float  # kg/m, d0 rho s A / 2
    efficiency: float  # battery-to-propulsion
    reserve: float  # J, battery level at which a drone lands
    k_i: float  # 1/s^2, integral gain of the vehicle's velocity loop
    drag: float  # 1/s, k_drag
    wind_on: bool  # any wind or gusts
    wind_speed: float  # m/s, mean wind at the reference height
    wind_ux: float  # direction the wind blows towards (unit vector, x)
    wind_uy: float
    wind_ref_height: float  # m
    shear: float  # power-law exponent
    altitude: float  # m, height of z = 0 above ground
    advection: float  # m/s, speed the frozen gust field moves with
    gusts: np.ndarray  # (S, 3) m/s, frozen gust field (u, v, w) on a grid in s
    gust_s0: float  # m, s of the first grid point
    gust_ds: float  # m, grid spacing
    faults_on: bool  # faults injected or estimated
    fault_start: float  # s
    estimator: int  # faults.ESTIMATORS code
    compensate: bool
    forgetting: float  # RLS forgetting factor per step
    min_excitation: float  # (m/s^2)^2


class State(NamedTuple):
    """Per-agent arrays. N agents, D axes, H history slots."""

    pos: np.ndarray  # (N, D) m, true position
    vel: np.ndarray  # (N, D) m/s, true velocity
    active: np.ndarray  # (N,) bool
    informed: np.ndarray  # (N,) bool, the agent knows the mission's target
    battery: np.ndarray  # (N,) J, energy left (inf without a power model)
    off_time: np.ndarray  # (N,) s, when the agent left the flock (NaN: still flying)
    off_cause: np.ndarray  # (N,) int64, why: 0 flying, energy.BATTERY, energy.CRASH
    integ: np.ndarray  # (N, D) m/s^2, integral action of the velocity loop
    wind: np.ndarray  # (N, D) m/s, wind at each drone in the last step
    faulty: np.ndarray  # (N,) bool
    fault_alpha: np.ndarray  # (N, D) m/s^2, additive fault
    fault_beta: np.ndarray  # (N,) multiplicative fault
    fault_u: np.ndarray  # (N, D) m/s^2, the last acceleration sent to the actuators
    est: np.ndarray  # (N, D + 1) estimate (alpha_hat, beta_hat); NaN: not identifiable
    est_ok: np.ndarray  # (N,) bool, the estimate is valid
    ring_u: np.ndarray  # (W, N, D) batch window of commands (W = 0 without batch)
    ring_y: np.ndarray  # (W, N, D) batch window of measured accelerations
    sums: np.ndarray  # (N, 2D + 3) batch sufficient statistics
    theta: np.ndarray  # (N, D + 1) RLS parameters
    cov: np.ndarray  # (N or 0, D + 1, D + 1) RLS covariance
    ew: np.ndarray  # (N, 3) RLS weighted count, sum u, sum u^2
    command: np.ndarray  # (N, D) m/s, desired velocity held between refreshes
    own_err: np.ndarray  # (N, D) m, GPS error of the agent's own measurement
    own_rate: np.ndarray  # (N, D) m/s
    sent_err: np.ndarray  # (N, D) m, GPS error of the broadcast copy
    sent_rate: np.ndarray  # (N, D) m/s
    hist_pos: np.ndarray  # (H, N, D) m, broadcast positions waiting to be received
    hist_vel: np.ndarray  # (H, N, D) m/s
    new_vel: np.ndarray  # (N, D) m/s, scratch: velocities at the end of the step
    prev_pos: np.ndarray  # (N, D) m, positions at the start of the step
    built_pos: np.ndarray  # (N, D) m, positions when the collision list was built


def history_slots(delay_steps: int, refresh_steps: int, hold: int = 0) -> int:
    """Ring size: a snapshot is written t_del before the refresh that reads it.

    Only snapshots that some refresh will read are stored: one per refresh, and
    floor(t_del / t_s) + 1 of them are in flight at once. A neighbour table that uses a
    message up to ``hold`` refreshes after it was heard keeps ``hold`` more.
    """
    return delay_steps // refresh_steps + 1 + hold
