"""Stable-Baselines3 routes: ``FlockingVecEnv``, a ``VecEnv`` with one row per drone of B
swarms (parameter sharing on the compiled batch), and ``supersuit_vec_env``, SuperSuit's
``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` of a ``FlockingEnv`` with the
seeding SB3 needs. Needs stable-baselines3 (the rl extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from skyflock.config.schema import Scenario
from skyflock.envs.flock import Flock
from skyflock.envs.rewards import RewardWeights


class FlockingVecEnv(VecEnv):
    """B = ``swarms`` swarms of N drones as an SB3 ``VecEnv`` of B N rows: row b N + i is
    drone i of swarm b (observation (S,), action (D,), its own reward), so one policy is
    trained on every drone (parameter sharing) while the swarms step in ``BatchedSwarms``'
    compiled calls on ``threads``.

    When a swarm's episode ends (run.duration, or no drone flies) its N rows are done
    (``infos[r]["terminal_observation"]``, and ``"TimeLimit.truncated"`` at run.duration)
    and it starts again from its generator (``envs.seeding``; ``seed(s)`` seeds the next
    reset, as SB3's ``PPO(seed=s)`` does). A drone that lands or crashes is done once; its
    row then gives zero observations and rewards until its swarm starts again (SuperSuit's
    "black death"). Arguments as ``FlockingEnv``'s; ``normalise`` defaults to True here
    (SB3's policies expect actions in [-1, 1]).
    """

    def __init__(self, scenario: Scenario | str = "tiny", swarms: int = 1, neighbours: int = 8,
                 reward: RewardWeights | dict | None = None, action: str = "velocity", *,
                 normalise: bool = True, threads: int | None = None,
                 render_mode: str | None = None, record: str | Path | None = None):  # fmt: skip
        self.flock = fl = Flock(scenario, swarms, neighbours, reward, action, normalise,
                                threads, render_mode, record)  # fmt: skip
        self.render_mode = fl.render_mode
        self.rows = fl.count * fl.n
        super().__init__(self.rows, fl.spaces.observation_box(), fl.spaces.action_box())
        self._seed = None
        self._actions = None
        self._left = np.zeros(self.rows, dtype=bool)  # drones that left before their swarm ended

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Seed the next ``reset()`` (``envs.seeding``); the swarms' run seeds, per row."""
        self._seed = seed
        if seed is None:
            return [None] * self.rows
        return list(np.repeat(self.flock.seeds.given(seed), self.flock.n))

    def reset(self):
        obs = self.flock.reset(self._seed)
        self._seed = None
        self._left[:] = False
        self.reset_infos = [{} for _ in range(self.rows)]
        return obs.reshape(self.rows, -1)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        fl, n = self.flock, self.flock.n
        obs = fl.step(self._actions, (self.rows, fl.dim), name="actions")
        rewards = fl.rewards().reshape(-1).astype(np.float32)
        active = fl.active
        truncated = fl.dones
        ended = truncated | ~active.any(axis=1)  # (B,) swarms whose episode is over
        obs = obs.reshape(self.rows, -1)
        left = ~active.reshape(-1) & ~self._left  # drones that left at this step
        dones = np.repeat(ended, n) & ~self._left | left
        rewards[self._left] = 0.0
        infos = [{} for _ in range(self.rows)]
        for r in np.flatnonzero(dones):
            infos[r]["terminal_observation"] = obs[r].copy()
            infos[r]["TimeLimit.truncated"] = bool(truncated[r // n] and active.flat[r])
        self._left |= left
        which = np.flatnonzero(ended)
        if which.size:
            fresh = fl.reset_swarms(which)
            for k, b in enumerate(which):
                obs[b * n : (b + 1) * n] = fresh[k].reshape(n, -1)
                self._left[b * n : (b + 1) * n] = False
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.flock.close()

    def render(self, mode: str | None = None):
        return self.flock.render()

    def get_images(self):
        return [self.flock.render()]

    def record(self, path: str | Path | None, swarm: int = 0) -> None:
        """Record swarm ``swarm``'s next episode as a run folder (``envs.recorder``)."""
        self.flock.record(path, swarm)

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        out = getattr(self, method_name)(*method_args, **method_kwargs)
        return [out] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._get_indices(indices))


def supersuit_vec_env(env, copies: int = 1, num_cpus: int = 0):
    """SuperSuit's SB3 VecEnv of a PettingZoo ``env`` (``FlockingEnv``): one row per agent,
    ``copies`` copies of it concatenated, exactly ``pettingzoo_env_to_vec_env_v1`` then
    ``concat_vec_envs_v1(..., base_class="stable_baselines3")``. SuperSuit 3.11's SB3 wrapper
    has no working ``seed`` (``PPO(seed=...)`` fails on ``ConcatVecEnv.seed``) and resets
    without the seed; here ``seed(s)`` seeds the next reset: copy c with s + c, as
    SuperSuit's ``ConcatVecEnv.reset(seed=s)`` does."""
    import supersuit as ss
    from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

    class Seeded(SB3VecEnvWrapper):
        def seed(self, seed=None):
            self._next_seed = seed
            return [seed] * self.num_envs

        def reset(self, seed=None, options=None):
            seed = getattr(self, "_next_seed", None) if seed is None else seed
            self._next_seed = None
            obs, self.reset_infos = self.venv.reset(seed=seed, options=options)
            return obs

    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), copies, num_cpus,
                                base_class="gymnasium")  # fmt: skip
    return Seeded(vec)
