"""``SwarmVectorEnv``: B swarms as a Gymnasium ``VectorEnv`` over ``BatchedSwarms``.

Sub-environment b is ``SwarmEnv`` of the same scenario (observation (N, S), action (N, D),
reward the flying drones' mean), and the vector env gives what Gymnasium's
``SyncVectorEnv`` of those ``SwarmEnv``s gives, step for step (tested in the three autoreset
modes), but steps the swarms in ``BatchedSwarms``' compiled calls:

- seeds (``envs.seeding``): ``reset(seed=s)`` gives the swarms the run seeds
  ``batch_seeds(s, B)`` (s for B = 1; a list of B ints gives them directly) and seeds each
  swarm's generator with its run seed; later episodes draw their seeds from those;
- ``autoreset_mode`` (Gymnasium's ``AutoresetMode``): "next_step" (the default: the step
  after a swarm ends, it starts a new episode, its action is ignored and it returns reward
  0, terminated and truncated False), "same_step" (it starts again within the step that
  ended it; ``infos["final_obs"]`` holds the last observation) or "disabled" (the caller
  resets the ended swarms with ``reset(options={"reset_mask": mask})``).
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from skyflock.config.schema import Scenario
from skyflock.envs.flock import Flock, check_count
from skyflock.envs.render import RENDER_MODES
from skyflock.envs.rewards import RewardWeights, mean_active
from skyflock.envs.single import swarm_boxes
from skyflock.errors import ConfigError


def autoreset(mode) -> AutoresetMode:
    """An AutoresetMode from itself, its value ("NextStep") or its name ("next_step")."""
    for m in AutoresetMode:
        if mode in (m, m.value, m.name.lower()):
            return m
    allowed = ", ".join(f"{m.name.lower()!r}" for m in AutoresetMode)
    raise ConfigError("autoreset_mode", mode, f"an AutoresetMode or one of {allowed}")


class SwarmVectorEnv(VectorEnv):
    """``num_envs`` swarms of ``scenario`` (a Scenario or a preset/file name); the other
    arguments as ``SwarmEnv``'s, ``threads`` as ``BatchedSwarms``', ``autoreset_mode`` as
    above. Observations (B, N, S), actions (B, N, D), rewards, terminations and truncations
    (B,). ``render()``: swarm 0's frame."""

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP,
                                "render_modes": RENDER_MODES, "render_fps": 5}  # fmt: skip

    def __init__(self, scenario: Scenario | str = "tiny", num_envs: int = 2,
                 neighbours: int = 8, reward: RewardWeights | dict | None = None,
                 action: str = "velocity", threads: int | None = None, *,
                 normalise: bool = False, autoreset_mode="next_step",
                 render_mode: str | None = None, record: str | Path | None = None):  # fmt: skip
        num_envs = check_count(num_envs, "num_envs")
        self.autoreset_mode = autoreset(autoreset_mode)
        self.flock = fl = Flock(scenario, num_envs, neighbours, reward, action, normalise,
                                threads, render_mode, record)  # fmt: skip
        self.render_mode = fl.render_mode
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode,
                         "render_fps": 1.0 / fl.sc.sensing.refresh_period}  # fmt: skip
        self.single_observation_space, self.single_action_space = swarm_boxes(fl.spaces)
        self.num_envs = num_envs
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._obs: np.ndarray | None = None

    @property
    def batch(self):
        return self.flock.batch

    def reset(self, *, seed=None, options=None):
        mask = (options or {}).get("reset_mask")
        if mask is not None:
            return self._reset_some(mask, seed)
        super().reset(seed=int(seed) if isinstance(seed, int | np.integer) else None)
        self._obs = self.flock.reset(seed)
        self._ended[:] = False
        return self._obs.copy(), {}

    def _reset_some(self, mask, seed):
        """Gymnasium's partial reset: the swarms of ``mask`` (B,) bool start again."""
        mask = np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
            raise ConfigError("options['reset_mask']", mask,
                              f"a bool array of shape ({self.num_envs},) with a True")  # fmt: skip
        if self._obs is None:
            raise ConfigError("reset_mask", "before the first reset()", "reset() first")
        which = np.flatnonzero(mask)
        if seed is not None:  # seeds for the swarms reset, as SyncVectorEnv takes them
            seeds = self.flock.seeds.given(seed)
            for b in which:
                self.flock.seeds.rngs[b] = np.random.default_rng(seeds[b])
        self._obs[which] = self.flock.reset_swarms(which) if seed is None else \
            self._reseeded(which, seeds)  # fmt: skip
        self._ended[which] = False
        return self._obs.copy(), {}

    def _reseeded(self, which, seeds):
        raw = self.flock.batch.reset_swarms(list(which), [seeds[b] for b in which])
        return self.flock.spaces.observe(raw)

    def step(self, actions):
        fl, mode = self.flock, self.autoreset_mode
        ended = np.flatnonzero(self._ended) if mode == AutoresetMode.NEXT_STEP else []
        obs = fl.step(actions, (self.num_envs, fl.n, fl.dim), skip=self._ended, name="actions")
        if len(ended):  # they start again
            obs[ended] = fl.reset_swarms(ended)
        rewards, active = fl.rewards(), fl.active
        reward = np.array([mean_active(r, a) for r, a in zip(rewards, active, strict=True)])
        terminated, truncated = ~active.any(axis=1), fl.dones
        reward[ended] = 0.0
        terminated[ended] = truncated[ended] = False
        over = terminated | truncated
        infos: dict = {}
        if mode == AutoresetMode.SAME_STEP and over.any():
            done = np.flatnonzero(over)
            for b in done:
                infos = self._add_info(infos, {"final_obs": obs[b].copy(), "final_info": {}}, b)
            obs[done] = fl.reset_swarms(done)
        if mode == AutoresetMode.NEXT_STEP:
            self._ended = over
        self._obs = obs
        return obs.copy(), reward, terminated, truncated, infos

    def render(self):
        return self.flock.render()

    def record(self, path: str | Path | None, swarm: int = 0) -> None:
        """Record swarm ``swarm``'s next episode as a run folder (``envs.recorder``)."""
        self.flock.record(path, swarm)

    def close_extras(self, **kwargs):
        self.flock.close()
