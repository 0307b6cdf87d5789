"""Config -> model parameters + initial state (placement, velocities, GPS errors)."""

from __future__ import annotations

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel
from skyflock.sim import controllers
from skyflock.sim.comms import FADINGS, LINKS, link_budget, medium_params
from skyflock.sim.controllers.base import (
    ARENA_SHAPES,
    MISSION_KINDS,
    MISSION_SIZE,
    OBSTACLE_KINDS,
)
from skyflock.sim.faults import ESTIMATORS, P_START
from skyflock.sim.sensing import initial_errors
from skyflock.sim.state import Model, State, history_slots
from skyflock.sim.wind import gust_field, mean_wind_speed


def build_model(sc: Scenario) -> Model:
    """The frozen :class:`Model` of a scenario."""
    dt = sc.run.dt
    spec = controllers.for_scenario(sc)
    classic = sc.run.mode == "classic"  # tau = dt: v' = v_d in one step; no limits
    v = sc.vehicle
    gusts, s0, ds = gust_field(sc)
    budget = link_budget(sc)
    return Model(
        dt=dt,
        tau=dt if classic else sc.vehicle.tau,
        a_max=np.inf if classic else sc.vehicle.a_max,
        v_max=np.inf if classic else sc.vehicle.v_max,
        refresh_steps=round(sc.sensing.refresh_period / dt),
        delay_steps=round(sc.comms.delay / dt),
        comm_range=sc.comms.range,
        link=LINKS[sc.comms.link],
        loss_p=sc.comms.loss_probability,
        loss_range=sc.comms.loss_range,
        link_key=rng.stream_key(sc.run.seed, "links"),
        search_range=(
            max(sc.comms.range, budget["interference_range"])
            if sc.comms.link == "sinr"
            else sc.comms.range
        ),
        tx_w=budget["tx_w"],
        noise_w=budget["noise_w"],
        threshold=budget["threshold"],
        gain_1m=budget["gain_1m"],
        exponent=budget["exponent"],
        interference_range=budget["interference_range"],
        fading=FADINGS[sc.comms.fading],
        rician_k=sc.comms.rician_k,
        tx_probability=sc.comms.tx_probability,
        tx_key=rng.stream_key(sc.run.seed, "transmit"),
        fade_key=rng.stream_key(sc.run.seed, "fading"),
        fade_key2=rng.stream_key(sc.run.seed, "fading2"),
        medium=medium_params(sc),
        extra_loss=sc.weather.link_loss,
        extra_key=rng.stream_key(sc.run.seed, "weather_links"),
        gps_h=sc.sensing.refresh_period,
        gps_damping=sc.sensing.gps_damping,
        gps_spring=sc.sensing.gps_spring,
        gps_gain=float(
            np.sqrt(2 * sc.sensing.gps_damping * sc.gps_noise * sc.sensing.refresh_period)
        ),
        outer_gain=float(np.sqrt(2 * sc.outer_noise * dt)),
        collision_distance=sc.vehicle.collision_distance,
        skin=2.0 * sc.vehicle.collision_distance,
        accel_output=spec.output == "acceleration",
        controller_key=rng.stream_key(sc.run.seed, spec.name) % 2**52,
        period=sc.arena.period,
        crash=sc.vehicle.collisions == "crash",
        power_on=v.power_model == "rotary_wing",
        p_profile=v.profile_power,
        p_induced=v.induced_power,
        tip_speed=v.tip_speed,
        v_hover=v.hover_induced_velocity,
        parasite=0.5 * v.fuselage_drag_ratio * v.air_density * v.rotor_solidity * v.rotor_area,
        efficiency=v.efficiency,
        reserve=v.battery_reserve,
        k_i=0.0 if classic else v.integral_gain,
        drag=v.drag,
        wind_on=sc.weather.wind_speed > 0 or gusts.shape[0] > 0,
        wind_speed=sc.weather.wind_speed,
        wind_ux=float(np.cos(sc.weather.wind_direction)),
        wind_uy=float(np.sin(sc.weather.wind_direction)),
        wind_ref_height=sc.weather.reference_height,
        shear=sc.weather.shear_exponent,
        altitude=sc.weather.altitude,
        advection=mean_wind_speed(sc, sc.weather.altitude),
        gusts=gusts,
        gust_s0=s0,
        gust_ds=ds,
        faults_on=sc.faults.active,
        fault_start=sc.faults.start,
        estimator=ESTIMATORS[sc.faults.estimator],
        compensate=sc.faults.compensate,
        forgetting=sc.faults.forgetting,
        min_excitation=sc.faults.min_excitation,
    )


