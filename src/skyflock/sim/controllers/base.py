"""The controller protocol: the kernel signature and the layouts of its arrays.

A controller is a compiled kernel (``@skyflock.kernel``) with the signature

    kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out) -> None

- own_pos, own_vel: (D,) float64, the agent's own measured state (m, m/s): current true
  state plus its own GPS error;
- nb_pos, nb_vel: (k, D) float64, the states of the k neighbours it received (delayed,
  with their senders' GPS error; in a periodic box the image nearest the agent);
- nb_age: (k,) float64, the age of each neighbour's data in s (comms.delay, plus the time
  since a held message was heard: docs/model.md section 4b);
- params: (P,) float64, the agent's parameter row (``pack(params)``, or a row of
  ``pack_agents(scenario)`` for controllers whose agents have roles);
- arena: the ARENA layout below; mission: the MISSION layout below (an agent that does not
  know the target gets kind 0);
- ctx: (3,) int64, [refresh index, agent index, random key]: the key is the controller's
  own stream of the run's seed, for counter-based draws ``hash_uniform(key, refresh,
  agent, k)`` that do not depend on threads or on the order agents are visited;
- out: (D,) float64, to be written with the command: a desired velocity in m/s, or an
  acceleration in m/s^2 when the parameter model's ``output`` is "acceleration" (the core
  then uses v_d = v_meas + tau u; DESIGN section 2, step 5).

The kernel must depend only on its arguments (synchronous update: every agent reads the
same snapshot). ``controllers.registry`` compiles it into the time loop; a controller module
defines ``Params`` and ``kernel`` (docs/controllers.md), nothing else is needed.
"""

from __future__ import annotations

from skyflock.geometry.layout import (  # noqa: F401  (the protocol's layouts, re-exported)
    ARENA_SHAPES,
    CIRCLE,
    CTX_AGENT,
    CTX_KEY,
    CTX_REFRESH,
    CTX_SIZE,
    CYLINDER,
    MISSION_KINDS,
    MISSION_SIZE,
    OBSTACLE_KINDS,
    OBSTACLE_SIZE,
    OBSTACLES_AT,
    PERIODIC,
    SPHERE,
    SQUARE,
    TARGET,
)
