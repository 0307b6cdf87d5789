"""Learning environments on skyflock's realistic agent model (issues 15, 22; docs/learning.md).

- ``FlockingEnv``: a PettingZoo ``ParallelEnv``, one drone per agent (of one or B swarms);
- ``SwarmEnv``: one swarm as a Gymnasium ``Env`` (stacked arrays), ``skyflock/Flocking-v0``;
- ``SwarmVectorEnv``: B swarms as a Gymnasium ``VectorEnv``, ``skyflock/FlockingVector-v0``;
- ``FlockingVecEnv``: B swarms as a Stable-Baselines3 ``VecEnv``, one row per drone;
- ``BatchedSwarms``: B independent swarms stepped together, seeded from one root seed;
- ``Swarm``: the array API underneath (no PettingZoo or Gymnasium needed);
- ``export_policy``: a trained torch / SB3 policy as the weights of ``controller.name =
  "policy"``, which ``skyflock run`` flies.

``FlockingEnv``, ``SwarmEnv`` and ``SwarmVectorEnv`` need pettingzoo and gymnasium (the dev
extra), ``FlockingVecEnv`` and ``export_policy`` stable-baselines3 / torch (the rl extra).
Importing this package registers the Gymnasium ids (when gymnasium is installed), so
``gymnasium.make("skyflock/Flocking-v0")`` and ``gymnasium.make_vec(
"skyflock/FlockingVector-v0", num_envs=B)`` work after ``import skyflock.envs``.
"""

from __future__ import annotations

import importlib

_NAMES = {"FlockingEnv": "parallel", "SwarmEnv": "single", "BatchedSwarms": "batch",
          "Swarm": "core", "RewardWeights": "rewards", "SwarmVectorEnv": "vector",
          "FlockingVecEnv": "sb3", "supersuit_vec_env": "sb3",
          "export_policy": "export"}  # fmt: skip
__all__ = list(_NAMES)

IDS = {"skyflock/Flocking-v0": ("skyflock.envs.single:SwarmEnv",
                                "skyflock.envs.vector:SwarmVectorEnv"),
       "skyflock/FlockingVector-v0": (None, "skyflock.envs.vector:SwarmVectorEnv")}  # fmt: skip


def _register() -> None:
    """The Gymnasium ids (once; nothing without gymnasium)."""
    try:
        import gymnasium
    except ImportError:
        return
    for env_id, (entry, vector) in IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=entry, vector_entry_point=vector,
                               disable_env_checker=False)  # fmt: skip


_register()


def __getattr__(name: str):
    if name not in _NAMES:
        raise AttributeError(name)
    return getattr(importlib.import_module(f"skyflock.envs.{_NAMES[name]}"), name)
