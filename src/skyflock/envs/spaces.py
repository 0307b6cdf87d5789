"""The environments' spaces: float32 Boxes with finite bounds, their scales, and the strict
checks of what a caller hands in (one ConfigError line each).

One drone's observation is the controller's view (layout: ``sim.controllers.policy``), each
element with a documented scale (``obs_scale``, SI units):

- own position, target position relative to it: P = arena.size (NO_WALL = 1000 m without
  walls; the target: 2 P);
- velocities (own, the neighbours' as sent): V = 2 vehicle.v_max;
- wall distance: NO_WALL (it is clipped there already);
- neighbours heard: 4 K (K slots), so that the scale does not depend on N;
- a neighbour's relative position: R = 2 comms.range; its age: A = comms.delay +
  comms.max_age + 2 sensing.refresh_period;
- flags (target known, slot present): 1.

With ``normalise`` an observation is clip(x / scale, -1, 1) (flags, counts and ages in
[0, 1]); without, clip(x, -scale, scale) in SI units (counts in [0, N - 1]; ages, flags and
counts never negative). The action is a desired velocity (m/s) or an acceleration (m/s^2)
per axis within +-limit (vehicle.v_max or vehicle.a_max); normalised, in [-1, 1] times that
limit. Finite actions outside the Box are clipped, as the Box bounds say; NaN and inf are
refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel as compiled
from skyflock.sim.controllers.policy import NO_WALL, head_size, obs_size, slot_size

ACTIONS = ("velocity", "acceleration")


def check_action_mode(action: str) -> str:
    if action not in ACTIONS:
        raise ConfigError("action", action, "'velocity' or 'acceleration'")
    return action


def observation_scale(sc: Scenario, k_slots: int) -> np.ndarray:
    """(S,) the scale of each observation element, SI units (module docstring)."""
    dim = sc.run.dims
    pos = float(sc.arena.size) if sc.arena.shape != "none" else NO_WALL
    vel = 2.0 * sc.vehicle.v_max
    rel = 2.0 * sc.comms.range
    age = sc.comms.delay + sc.comms.max_age + 2.0 * sc.sensing.refresh_period
    head = [pos] * dim + [vel] * dim + [1.0] + [2.0 * pos] * dim + [NO_WALL, 4.0 * k_slots]
    slot = [1.0] + [rel] * dim + [vel] * dim + [age]
    return np.array(head + slot * k_slots, dtype=np.float64)


def nonnegative(k_slots: int, dim: int) -> np.ndarray:
    """(S,) bool: the elements that are never negative (flags, the count, the ages)."""
    out = np.zeros(obs_size(k_slots, dim), dtype=bool)
    out[[2 * dim, 3 * dim + 2]] = True
    for s in range(k_slots):
        at = head_size(dim) + s * slot_size(dim)
        out[[at, at + slot_size(dim) - 1]] = True
    return out


@dataclass(frozen=True)
class DroneSpaces:
    """The spaces of one drone and the maps between them and the simulator's SI arrays."""

    neighbours: int
    dim: int
    count: int  # N, drones of a swarm
    action: str  # "velocity" or "acceleration"
    normalise: bool
    limit: float  # m/s or m/s^2: the action's bound per axis
    obs_scale: np.ndarray  # (S,) SI units
    obs_low: np.ndarray  # (S,) float32, the Box's bounds in the returned units
    obs_high: np.ndarray
    state_scale: np.ndarray  # (2D,) m and m/s

    @property
    def obs_size(self) -> int:
        return self.obs_scale.shape[0]

    def observation_box(self) -> spaces.Box:
        return spaces.Box(self.obs_low, self.obs_high, dtype=np.float32)

    def action_box(self) -> spaces.Box:
        bound = 1.0 if self.normalise else self.limit
        return spaces.Box(-bound, bound, (self.dim,), dtype=np.float32)

    def state_box(self, rows: int) -> spaces.Box:
        """The Box of ``state()`` (rows, 2D): true positions and velocities."""
        high = np.ones(2 * self.dim) if self.normalise else self.state_scale
        high = np.tile(high, (rows, 1)).astype(np.float32)
        return spaces.Box(-high, high, dtype=np.float32)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """float32 observations (..., S) from the simulator's (..., S) float64 ones."""
        flat = np.ascontiguousarray(obs).reshape(-1, self.obs_size)
        out = np.empty(flat.shape, dtype=np.float32)
        mul = 1.0 / self.obs_scale if self.normalise else np.ones(self.obs_size)
        observe_into(flat, mul, self.obs_low, self.obs_high, out)
        return out.reshape(obs.shape)

    def state(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """float32 (rows, 2D) from the true positions and velocities (rows, D)."""
        out = np.concatenate([pos, vel], axis=-1)
        if self.normalise:
            out = out / self.state_scale
            return np.clip(out, -1.0, 1.0).astype(np.float32)
        return np.clip(out, -self.state_scale, self.state_scale).astype(np.float32)

    def command(self, action, shape: tuple, name: str = "action") -> np.ndarray:
        """The simulator's command (float64, ``shape``, m/s or m/s^2) from an action of
        exactly ``shape``: finite, clipped to the Box; else a ConfigError naming ``name``."""
        act = check_action(action, shape, name)
        if self.normalise:
            return np.clip(act, -1.0, 1.0) * self.limit
        return np.clip(act, -self.limit, self.limit)


@compiled(nogil=True)
def observe_into(obs, mul, low, high, out):
    """out (M, S) float32 := clip(obs * mul, low, high), one pass (obs (M, S) float64)."""
    for r in range(obs.shape[0]):
        for c in range(obs.shape[1]):
            out[r, c] = min(max(obs[r, c] * mul[c], low[c]), high[c])


def drone_spaces(sc: Scenario, neighbours: int, action: str, normalise: bool) -> DroneSpaces:
    """The spaces of one drone of ``sc`` with K = ``neighbours`` slots."""
    check_action_mode(action)
    if isinstance(neighbours, bool) or not isinstance(neighbours, int | np.integer) or \
            not 1 <= neighbours <= 256:  # fmt: skip
        raise ConfigError("neighbours", neighbours, "an integer in 1 .. 256 (K, slots)")
    if not isinstance(normalise, bool):
        raise ConfigError("normalise", normalise, "True or False")
    dim, n = sc.run.dims, sc.swarm.count
    scale = observation_scale(sc, int(neighbours))
    pos = scale[0]
    low = np.where(nonnegative(int(neighbours), dim), 0.0, -1.0)
    if normalise:
        high = np.ones_like(scale)
        low_out, high_out = low, high
    else:
        high = scale.copy()
        high[3 * dim + 2] = max(n - 1, 0)  # neighbours heard: at most N - 1
        low_out, high_out = low * scale, high
    limit = sc.vehicle.v_max if action == "velocity" else sc.vehicle.a_max
    state = np.array([pos] * dim + [2.0 * sc.vehicle.v_max] * dim)
    return DroneSpaces(int(neighbours), dim, n, action, normalise, float(limit), scale,
                       low_out.astype(np.float32), high_out.astype(np.float32),
                       state)  # fmt: skip


def check_action(action, shape: tuple, name: str = "action") -> np.ndarray:
    """``action`` as float64 of exactly ``shape`` with finite values; else a ConfigError."""
    try:
        act = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(name, _short(action), f"an array of shape {tuple(shape)}") from None
    if act.shape != tuple(shape):
        raise ConfigError(name, f"shape {act.shape}", f"shape {tuple(shape)} exactly")
    if not np.isfinite(act).all():
        raise ConfigError(name, "NaN or infinite values", "finite values")
    return act


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
