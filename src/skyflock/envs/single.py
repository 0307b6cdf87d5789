"""``SwarmEnv``: one swarm as a Gymnasium ``Env`` with stacked arrays (a single-agent view)."""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from skyflock.config.schema import Scenario
from skyflock.envs.parallel import FlockingEnv, action_box, observation_box
from skyflock.envs.rewards import RewardWeights, mean_active


def swarm_boxes(sc: Scenario, neighbours: int, action: str) -> tuple[spaces.Box, spaces.Box]:
    """The Boxes of one swarm: observations (N, S) and actions (N, D), ``FlockingEnv``'s
    per-drone Boxes stacked (units there)."""
    n = sc.swarm.count
    one, act = observation_box(neighbours, sc.run.dims, n), action_box(sc, action)
    obs = spaces.Box(np.tile(one.low, (n, 1)), np.tile(one.high, (n, 1)), dtype=np.float64)
    return obs, spaces.Box(np.tile(act.low, (n, 1)), np.tile(act.high, (n, 1)), dtype=np.float64)


class SwarmEnv(gym.Env):
    """The whole swarm as one agent: observation (N, obs_size) and action (N, D), the
    Boxes of ``FlockingEnv`` stacked; reward: the mean of the drones' rewards. Inactive
    drones' observations are zeros and their actions ignored; the episode terminates when
    no drone flies and is truncated at run.duration."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, scenario: Scenario | str = "tiny", neighbours: int = 8,
                 reward: RewardWeights | dict | None = None, action: str = "velocity"):  # fmt: skip
        self.flock = FlockingEnv(scenario, neighbours, reward, action)
        self.observation_space, self.action_space = swarm_boxes(
            self.flock.swarm.sc, neighbours, action)  # fmt: skip

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None:  # a fresh episode from gymnasium's generator
            seed = int(self.np_random.integers(2**31))
        return self.flock.swarm.reset(seed).copy(), {}

    def step(self, action):
        sw = self.flock.swarm
        lim = self.action_space.high
        obs = sw.step(np.clip(np.asarray(action, dtype=np.float64), -lim, lim)).copy()
        rewards = self.flock.rewards_now()
        active = sw.st.active
        reward = mean_active(rewards, active)
        return obs, reward, not bool(active.any()), sw.done, {"terms": self.flock.last_terms}
