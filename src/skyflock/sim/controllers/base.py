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

# arena array: [shape, size, n obstacles, then per obstacle: kind, x, y, z, radius (m)];
# shape 0 none, 1 square (side, m), 2 circle (diameter, m), 3 periodic box (side, m; no
# walls); obstacle kind 1 sphere (a disc in 2-D), 2 vertical cylinder (z ignored).
SQUARE, CIRCLE, PERIODIC = 1.0, 2.0, 3.0
ARENA_SHAPES = {"none": 0.0, "square": SQUARE, "circle": CIRCLE, "periodic": PERIODIC}
SPHERE, CYLINDER = 1.0, 2.0
OBSTACLE_KINDS = {"sphere": SPHERE, "cylinder": CYLINDER}
OBSTACLES_AT, OBSTACLE_SIZE = 3, 5
# mission array: [kind, radius (m), slowdown (m), target x, y, z (m), target vx, vy, vz (m/s)];
# kind 0 none, 1 a target (static, or moving: updated before every refresh).
TARGET = 1.0
MISSION_KINDS = {"none": 0.0, "target": TARGET, "waypoints": TARGET, "random_waypoint": TARGET}
MISSION_SIZE = 9
# ctx array: [refresh index, agent index, random key]
CTX_REFRESH, CTX_AGENT, CTX_KEY = range(3)
CTX_SIZE = 3
