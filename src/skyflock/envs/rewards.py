"""Rewards from named terms (the Vásárhelyi et al. 2018 fitness terms and mission terms).

Each term is computed per drone from the true state after the step (SI units):

- ``speed``: -| |v_i| - v_flock | / v_flock (0 at the preferred speed);
- ``collisions``: -(other drones closer than vehicle.collision_distance);
- ``disconnection``: -1 when no other flying drone is within comms.range;
- ``walls``: -(distance outside the arena's wall), in m (0 inside);
- ``correlation``: mean cos(v_i, v_j) over the drones within comms.range (0: none);
- ``target_distance``: -|x_i - x_target| / arena.size (0 without a target);
- ``arrival``: 1 within the mission's radius of the target.

A drone's reward is (1 - shared) r_i + shared mean_j r_j, with r_i = sum of weight x term
and the mean over the flying drones (``shared`` = 1: one team reward).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.layout import CIRCLE, SQUARE, TARGET

TERMS = ("speed", "collisions", "disconnection", "walls", "correlation", "target_distance",
         "arrival")  # fmt: skip


class RewardWeights(BaseModel):
    """Weights of the reward terms (dimensionless unless stated) and the team share."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    speed: float = Field(1.0, description="Weight of the speed term (dimensionless).")
    collisions: float = Field(1.0, ge=0, description="Weight of the collision term, per pair.")
    disconnection: float = Field(1.0, ge=0, description="Weight of the disconnection term.")
    walls: float = Field(0.1, ge=0, description="Weight of the walls term, in 1/m.")
    correlation: float = Field(1.0, description="Weight of the velocity correlation term.")
    target_distance: float = Field(0.0, description="Weight of the target distance term.")
    arrival: float = Field(0.0, description="Weight of the arrival term.")
    v_flock: float = Field(4.0, gt=0, le=100, description="Preferred speed, in m/s.")
    shared: float = Field(0.0, ge=0, le=1, description="Team share of the reward, in [0, 1].")


def reward_weights(value: RewardWeights | dict | None) -> RewardWeights:
    """Validated weights (None: the defaults); a ConfigError naming reward.<field>."""
    if isinstance(value, RewardWeights):
        return value
    if not isinstance(value, dict | None):
        raise ConfigError("reward", value, "a table of weights (envs.rewards.RewardWeights)")
    try:
        return RewardWeights.model_validate(value or {})
    except ValidationError as exc:  # name the first bad field
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"])
        got = (value or {}).get(err["loc"][0], "?") if err["loc"] else value
        allowed = err["msg"] if field in RewardWeights.model_fields else (
            f"one of the fields {', '.join(RewardWeights.model_fields)}")  # fmt: skip
        raise ConfigError(f"reward.{field}", got, allowed) from None


def outside(arena: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(N,) m, how far each position is outside the arena's wall (0 inside, or no walls)."""
    half = 0.5 * arena[1]
    if arena[0] == SQUARE:
        return np.maximum(0.0, np.abs(pos[:, :2]).max(axis=1) - half)
    if arena[0] == CIRCLE:
        return np.maximum(0.0, np.linalg.norm(pos[:, :2], axis=1) - half)
    return np.zeros(pos.shape[0])


def terms(sc: Scenario, pos, vel, active, mission, arena, v_flock) -> dict[str, np.ndarray]:
    """Every term (N,) for the drones (inactive ones: 0). pos, vel (N, D): the true state;
    mission, arena: the controller protocol's arrays."""
    n = pos.shape[0]
    diff = pos[:, None, :] - pos[None, :, :]
    if sc.arena.period > 0:
        diff[..., :2] -= sc.arena.period * np.round(diff[..., :2] / sc.arena.period)
    dist = np.sqrt((diff**2).sum(-1))
    pair = active[:, None] & active[None, :] & ~np.eye(n, dtype=bool)
    near = pair & (dist <= sc.comms.range)
    speed = np.linalg.norm(vel, axis=1)
    unit = vel / np.maximum(speed, 1e-12)[:, None]
    cos = unit @ unit.T
    count = near.sum(1)
    out = {
        "speed": -np.abs(speed - v_flock) / v_flock,
        "collisions": -(pair & (dist < sc.vehicle.collision_distance)).sum(1).astype(float),
        "disconnection": -(count == 0).astype(float),
        "walls": -outside(arena, pos),
        "correlation": np.where(count > 0, (cos * near).sum(1) / np.maximum(count, 1), 0.0),
    }
    if mission[0] == TARGET:
        to_target = np.linalg.norm(pos - mission[3 : 3 + pos.shape[1]], axis=1)
        out["target_distance"] = -to_target / sc.arena.size
        out["arrival"] = (to_target <= mission[1]).astype(float)
    else:
        out["target_distance"] = out["arrival"] = np.zeros(n)
    return {name: np.where(active, value, 0.0) for name, value in out.items()}


def combine(weights: RewardWeights, parts: dict[str, np.ndarray], active) -> np.ndarray:
    """The drones' rewards (N,) from the terms (inactive drones: 0)."""
    own = sum(getattr(weights, name) * parts[name] for name in TERMS)
    team = own[active].mean() if active.any() else 0.0
    return np.where(active, (1 - weights.shared) * own + weights.shared * team, 0.0)
