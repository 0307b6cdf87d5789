"""``BatchedSwarms``: B independent swarms of one scenario, stepped together.

Swarm b runs with run.seed = the b-th child of ``numpy.random.SeedSequence(root_seed)``
(its first 32-bit word), so one root seed fixes the whole batch and swarm b is the plain
run of that seed. The swarms' compiled steps release the GIL and run on ``threads``
threads; each swarm is one compiled call per step (not one call for the whole batch).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from skyflock.config.schema import Scenario
from skyflock.envs.core import Swarm, with_seed
from skyflock.envs.rewards import RewardWeights, combine, reward_weights, terms
from skyflock.sim.run import default_threads


def batch_seeds(root_seed: int, batch: int) -> list[int]:
    """The run seeds of B swarms from one root seed (SeedSequence children)."""
    kids = np.random.SeedSequence(root_seed).spawn(batch)
    return [int(kid.generate_state(1, np.uint32)[0]) for kid in kids]


class BatchedSwarms:
    """B swarms of ``sc``: ``reset()`` -> (B, N, obs_size), ``step(command (B, N, D))`` ->
    (B, N, obs_size); ``rewards()`` -> (B, N); ``active`` (B, N); ``done``."""

    def __init__(self, sc: Scenario, batch: int, root_seed: int = 0, neighbours: int = 8,
                 accel: bool = False, reward: RewardWeights | dict | None = None,
                 threads: int | None = None):  # fmt: skip
        self.seeds = batch_seeds(root_seed, batch)
        self.swarms = [Swarm(with_seed(sc, s), neighbours, accel) for s in self.seeds]
        self.weights = reward_weights(reward)
        self.threads = threads or default_threads()
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def _map(self, fn, *args):
        if self._pool is None:
            return list(map(fn, self.swarms, *args))
        return list(self._pool.map(fn, self.swarms, *args))

    def reset(self) -> np.ndarray:
        return np.stack(self._map(Swarm.reset))

    def step(self, command: np.ndarray) -> np.ndarray:
        return np.stack(self._map(Swarm.step, command))

    @property
    def active(self) -> np.ndarray:
        return np.stack([sw.st.active for sw in self.swarms])

    @property
    def done(self) -> bool:
        return self.swarms[0].done

    def rewards(self) -> np.ndarray:
        """(B, N) the drones' rewards now (``envs.rewards``)."""
        out = []
        for sw in self.swarms:
            st = sw.st
            parts = terms(sw.sc, st.pos, st.vel, st.active, sw.mission, sw.arena,
                          self.weights.v_flock)  # fmt: skip
            out.append(combine(self.weights, parts, st.active))
        return np.stack(out)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
