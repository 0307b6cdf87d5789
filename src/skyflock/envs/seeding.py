"""The one seeding rule of every environment (Gymnasium's convention).

``reset(seed=s)`` seeds the environment's own generator once and runs that episode with
run.seed = s (B swarms: s for B = 1, else ``batch.batch_seeds(s, B)``; a list of B ints gives
them directly); every swarm b then has its generator ``numpy.random.default_rng(seed_b)``.
``reset()`` continues: swarm b's next episode runs with run.seed = that generator's
``integers(2**31)``. At a first ``reset()`` without a seed the generators come from fresh
entropy. So two ``reset()`` in a row give different episodes, two ``reset(seed=s)`` the same,
and each episode is exactly ``skyflock run`` with its run.seed.
"""

from __future__ import annotations

import numpy as np

from skyflock.envs.batch import batch_seeds
from skyflock.errors import ConfigError

SEED_HIGH = 2**31  # later episodes' run seeds are drawn in [0, SEED_HIGH)


def check_seed(seed, name: str = "seed") -> int | None:
    """None, or ``seed`` as an int >= 0; a ConfigError for a float, bool, string or < 0."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(name, seed, "None or an integer >= 0")
    return int(seed)


class SwarmSeeds:
    """The generators of ``count`` swarms under the rule above."""

    def __init__(self, count: int):
        self.count = count
        self.rngs: list[np.random.Generator] | None = None

    def reset(self, seed=None) -> list[int]:
        """The run seeds of every swarm's next episode (``seed``: an int, B ints or None)."""
        if seed is not None:
            seeds = self.given(seed)
            self.rngs = [np.random.default_rng(s) for s in seeds]
            return seeds
        if self.rngs is None:
            self.rngs = [np.random.default_rng() for _ in range(self.count)]
        return [self.next(b) for b in range(self.count)]

    def next(self, b: int) -> int:
        """Swarm b's next run seed (from its generator)."""
        return int(self.rngs[b].integers(SEED_HIGH))

    def given(self, seed) -> list[int]:
        if isinstance(seed, list | tuple | np.ndarray):
            seeds = [check_seed(s) for s in seed]
            if len(seeds) != self.count or None in seeds:
                raise ConfigError("seed", list(seed), f"None, an integer >= 0 or a list of "
                                  f"{self.count} of them (one per swarm)")  # fmt: skip
            return seeds
        seed = check_seed(seed)
        return [seed] if self.count == 1 else batch_seeds(seed, self.count)
