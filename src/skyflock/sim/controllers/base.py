"""Controller registry and the common protocol.

A controller is a compiled kernel with the signature

    kernel(own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out) -> None

own_pos, own_vel: (D,) the agent's measured state (m, m/s); nb_pos, nb_vel: (k, D) its
neighbours' received (delayed, noisy) states; params: (P,) float64, the agent's row of
``agent_params`` (``pack`` tiled over the swarm, or ``pack_agents`` for controllers whose
agents have roles);
arena: ARENA layout; mission: MISSION layout; out: (D,) written with the command.
``output`` says whether the command is a desired velocity (m/s) or an acceleration
(m/s^2); accelerations become v_d = v_meas + tau*u in the core (DESIGN section 2, step 5).

Registering a :class:`ControllerSpec` with the kernel and its two entry kernels (three
lines in the controller's module, see ``vasarhelyi.py``) is all a new controller needs;
the time loop itself never changes, and a run compiles only its own controller.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from skyflock.config.schema import ControllerConfig, Scenario

# arena array: [shape, size, n obstacles, then per obstacle: kind, x, y, z, radius (m)];
# shape 0 none, 1 square (side, m), 2 circle (diameter, m), 3 periodic box (side, m; no
# walls); obstacle kind 1 sphere (a disc in 2-D), 2 vertical cylinder (z ignored).
SQUARE, CIRCLE, PERIODIC = 1.0, 2.0, 3.0
ARENA_SHAPES = {"none": 0.0, "square": SQUARE, "circle": CIRCLE, "periodic": PERIODIC}
SPHERE, CYLINDER = 1.0, 2.0
OBSTACLE_KINDS = {"sphere": SPHERE, "cylinder": CYLINDER}
OBSTACLES_AT, OBSTACLE_SIZE = 3, 5
# mission array: [kind, radius (m), slowdown (m), target x, y, z (m), target vx, vy, vz (m/s),
# refresh index]; kind 0 none, 1 a target (static, or moving: updated before every refresh).
# The refresh index (written before every refresh) lets controllers draw counter-based noise.
TARGET = 1.0
MISSION_KINDS = {"none": 0.0, "target": TARGET, "waypoints": TARGET, "random_waypoint": TARGET}
MISSION_SIZE = 10
REFRESH_INDEX = 9


@dataclass(frozen=True)
class ControllerSpec:
    """One registered controller."""

    name: str
    ident: int
    output: str  # "velocity" or "acceleration"
    pack: Callable[[ControllerConfig], np.ndarray]
    kernel: Callable  # the compiled kernel with the protocol's signature
    advance: Callable  # the time loop compiled for this controller (``step.advance``)
    refresh: Callable  # the refresh of a block of agents (``step.refresh_agents``)
    pack_agents: Callable[[Scenario], np.ndarray] | None = None  # (N, P) rows with roles


REGISTRY: dict[str, ControllerSpec] = {}


def register(spec: ControllerSpec) -> ControllerSpec:
    """Add a controller; names and ids must be unique."""
    if spec.name in REGISTRY or any(s.ident == spec.ident for s in REGISTRY.values()):
        raise ValueError(f"controller {spec.name!r} (id {spec.ident}) registered twice")
    REGISTRY[spec.name] = spec
    return spec


def get(name: str) -> ControllerSpec:
    """The registered controller ``name``."""
    return REGISTRY[name]


def agent_params(sc: Scenario) -> np.ndarray:
    """(N, P) parameter rows of the scenario's controller, one per agent."""
    spec = get(sc.controller.name)
    if spec.pack_agents is not None:
        return np.ascontiguousarray(spec.pack_agents(sc), dtype=np.float64)
    return np.ascontiguousarray(np.tile(spec.pack(sc.controller), (sc.swarm.count, 1)))
