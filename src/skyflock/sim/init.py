"""Config -> initial state (placement, velocities; the stages' own arrays as they declare
them) and the controller's arrays.

The parameters of the stages are built by ``step.build_model``.
"""

from __future__ import annotations

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel
from skyflock.sim.controllers.base import (
    ARENA_SHAPES,
    MISSION_KINDS,
    MISSION_SIZE,
    OBSTACLE_KINDS,
)
from skyflock.sim.state import initial_array
from skyflock.sim.step import STATE_VARS, STATEFUL, Model, State, sizes


def arena_array(sc: Scenario) -> np.ndarray:
    """Arena and obstacles in the controller protocol's layout (see controllers.base)."""
    obstacles = sc.arena.obstacles
    out = [ARENA_SHAPES[sc.arena.shape], sc.arena.size, float(len(obstacles))]
    for ob in obstacles:
        centre = (*ob.centre, 0.0, 0.0, 0.0)[:3]
        out += [OBSTACLE_KINDS[ob.shape], *centre, ob.radius]
    return np.array(out, dtype=np.float64)


def obstacle_clearance(sc: Scenario, pos: np.ndarray) -> np.ndarray:
    """(..., K) distance (m) of positions (..., D) to the surface of each obstacle.

    Negative inside. A cylinder's distance is horizontal; a sphere's is in all D axes.
    """
    out = np.empty((*pos.shape[:-1], len(sc.arena.obstacles)))
    for k, ob in enumerate(sc.arena.obstacles):
        axes = 2 if ob.shape == "cylinder" else pos.shape[-1]
        off = pos[..., :axes] - np.asarray(ob.centre[:axes])
        out[..., k] = np.linalg.norm(off, axis=-1) - ob.radius
    return out


def mission_array(sc: Scenario) -> np.ndarray:
    """Mission in the controller protocol's layout (see controllers.base); the target's
    position and velocity are filled in by ``mission.track_target`` before each refresh."""
    out = np.zeros(MISSION_SIZE)
    out[:3] = [MISSION_KINDS[sc.mission.kind], sc.mission.radius, sc.mission.slowdown]
    if sc.mission.kind == "target":
        out[3 : 3 + sc.run.dims] = sc.mission.target
    elif sc.mission.kind == "waypoints":
        out[3 : 3 + sc.run.dims] = sc.mission.waypoints[0]
    return out


def placement(sc: Scenario) -> np.ndarray:
    """Initial positions (N, D) in m, centred on the origin, at least min_separation apart."""
    sw, dim = sc.swarm, sc.run.dims
    gen = rng.stream(sc.run.seed, "placement")
    if sw.placement == "grid":
        return _grid(sw.count, dim, sw.extent, sw.min_separation, gen)
    accepted = np.empty((sw.count, dim))
    n_ok, tries = 0, 0
    while n_ok < sw.count and tries < 50 * sw.count + 10_000:
        batch = _draw(gen, sw.placement, 2 * (sw.count - n_ok) + 64, dim, sw.extent)
        n_ok = _sequential_accept(accepted, n_ok, batch, sw.min_separation, sw.extent)
        tries += len(batch)
    if n_ok < sw.count:
        raise ConfigError(
            "swarm.min_separation",
            sw.min_separation,
            f"small enough to place {sw.count} drones in a {sw.placement} of extent "
            f"{sw.extent} m (only {n_ok} fitted)",
        )
    return accepted


def _draw(gen: np.random.Generator, shape: str, count: int, dim: int, extent: float):
    """``count`` points uniform in the square/cube or disc/ball of the given extent (m)."""
    out = np.empty((0, dim))
    while len(out) < count:
        pts = gen.uniform(-0.5 * extent, 0.5 * extent, (2 * count + 16, dim))
        if shape == "disc":
            pts = pts[np.einsum("ij,ij->i", pts, pts) <= (0.5 * extent) ** 2]
        out = np.concatenate([out, pts])
    return out[:count]


