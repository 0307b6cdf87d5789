"""Learning environments on skyflock's realistic agent model (issue 15; docs/learning.md).

- ``FlockingEnv``: a PettingZoo ``ParallelEnv``, one drone per agent;
- ``SwarmEnv``: one swarm as a Gymnasium ``Env`` (stacked arrays);
- ``BatchedSwarms``: B independent swarms stepped together, seeded from one root seed;
- ``SwarmVectorEnv``: those B swarms as a Gymnasium ``VectorEnv`` (next-step autoreset);
- ``Swarm``: the array API underneath (no PettingZoo or Gymnasium needed).

``FlockingEnv``, ``SwarmEnv`` and ``SwarmVectorEnv`` need pettingzoo and gymnasium (the test extra).
"""

from __future__ import annotations

import importlib

_NAMES = {"FlockingEnv": "parallel", "SwarmEnv": "single", "BatchedSwarms": "batch",
          "Swarm": "core", "RewardWeights": "rewards", "SwarmVectorEnv": "vector"}  # fmt: skip
__all__ = list(_NAMES)


def __getattr__(name: str):
    if name not in _NAMES:
        raise AttributeError(name)
    return getattr(importlib.import_module(f"skyflock.envs.{_NAMES[name]}"), name)
