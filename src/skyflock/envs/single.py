"""``SwarmEnv``: one swarm as a Gymnasium ``Env`` with stacked arrays (a single-agent view)."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from skyflock.config.schema import Scenario
from skyflock.envs.flock import Flock
from skyflock.envs.render import RENDER_MODES
from skyflock.envs.rewards import RewardWeights, mean_active
from skyflock.envs.seeding import check_seed
from skyflock.envs.spaces import DroneSpaces


def swarm_boxes(sp: DroneSpaces) -> tuple[spaces.Box, spaces.Box]:
    """The Boxes of one swarm: observations (N, S) and actions (N, D), one drone's Boxes
    stacked (``envs.spaces``)."""
    one, act = sp.observation_box(), sp.action_box()
    n = sp.count
    obs = spaces.Box(np.tile(one.low, (n, 1)), np.tile(one.high, (n, 1)), dtype=np.float32)
    return obs, spaces.Box(np.tile(act.low, (n, 1)), np.tile(act.high, (n, 1)),
                           dtype=np.float32)  # fmt: skip


class SwarmEnv(gym.Env):
    """The whole swarm as one agent: observation (N, S) and action (N, D), the Boxes of
    ``FlockingEnv`` stacked; reward: the mean of the flying drones' rewards (info["terms"]:
    the terms per drone). Inactive drones' observations are zeros and their actions
    ignored; the episode terminates when no drone flies and is truncated at run.duration.
    Arguments as ``FlockingEnv``'s; ``np_random`` is the generator of the seeding rule
    (``envs.seeding``)."""

    metadata: ClassVar[dict] = {"render_modes": RENDER_MODES, "render_fps": 5}

    def __init__(self, scenario: Scenario | str = "tiny", neighbours: int = 8,
                 reward: RewardWeights | dict | None = None, action: str = "velocity", *,
                 normalise: bool = False, render_mode: str | None = None,
                 record: str | Path | None = None):  # fmt: skip
        self.flock = fl = Flock(scenario, 1, neighbours, reward, action, normalise, 1,
                                render_mode, record)  # fmt: skip
        self.render_mode = fl.render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / fl.sc.sensing.refresh_period}
        self.observation_space, self.action_space = swarm_boxes(fl.spaces)
        self.state_space = fl.spaces.state_box(fl.n)

    def reset(self, *, seed=None, options=None):
        seed = check_seed(seed)
        super().reset(seed=seed)
        obs = self.flock.reset(seed)[0]
        self._np_random = self.flock.seeds.rngs[0]  # the rule's generator is np_random
        return obs, {}

    def step(self, action):
        fl = self.flock
        obs = fl.step(action, (fl.n, fl.dim))[0]
        rewards, active = fl.rewards()[0], fl.active[0]
        reward = float(mean_active(rewards, active))
        info = {"terms": fl.terms(0)}
        return obs, reward, not bool(active.any()), bool(fl.dones[0]), info

    def state(self) -> np.ndarray:
        """(N, 2D) float32: the true positions and velocities (``state_space``)."""
        return self.flock.state()

    def record(self, path: str | Path | None) -> None:
        """Record the next episode as a run folder (``envs.recorder``)."""
        self.flock.record(path)

    def render(self):
        return self.flock.render()

    def close(self):
        self.flock.close()
