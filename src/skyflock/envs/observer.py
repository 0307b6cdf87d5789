"""The environments' observer: a controller whose "command" is the observation.

It runs where a controller runs (``loop.refresh``, so through ``comms.receive``
and every link model), writes the agent's observation (``policy.observation``) into its
own parameter row after the first number (K) and holds the measured velocity as its
command; the environment then replaces the command with the agent's action.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from skyflock.config.controllers import ControllerConfig
from skyflock.geometry.jit import kernel as compiled
from skyflock.sim.controllers.policy import obs_size, observation


class Params(ControllerConfig):
    """The observer's only parameter: the neighbour slots."""

    name: Literal["env_observer"] = "env_observer"
    neighbours: int = Field(8, ge=1, description="K, neighbour slots observed (count).")


def pack(cfg: Params) -> np.ndarray:
    """[K, room for a 3-D observation]: each agent's row is its observation buffer."""
    return rows(cfg.neighbours, 3, 1)[0]


def rows(k_slots: int, dim: int, n: int) -> np.ndarray:
    """(N, 1 + obs_size(K, D)) parameter rows: K, then the observation written there."""
    out = np.zeros((n, 1 + obs_size(k_slots, dim)))
    out[:, 0] = k_slots
    return out


@compiled
def kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    """Write the observation into params[1:]; command: hold the measured velocity."""
    observation(own_pos, own_vel, nb_pos, nb_vel, nb_age, arena, mission, int(params[0]),
                params[1:])  # fmt: skip
    for a in range(own_vel.shape[0]):
        out[a] = own_vel[a]
