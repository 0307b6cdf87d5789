"""State as arrays per field, apart from the parameters (STYLE 1).

``State`` holds the per-agent arrays that the step pipeline updates in place. The frozen
parameters are one tuple per stage, built next to each stage's kernels and composed into
``step.Model``.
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
