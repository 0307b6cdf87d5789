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
and the mean over the flying drones (``shared`` = 1: one team reward). The weights are the
scenario's ``[reward]`` section (``config.schema.Reward``).
"""

from __future__ import annotations

import numpy as np
from pydantic import ValidationError

from skyflock.config.schema import Reward, Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.layout import CIRCLE, SQUARE, TARGET

TERMS = ("speed", "collisions", "disconnection", "walls", "correlation", "target_distance",
         "arrival")  # fmt: skip


RewardWeights = Reward  # the scenario's [reward] section (config.schema.Reward)


def reward_weights(value: Reward | dict | None, sc: Scenario) -> Reward:
    """The weights in use: ``sc.reward`` with the fields of ``value`` (a table) in place of
    its own, or ``value`` itself (a Reward); a ConfigError naming reward.<field>."""
    if isinstance(value, Reward):
        return value
    if not isinstance(value, dict | None):
        raise ConfigError("reward", value, "a table of weights (the [reward] section's fields)")
    try:
        return Reward.model_validate({**sc.reward.model_dump(), **(value or {})})
    except ValidationError as exc:  # name the first bad field
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"])
        got = (value or {}).get(err["loc"][0], "?") if err["loc"] else value
        allowed = err["msg"] if field in Reward.model_fields else (
            f"one of the fields {', '.join(Reward.model_fields)}")  # fmt: skip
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


def combine(weights: Reward, parts: dict[str, np.ndarray], active) -> np.ndarray:
    """The drones' rewards (N,) from the terms (inactive drones: 0)."""
    own = sum(getattr(weights, name) * parts[name] for name in TERMS)
    team = own[active].mean() if active.any() else 0.0
    return np.where(active, (1 - weights.shared) * own + weights.shared * team, 0.0)
