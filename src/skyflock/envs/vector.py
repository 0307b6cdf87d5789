"""``SwarmVectorEnv``: B swarms as a Gymnasium ``VectorEnv`` over ``BatchedSwarms``.

Sub-environment b is ``SwarmEnv`` of the same scenario (observation (N, S), action (N, D),
reward the flying drones' mean), and the vector env gives what Gymnasium's
``SyncVectorEnv`` of those ``SwarmEnv``s gives, step for step (tested), but steps the
swarms in ``BatchedSwarms``' compiled calls:

- ``reset(seed=s)``: the swarms' run seeds are ``batch_seeds(s, B)`` (one root seed;
  a list of B ints gives them directly); each swarm also seeds, like ``SwarmEnv``, a
  generator ``numpy.random.default_rng(seed_b)`` that draws the run seed of each later
  episode (``int(rng.integers(2**31))``); ``seed=None`` at the first reset: seeds from
  fresh entropy;
- autoreset "next step" (Gymnasium's default): the step after a swarm terminates (no drone
  flies) or is truncated (run.duration), it starts a new episode, its action is ignored and
  it returns reward 0, terminated and truncated False.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from skyflock.config.loader import load_scenario
from skyflock.config.schema import Scenario
from skyflock.envs.batch import BatchedSwarms, batch_seeds
from skyflock.envs.rewards import RewardWeights, mean_active
from skyflock.envs.single import swarm_boxes
from skyflock.errors import ConfigError


class SwarmVectorEnv(VectorEnv):
    """``num_envs`` swarms of ``scenario`` (a Scenario or a preset/file name); the other
    arguments as ``SwarmEnv``'s, and ``threads`` as ``BatchedSwarms``'. Observations
    (B, N, S), actions (B, N, D), rewards, terminations and truncations (B,)."""

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, scenario: Scenario | str = "tiny", num_envs: int = 2,
                 neighbours: int = 8, reward: RewardWeights | dict | None = None,
                 action: str = "velocity", threads: int | None = None):  # fmt: skip
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError("num_envs", num_envs, "an integer >= 1")
        self.single_observation_space, self.single_action_space = swarm_boxes(
            sc, neighbours, action)  # fmt: skip
        self.num_envs = num_envs
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.batch = BatchedSwarms(sc, num_envs, 0, neighbours, action == "acceleration",
                                   reward, threads)  # fmt: skip
        self._rngs: list[np.random.Generator] | None = None
        self._ended = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=int(seed) if np.isscalar(seed) else None)
        if seed is not None:
            seeds = batch_seeds(seed, self.num_envs) if np.isscalar(seed) else list(seed)
            if len(seeds) != self.num_envs:
                raise ConfigError("seed", seed, f"an int or {self.num_envs} ints (num_envs)")
            self._rngs = [np.random.default_rng(s) for s in seeds]
        else:
            if self._rngs is None:
                self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
            seeds = [self._next_seed(b) for b in range(self.num_envs)]
        self._ended[:] = False
        return self.batch.reset(seeds).copy(), {}

    def step(self, actions):
        lim = self.single_action_space.high
        cmd = np.clip(np.asarray(actions, dtype=np.float64), -lim, lim)
        ended = np.flatnonzero(self._ended)
        obs = self.batch.step(cmd, skip=self._ended)
        if ended.size:  # they start again
            obs[ended] = self.batch.reset_swarms(ended, [self._next_seed(b) for b in ended])
        rewards, active = self.batch.rewards(), self.batch.active
        reward = np.array([mean_active(r, a) for r, a in zip(rewards, active, strict=True)])
        terminated, truncated = ~active.any(axis=1), self.batch.dones
        reward[ended] = 0.0
        terminated[ended] = truncated[ended] = False
        self._ended = terminated | truncated
        return obs, reward, terminated, truncated, {}

    def _next_seed(self, b: int) -> int:
        """The run seed of swarm b's next episode, as ``SwarmEnv.reset(seed=None)`` draws it."""
        return int(self._rngs[b].integers(2**31))

    def close_extras(self, **kwargs):
        self.batch.close()
