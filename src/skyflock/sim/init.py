"""Config -> model parameters + initial state (placement, velocities, GPS errors)."""

from __future__ import annotations

import numpy as np
from numba import njit

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.sim import controllers
from skyflock.sim.comms import LINKS
from skyflock.sim.controllers.base import ARENA_SHAPES, MISSION_KINDS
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
    accepted = np.empty((sw.count, dim))
    n_ok, tries = 0, 0
    budget = 100 * sw.count + 10_000
    while n_ok < sw.count and tries < budget:
        batch = max(1024, 2 * (sw.count - n_ok))
        pts = gen.uniform(-0.5 * sw.extent, 0.5 * sw.extent, (batch, dim))
        if sw.placement == "disc":
            pts = pts[np.einsum("ij,ij->i", pts, pts) <= (0.5 * sw.extent) ** 2]
        n_ok = _accept(accepted, n_ok, pts, sw.min_separation, sw.extent)
        tries += batch
    if n_ok < sw.count:
        raise ConfigError(
            "swarm.min_separation",
            sw.min_separation,
            f"small enough to place {sw.count} drones in a {sw.placement} of extent "
            f"{sw.extent} m (only {n_ok} fitted)",
        )
    return accepted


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


@njit(cache=True)
def _accept(accepted, n_ok, pts, min_sep, extent):
    """Random sequential adsorption: keep candidates at least ``min_sep`` from all kept."""
    n, dim = accepted.shape
    cell = max(min_sep, extent / 512.0)
    per = int(extent / cell) + 1
    total = per**dim
    head = np.full(total, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    coords = np.empty(dim, np.int64)

    def flat(c):
        f = 0
        for a in range(dim):
            f = f * per + c[a]
        return f

    for t in range(n_ok):
        for a in range(dim):
            coords[a] = min(int((accepted[t, a] + 0.5 * extent) / cell), per - 1)
        f = flat(coords)
        nxt[t] = head[f]
        head[f] = t
    probe = np.empty(dim, np.int64)
    for q in range(pts.shape[0]):
        if n_ok == n:
            break
        for a in range(dim):
            coords[a] = min(int((pts[q, a] + 0.5 * extent) / cell), per - 1)
        ok = True
        for off in range(3**dim):
            rem = off
            inside = True
            for a in range(dim):
                probe[a] = coords[a] + rem % 3 - 1
                rem //= 3
                if probe[a] < 0 or probe[a] >= per:
                    inside = False
            if not inside:
                continue
            t = head[flat(probe)]
            while t >= 0 and ok:
                d2 = 0.0
                for a in range(dim):
                    d2 += (pts[q, a] - accepted[t, a]) ** 2
                if d2 < min_sep * min_sep:
                    ok = False
                t = nxt[t]
            if not ok:
                break
        if ok:
            accepted[n_ok] = pts[q]
            f = flat(coords)
            nxt[n_ok] = head[f]
            head[f] = n_ok
            n_ok += 1
    return n_ok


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
