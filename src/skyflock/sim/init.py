"""Config -> model parameters + initial state (placement, velocities, GPS errors)."""

from __future__ import annotations

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.sim import controllers
from skyflock.sim.comms import LINKS
from skyflock.sim.controllers.base import ARENA_SHAPES, MISSION_KINDS
from skyflock.sim.neighbors import pairs_within
from skyflock.sim.sensing import initial_errors
from skyflock.sim.state import Model, State, history_slots


def build_model(sc: Scenario) -> Model:
    """The frozen :class:`Model` of a scenario."""
    dt = sc.run.dt
    spec = controllers.get(sc.controller.name)
    return Model(
        dt=dt,
        tau=sc.vehicle.tau,
        a_max=sc.vehicle.a_max,
        v_max=sc.vehicle.v_max,
        refresh_steps=round(sc.sensing.refresh_period / dt),
        delay_steps=round(sc.comms.delay / dt),
        comm_range=sc.comms.range,
        link=LINKS[sc.comms.link],
        loss_p=sc.comms.loss_probability,
        loss_range=sc.comms.loss_range,
        link_key=rng.stream_key(sc.run.seed, "links"),
        gps_h=sc.sensing.refresh_period,
        gps_damping=sc.sensing.gps_damping,
        gps_spring=sc.sensing.gps_spring,
        gps_gain=float(
            np.sqrt(2 * sc.sensing.gps_damping * sc.sensing.gps_noise * sc.sensing.refresh_period)
        ),
        outer_gain=float(np.sqrt(2 * sc.noise.outer * dt)),
        collision_distance=sc.vehicle.collision_distance,
        skin=2.0 * sc.vehicle.collision_distance,
        controller=spec.ident,
        accel_output=spec.output == "acceleration",
    )


def arena_array(sc: Scenario) -> np.ndarray:
    """Arena in the controller protocol's layout (see controllers.base)."""
    return np.array([ARENA_SHAPES[sc.arena.shape], sc.arena.size], dtype=np.float64)


def mission_array(sc: Scenario) -> np.ndarray:
    """Mission in the controller protocol's layout (see controllers.base)."""
    target = np.zeros(3)
    target[: sc.run.dims] = sc.mission.target
    head = [MISSION_KINDS[sc.mission.kind], sc.mission.radius, sc.mission.slowdown]
    return np.array([*head, *target], dtype=np.float64)


def placement(sc: Scenario) -> np.ndarray:
    """Initial positions (N, D) in m, centred on the origin, at least min_separation apart."""
    sw, dim = sc.swarm, sc.run.dims
    gen = rng.stream(sc.run.seed, "placement")
    if sw.placement == "grid":
        return _grid(sw.count, dim, sw.extent, sw.min_separation, gen)
    pts = _draw(gen, sw.placement, sw.count, dim, sw.extent)
    for _ in range(200):
        clash = _clashing(pts, sw.min_separation)
        if not clash.any():
            return pts
        pts[clash] = _draw(gen, sw.placement, int(clash.sum()), dim, sw.extent)
    raise ConfigError(
        "swarm.min_separation",
        sw.min_separation,
        f"small enough to place {sw.count} drones in a {sw.placement} of extent "
        f"{sw.extent} m ({int(clash.sum())} still too close after 200 redraws)",
    )


def _draw(gen: np.random.Generator, shape: str, count: int, dim: int, extent: float):
    """``count`` points uniform in the square/cube or disc/ball of the given extent (m)."""
    out = np.empty((0, dim))
    while len(out) < count:
        pts = gen.uniform(-0.5 * extent, 0.5 * extent, (2 * count + 16, dim))
        if shape == "disc":
            pts = pts[np.einsum("ij,ij->i", pts, pts) <= (0.5 * extent) ** 2]
        out = np.concatenate([out, pts])
    return out[:count]


def _clashing(pts: np.ndarray, min_sep: float) -> np.ndarray:
    """Mask of the points to redraw: the later one of every pair closer than ``min_sep``.

    Keeping the earlier point of each pair leaves a set with no pair closer than
    ``min_sep``; the redrawn points are checked again against everyone.
    """
    if min_sep <= 0:
        return np.zeros(len(pts), bool)
    _, jj, rr = pairs_within(pts, np.ones(len(pts), np.bool_), min_sep)
    mask = np.zeros(len(pts), bool)
    mask[jj[rr < min_sep]] = True
    return mask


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


def initial_state(sc: Scenario, m: Model) -> State:
    """The state at t = 0. Messages 'sent' before t = 0 carry the initial state."""
    pos = placement(sc)
    vel = initial_velocities(sc)
    n, dim = pos.shape
    gen = rng.stream(sc.run.seed, "gps")
    s = sc.sensing
    args = (s.refresh_period, s.gps_damping, s.gps_spring, s.gps_noise)
    own_err, own_rate = initial_errors(gen, (n, dim), *args)
    sent_err, sent_rate = initial_errors(gen, (n, dim), *args)
    slots = history_slots(m.delay_steps, m.refresh_steps)
    return State(
        pos=pos,
        vel=vel,
        active=np.ones(n, dtype=np.bool_),
        command=vel.copy(),
        own_err=own_err,
        own_rate=own_rate,
        sent_err=sent_err,
        sent_rate=sent_rate,
        hist_pos=np.repeat((pos + sent_err)[None], slots, axis=0),
        hist_vel=np.repeat((vel + sent_rate)[None], slots, axis=0),
        new_vel=vel.copy(),
        prev_pos=pos.copy(),
        built_pos=pos.copy(),
    )
