"""``FlockingEnv``: a PettingZoo ``ParallelEnv`` of one swarm, or of B independent swarms
(one step = one sensor refresh t_s)."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
from pettingzoo import ParallelEnv

from skyflock.config.schema import Scenario
from skyflock.envs.flock import Flock
from skyflock.envs.render import RENDER_MODES
from skyflock.envs.rewards import RewardWeights
from skyflock.envs.spaces import check_action
from skyflock.errors import ConfigError


class FlockingEnv(ParallelEnv):
    """The drones of ``swarms`` swarms as PettingZoo agents ``drone_0`` .. ``drone_{BN-1}``
    (drone k flies in swarm k // N; the swarms are independent and stepped together on
    ``threads``, as ``BatchedSwarms``).

    ``scenario``: a Scenario or a preset/file name. Each step holds every drone's action
    for one sensor refresh period (sensing.refresh_period) while the whole model runs in
    compiled code; observations are what the drone's controller would receive
    (``sim.controllers.policy`` documents the layout, ``envs.spaces`` the Boxes and scales).
    Drones that land or crash terminate and leave ``agents``; every drone is truncated at
    run.duration. ``reward``: fields in place of the scenario's [reward] section.
    ``action``: "velocity" (m/s) or "acceleration" (m/s^2; v_d = v_meas + tau u), clipped
    to the Box. ``normalise``: observations and actions in [-1, 1] (``envs.spaces``).
    ``render_mode``: None or "rgb_array" (swarm 0). ``record``: a run folder for the next
    episode (``{episode}`` in it: every episode; ``envs.recorder``).

    ``step(actions)`` takes one action of shape (D,) for every agent in ``agents``, keyed by
    its name; actions of agents that have left are ignored; anything else (another name,
    another shape, NaN or inf) is a ConfigError naming it.
    """

    metadata: ClassVar[dict] = {"name": "skyflock_flocking_v0", "render_modes": RENDER_MODES,
                                "render_fps": 5, "is_parallelizable": True}  # fmt: skip

    def __init__(self, scenario: Scenario | str = "tiny", neighbours: int = 8,
                 reward: RewardWeights | dict | None = None, action: str = "velocity", *,
                 swarms: int = 1, normalise: bool = False, render_mode: str | None = None,
                 record: str | Path | None = None, threads: int | None = None):  # fmt: skip
        self.flock = flock = Flock(scenario, swarms, neighbours, reward, action, normalise,
                                   threads, render_mode, record)  # fmt: skip
        self.render_mode = flock.render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / flock.sc.sensing.refresh_period}
        self.weights = flock.weights
        rows = flock.count * flock.n
        self.possible_agents = [f"drone_{k}" for k in range(rows)]
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self._live = np.arange(0)
        self._obs_space = flock.spaces.observation_box()
        self._act_space = flock.spaces.action_box()
        self.observation_spaces = dict.fromkeys(self.possible_agents, self._obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, self._act_space)
        self.state_space = flock.spaces.state_box(rows)
        self.last_terms: dict[str, np.ndarray] = {}

    @property
    def swarm(self):
        """Swarm 0 (``envs.core.Swarm``): its state, model and step index."""
        return self.flock.batch.swarms[0]

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        obs = self.flock.reset(seed).reshape(len(self.possible_agents), -1)
        self.agents = list(self.possible_agents)
        self._live = np.arange(len(self.agents))
        return dict(zip(self.agents, obs, strict=True)), {a: {} for a in self.agents}

    def step(self, actions):
        fl = self.flock
        fl.require_reset()
        if not self.agents:
            raise ConfigError("step", "no agents left", "reset() first (the episode is over)")
        rows = len(self.possible_agents)
        obs = fl.step(self._commands(actions), (rows, fl.dim), name="actions").reshape(rows, -1)
        rewards = fl.rewards().reshape(-1)
        self.last_terms = fl.terms(0)
        live, names = self._live, self.agents
        active = fl.active.reshape(-1)[live]
        over = np.repeat(fl.dones, fl.n)[live]
        out = dict(zip(names, obs[live] if live.size < rows else obs, strict=True))
        rew = dict(zip(names, rewards[live].tolist(), strict=True))
        term = dict.fromkeys(names, False) if active.all() else \
            dict(zip(names, (~active).tolist(), strict=True))  # fmt: skip
        trunc = dict.fromkeys(names, bool(over[0])) if over.all() or not over.any() else \
            dict(zip(names, over.tolist(), strict=True))  # fmt: skip
        infos = {a: {} for a in names}
        keep = active & ~over
        if not keep.all():
            self._live = live[keep]
            self.agents = [a for a, k in zip(names, keep.tolist(), strict=True) if k]
        return out, rew, term, trunc, infos

    def _commands(self, actions) -> np.ndarray:
        """(B N, D) actions from the dict, checked (names, shapes, finite values)."""
        if not isinstance(actions, dict):
            raise ConfigError("actions", type(actions).__name__,
                              "a dict {agent name: action of shape (D,)}")  # fmt: skip
        index, dim, live = self._index, self.flock.dim, self._live
        keys = list(actions)
        if keys == self.agents:  # the usual case: the live agents, in order
            rows = live
        else:
            try:
                rows = np.array([index[a] for a in keys], dtype=np.int64)
            except (KeyError, TypeError):
                bad = next(a for a in keys if not isinstance(a, str) or a not in index)
                allowed = f"names of possible_agents, drone_0 .. {self.possible_agents[-1]}"
                raise ConfigError("actions", bad, allowed) from None
            given = np.zeros(len(self.possible_agents), dtype=bool)
            given[rows] = True
            if not given[live].all():
                miss = self.possible_agents[live[~given[live]][0]]
                raise ConfigError("actions", f"no action for {miss}",
                                  "an action for every agent in env.agents")  # fmt: skip
        values = list(actions.values())
        flat = None
        try:  # one concatenation when every value has shape (D,)
            flat = np.concatenate(values).astype(np.float64, copy=False)
            lengths = np.fromiter(map(len, values), dtype=np.int64, count=len(values))
        except (TypeError, ValueError):
            flat = None
        if flat is None or flat.shape != (len(values) * dim,) or (lengths != dim).any() or \
                not np.isfinite(flat).all():  # fmt: skip
            for a, value in actions.items():  # name the first bad one
                check_action(value, (dim,), f"actions[{a!r}]")
        cmd = np.zeros((len(self.possible_agents), dim))
        cmd[rows] = flat.reshape(-1, dim)
        return cmd

    def state(self) -> np.ndarray:
        """(B N, 2D) float32: the true positions and velocities (``state_space``)."""
        return self.flock.state()

    def rewards_now(self) -> np.ndarray:
        """(B N,) the drones' rewards in the current state (``last_terms``: swarm 0's terms)."""
        out = self.flock.rewards().reshape(-1)
        self.last_terms = self.flock.terms(0)
        return out

    def record(self, path: str | Path | None, swarm: int = 0) -> None:
        """Record swarm ``swarm``'s next episode as a run folder (``envs.recorder``)."""
        self.flock.record(path, swarm)

    def render(self):
        return self.flock.render()

    def close(self):
        self.flock.close()