def arena_array(sc: Scenario) -> np.ndarray:
    """Arena and obstacles in the controller protocol's layout (see controllers.base)."""
    obstacles = sc.arena.obstacles
    out = [ARENA_SHAPES[sc.arena.shape], sc.arena.size, float(len(obstacles))]
    for ob in obstacles:
        centre = (*ob.centre, 0.0, 0.0, 0.0)[:3]
        out += [OBSTACLE_KINDS[ob.shape], *centre, ob.radius]
    return np.array(out, dtype=np.float64)


def fault_arrays(sc: Scenario, n: int, dim: int) -> dict[str, np.ndarray]:
    """The State arrays of fault injection and estimation (empty windows when unused)."""
    f = sc.faults
    faulty = np.zeros(n, dtype=np.bool_)
    faulty[list(f.agents)] = True
    alpha = np.zeros((n, dim))
    alpha[faulty] = f.additive or np.zeros(dim)
    window = round(f.window / sc.run.dt) if f.estimator == "batch" else 0
    rls = f.estimator == "rls"
    theta = np.zeros((n, dim + 1))
    theta[:, dim] = 1.0
    return {
        "faulty": faulty,
        "fault_alpha": alpha,
        "fault_beta": np.where(faulty, f.multiplicative, 1.0),
        "fault_u": np.zeros((n, dim)),
        "est": np.full((n, dim + 1), np.nan),
        "est_ok": np.zeros(n, dtype=np.bool_),
        "ring_u": np.zeros((window, n, dim)),
        "ring_y": np.zeros((window, n, dim)),
        "sums": np.zeros((n, 2 * dim + 3)),
        "theta": theta,
        "cov": np.tile(P_START * np.eye(dim + 1), (n if rls else 0, 1, 1)),
        "ew": np.zeros((n, 3)),
    }


def informed_flags(sc: Scenario) -> np.ndarray:
    """(N,) bool: which drones know the mission's target (all unless known_by = informed)."""
    m, n = sc.mission, sc.swarm.count
    if m.known_by == "all":
        return np.ones(n, dtype=np.bool_)
    flags = np.zeros(n, dtype=np.bool_)
    flags[rng.pick_agents(sc.run.seed, n, m.informed_fraction, m.informed_count,
                          m.informed_selection)] = True  # fmt: skip
    return flags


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


def initial_state(sc: Scenario, m: Model) -> State:
    """The state at t = 0. Messages 'sent' before t = 0 carry the initial state."""
    pos = placement(sc)
    inside = obstacle_clearance(sc, pos) <= 0
    if inside.any():
        k = int(np.argmax(inside.any(axis=0)))
        raise ConfigError(
            f"arena.obstacles[{k}]",
            sc.arena.obstacles[k].model_dump(),
            "an obstacle clear of the initial placement (a drone starts inside it)",
        )
    vel = initial_velocities(sc)
    n, dim = pos.shape
    gen = rng.stream(sc.run.seed, "gps")
    s = sc.sensing
    args = (s.refresh_period, s.gps_damping, s.gps_spring, sc.gps_noise)
    own_err, own_rate = initial_errors(gen, (n, dim), *args)
    sent_err, sent_rate = initial_errors(gen, (n, dim), *args)
    slots = history_slots(m.delay_steps, m.refresh_steps, m.medium.hold)
    full_battery = sc.vehicle.battery_energy if m.power_on else np.inf
    return State(
        pos=pos,
        vel=vel,
        active=np.ones(n, dtype=np.bool_),
        informed=informed_flags(sc),
        battery=np.full(n, full_battery),
        off_time=np.full(n, np.nan),
        off_cause=np.zeros(n, dtype=np.int64),
        integ=np.zeros((n, dim)),
        wind=np.zeros((n, dim)),
        **fault_arrays(sc, n, dim),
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
