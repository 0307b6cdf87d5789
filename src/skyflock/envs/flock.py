"""``Flock``: what every environment shares, over ``BatchedSwarms``: the spaces
(``envs.spaces``), the seeding rule (``envs.seeding``), strict actions, the rewards, the
frames (``envs.render``) and the recorded episodes (``envs.recorder``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skyflock.config.loader import load_scenario
from skyflock.config.schema import Scenario
from skyflock.envs.batch import BatchedSwarms
from skyflock.envs.recorder import Recorder
from skyflock.envs.render import Painter, check_render_mode
from skyflock.envs.rewards import TERMS, RewardWeights
from skyflock.envs.seeding import SwarmSeeds
from skyflock.envs.spaces import drone_spaces
from skyflock.errors import ConfigError
from skyflock.geometry.layout import TARGET


def as_scenario(scenario: Scenario | str) -> Scenario:
    """A Scenario, or the preset / TOML file of that name."""
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, str | Path):
        raise ConfigError("scenario", scenario, "a Scenario, a preset name or a TOML file")
    return load_scenario(str(scenario))


def check_count(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ConfigError(name, value, "an integer >= 1")
    return int(value)


class Flock:
    """B = ``swarms`` swarms of ``scenario``; observations (B, N, S) float32 in the units of
    ``spaces`` (SI, or [-1, 1] with ``normalise``), actions (B, N, D)."""

    def __init__(self, scenario: Scenario | str = "tiny", swarms: int = 1, neighbours: int = 8,
                 reward: RewardWeights | dict | None = None, action: str = "velocity",
                 normalise: bool = False, threads: int | None = None,
                 render_mode: str | None = None, record: str | Path | None = None):  # fmt: skip
        self._args = (scenario, swarms, neighbours, reward, action, normalise, threads,
                      render_mode, record)  # fmt: skip
        self.sc = sc = as_scenario(scenario)
        self.count = check_count(swarms, "swarms")
        self.spaces = drone_spaces(sc, neighbours, action, normalise)
        self.render_mode = check_render_mode(render_mode)
        self.batch = BatchedSwarms(sc, self.count, 0, int(neighbours), action == "acceleration",
                                   reward, threads)  # fmt: skip
        self.weights = self.batch.weights
        self.seeds = SwarmSeeds(self.count)
        self.n, self.dim = sc.swarm.count, sc.run.dims
        self.started = False
        self.recorder: Recorder | None = None
        if record is not None:
            self.record(record)
        self._painter: Painter | None = None

    def __getstate__(self) -> dict:
        """Pickled (SuperSuit copies envs so, ``copy.deepcopy`` too) as its arguments and its
        generators: the copy is a fresh env, to be reset, whose ``reset()`` without a seed
        continues from the same generator states."""
        return {"args": self._args, "rngs": self.seeds.rngs}

    def __setstate__(self, state: dict) -> None:
        self.__init__(*state["args"])
        self.seeds.rngs = state["rngs"]

    # episodes
    def reset(self, seed=None) -> np.ndarray:
        """Every swarm starts a new episode (the seeding rule); observations (B, N, S)."""
        seeds = self.seeds.reset(seed)
        raw = self.batch.reset(seeds)
        self.started = True
        if self.recorder is not None:
            self.recorder.start(self.batch.swarms[self.recorder.swarm])
        return self.spaces.observe(raw)

    def reset_swarms(self, indices) -> np.ndarray:
        """Swarms ``indices`` start new episodes (seeds from their generators)."""
        indices = [int(b) for b in indices]
        raw = self.batch.reset_swarms(indices, [self.seeds.next(b) for b in indices])
        rec = self.recorder
        if rec is not None and rec.swarm in indices:
            rec.start(self.batch.swarms[rec.swarm])
        return self.spaces.observe(raw)

    def require_reset(self, what: str = "step") -> None:
        if not self.started:
            raise ConfigError(what, "called before reset()", "reset() first, then step()")

    def step(self, action, shape: tuple | None = None, skip=None, name: str = "action"):
        """Hold ``action`` (exactly ``shape``, default (B, N, D)) for one refresh; the next
        observations (B, N, S). ``skip`` (B,): swarms left as they are."""
        self.require_reset()
        shape = shape or (self.count, self.n, self.dim)
        cmd = self.spaces.command(action, shape, name).reshape(self.count, self.n, self.dim)
        raw = self.batch.step(cmd, skip=skip)
        if self.recorder is not None:
            self.recorder.add(self.batch.swarms[self.recorder.swarm])
        return self.spaces.observe(raw)

    def rewards(self) -> np.ndarray:
        """(B, N) the drones' rewards now (``envs.rewards``)."""
        return self.batch.rewards()

    def terms(self, b: int = 0) -> dict[str, np.ndarray]:
        """Swarm b's reward terms (N,) of the last ``rewards()``."""
        return dict(zip(TERMS, self.batch.terms[b].copy(), strict=True))

    @property
    def active(self) -> np.ndarray:
        return self.batch.active

    @property
    def dones(self) -> np.ndarray:
        """(B,) whose run.duration is over."""
        return self.batch.dones

    def state(self) -> np.ndarray:
        """(B N, 2D) float32: every drone's true position and velocity (``spaces.state``)."""
        self.require_reset("state")
        pos = np.concatenate([sw.st.pos for sw in self.batch.swarms])
        vel = np.concatenate([sw.st.vel for sw in self.batch.swarms])
        return self.spaces.state(pos, vel)

    # watching
    def record(self, path: str | Path | None, swarm: int = 0) -> None:
        """Record swarm ``swarm``'s next episode (``{episode}`` in ``path``: every episode)
        as a run folder (``envs.recorder``); None: stop (what was recorded is written)."""
        if self.recorder is not None and self.recorder.rec is not None:
            self.recorder.write()
        if path is None:
            self.recorder = None
            return
        if isinstance(swarm, bool) or not isinstance(swarm, int) or not 0 <= swarm < self.count:
            raise ConfigError("swarm", swarm, f"an integer in 0 .. {self.count - 1}")
        self.recorder = Recorder(path, swarm)

    def render(self):
        """Swarm 0's frame (H, W, 3) uint8 with render_mode "rgb_array", else None."""
        if self.render_mode is None:
            return None
        self.require_reset("render")
        sw = self.batch.swarms[0]
        if self._painter is None:
            self._painter = Painter(self.sc)
        target = sw.mission[3 : 3 + self.dim] if sw.mission[0] == TARGET else None
        return self._painter.frame(sw.st.pos, sw.st.vel, np.asarray(sw.st.active),
                                   sw.k * self.sc.run.dt, target)  # fmt: skip

    def close(self) -> None:
        if self.recorder is not None and self.recorder.rec is not None:
            self.recorder.write()
        self.batch.close()
