"""The array layouts of the controller protocol (``sim.controllers.base`` documents them)."""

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