@kernel
def _sequential_accept(accepted, n_ok, pts, min_sep, extent):
    """Random sequential adsorption: keep each candidate at least ``min_sep`` from all kept.

    A grid of linked lists (cell side >= min_sep) holds the kept points; returns the new count.
    """
    n, dim = accepted.shape
    # cells of side extent/per >= min_sep (so the 3^D block around a cell holds every kept
    # point closer than min_sep), and at most ~4N cells
    cap = int((4 * n + 64) ** (1 / dim))
    per = max(1, min(int(extent / min_sep), cap)) if min_sep > 0 else 1
    size = extent / per
    head = np.full(per**dim, -1, np.int64)
    nxt = np.empty(n, np.int64)
    kept = n_ok  # points already kept before this batch: only indexed, never tested
    for t in range(kept + pts.shape[0]):
        if n_ok == n:
            break
        p = accepted[t] if t < kept else pts[t - kept]
        cx = min(int((p[0] + 0.5 * extent) / size), per - 1)
        cy = min(int((p[1] + 0.5 * extent) / size), per - 1)
        cz = min(int((p[2] + 0.5 * extent) / size), per - 1) if dim == 3 else 0
        fresh = t >= kept
        ok = True
        if fresh and min_sep > 0:
            for x in range(max(cx - 1, 0), min(cx + 2, per)):
                for y in range(max(cy - 1, 0), min(cy + 2, per)):
                    for z in range(max(cz - 1, 0), min(cz + 2, per) if dim == 3 else 1):
                        q = head[(x * per + y) * per + z if dim == 3 else x * per + y]
                        while q >= 0 and ok:
                            d2 = 0.0
                            for a in range(dim):
                                d2 += (p[a] - accepted[q, a]) ** 2
                            ok = d2 >= min_sep * min_sep
                            q = nxt[q]
        if not ok:
            continue
        if fresh:
            for a in range(dim):
                accepted[n_ok, a] = p[a]
        slot = n_ok if fresh else t
        c = (cx * per + cy) * per + cz if dim == 3 else cx * per + cy
        nxt[slot] = head[c]
        head[c] = slot
        if fresh:
            n_ok += 1
    return n_ok


def _grid(count, dim, extent, min_sep, gen):
    side = int(np.ceil(count ** (1.0 / dim) - 1e-9))
    spacing = extent / side
    if spacing < min_sep:
        raise ConfigError(
            "swarm.min_separation", min_sep, f"<= grid spacing {spacing:.6g} m for this extent"
        )
    idx = np.stack(np.unravel_index(np.arange(count), (side,) * dim), axis=1)
    jitter = gen.uniform(-0.5, 0.5, (count, dim)) * (spacing - min_sep)
    return (idx + 0.5) * spacing - 0.5 * extent + jitter


def initial_velocities(sc: Scenario) -> np.ndarray:
    """Initial velocities (N, D) in m/s: speed ``swarm.speed``, random or +x headings."""
    n, dim = sc.swarm.count, sc.run.dims
    if sc.swarm.heading == "aligned":
        vel = np.zeros((n, dim))
        vel[:, 0] = sc.swarm.speed
        return vel
    u = rng.stream(sc.run.seed, "heading").standard_normal((n, dim))
    return sc.swarm.speed * u / np.linalg.norm(u, axis=1, keepdims=True)


def initial_state(sc: Scenario, model: Model) -> State:
    """The state at t = 0: positions and velocities from here, every other array as its
    stage declares it (``step.STATEFUL``)."""
    pos = placement(sc)
    inside = obstacle_clearance(sc, pos) <= 0
    if inside.any():
        k = int(np.argmax(inside.any(axis=0)))
        raise ConfigError(
            f"arena.obstacles[{k}]",
            sc.arena.obstacles[k].model_dump(),
            "an obstacle clear of the initial placement (a drone starts inside it)",
        )
    z = sizes(sc)
    made = {"pos": pos, "vel": initial_velocities(sc)}
    for module in STATEFUL:
        if hasattr(module, "initial_values"):
            made |= module.initial_values(sc, model, z, made)
    for var in STATE_VARS:
        if var.name not in made:
            made[var.name] = initial_array(var, z, made)
    return State(**made)
