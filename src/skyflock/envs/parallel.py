"""``FlockingEnv``: a PettingZoo ``ParallelEnv`` of one swarm (one step = one refresh t_s)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from skyflock.config.loader import load_scenario
from skyflock.config.schema import Scenario
from skyflock.envs.core import Swarm
from skyflock.envs.rewards import RewardWeights, combine, reward_weights, terms
from skyflock.errors import ConfigError
from skyflock.sim.controllers.policy import head_size, slot_size


def observation_box(k_slots: int, dim: int, n: int) -> spaces.Box:
    """The Box of one drone's observation (layout: ``sim.controllers.policy``), float64:
    positions (m), velocities (m/s), ages (s) and the wall distance (m) unbounded, flags in
    [0, 1], the neighbours heard in [0, N - 1]."""
    low = np.full(head_size(dim) + k_slots * slot_size(dim), -np.inf)
    high = -low
    flags = [2 * dim] + [head_size(dim) + s * slot_size(dim) for s in range(k_slots)]
    low[flags], high[flags] = 0.0, 1.0
    low[3 * dim + 2], high[3 * dim + 2] = 0.0, max(n - 1, 0)
    return spaces.Box(low, high, dtype=np.float64)


def action_box(sc: Scenario, action: str) -> spaces.Box:
    """The Box of one drone's action: "velocity", a desired velocity in m/s per axis within
    +-vehicle.v_max, or "acceleration", m/s^2 within +-vehicle.a_max; else a ConfigError."""
    if action not in ("velocity", "acceleration"):
        raise ConfigError("action", action, "'velocity' or 'acceleration'")
    limit = sc.vehicle.v_max if action == "velocity" else sc.vehicle.a_max
    return spaces.Box(-limit, limit, (sc.run.dims,), dtype=np.float64)


class FlockingEnv(ParallelEnv):
    """The drones of one swarm as PettingZoo agents ``drone_0`` .. ``drone_{N-1}``.

    ``scenario``: a Scenario or a preset/file name. Each step holds every drone's action
    for one sensor refresh period (sensing.refresh_period) while the whole model runs in
    compiled code (``envs.core.Swarm``); observations are what the drone's controller
    would receive (``sim.controllers.policy`` documents the layout). Drones that land or
    crash terminate; every drone is truncated at run.duration. ``reward``: the weights of
    the named terms (``envs.rewards``): the scenario's [reward] section, with the fields of
    a table given here in place of its own. ``action``: "velocity" (m/s, clipped to
    +-vehicle.v_max) or "acceleration" (m/s^2, clipped to +-vehicle.a_max; v_d = v_meas +
    tau u).
    """

    metadata: ClassVar[dict] = {"name": "skyflock_flocking_v0", "render_modes": []}

    def __init__(self, scenario: Scenario | str = "tiny", neighbours: int = 8,
                 reward: RewardWeights | dict | None = None,
                 action: str = "velocity"):  # fmt: skip
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self._act_space = action_box(sc, action)
        self.swarm = Swarm(sc, neighbours, accel=action == "acceleration")
        self.weights = reward_weights(reward, sc)
        n, dim = sc.swarm.count, sc.run.dims
        self.possible_agents = [f"drone_{i}" for i in range(n)]
        self.agents = []
        self._obs_space = observation_box(neighbours, dim, n)
        self.observation_spaces = dict.fromkeys(self.possible_agents, self._obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, self._act_space)
        self.last_terms: dict[str, np.ndarray] = {}

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        obs = self.swarm.reset(seed)
        self.agents = list(self.possible_agents)
        return self._obs_dict(obs), {a: {} for a in self.agents}

    def step(self, actions):
        sw = self.swarm
        cmd = np.zeros((len(self.possible_agents), sw.dim))
        for agent, value in actions.items():
            cmd[int(agent[6:])] = value
        lim = self._act_space.high
        obs = sw.step(np.clip(cmd, -lim, lim))
        rewards = self.rewards_now()
        active, over = sw.st.active, sw.done
        alive = self.agents
        rew = {a: float(rewards[int(a[6:])]) for a in alive}
        term = {a: not bool(active[int(a[6:])]) for a in alive}
        trunc = dict.fromkeys(alive, over)
        out = self._obs_dict(obs, alive)
        infos = {a: {} for a in alive}
        self.agents = [a for a in alive if not (term[a] or over)]
        return out, rew, term, trunc, infos

    def rewards_now(self) -> np.ndarray:
        """(N,) the drones' rewards in the current state (``last_terms``: the terms)."""
        sw = self.swarm
        st = sw.st
        self.last_terms = terms(sw.sc, st.pos, st.vel, st.active, sw.mission, sw.arena,
                                self.weights.preferred_speed)  # fmt: skip
        return combine(self.weights, self.last_terms, st.active)

    def state(self) -> np.ndarray:
        """The true positions and velocities (N, 2D), m and m/s."""
        return np.concatenate([self.swarm.st.pos, self.swarm.st.vel], axis=1)

    def _obs_dict(self, obs, agents=None):
        return {a: obs[int(a[6:])].copy() for a in (agents or self.agents)}
