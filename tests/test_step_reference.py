"""The compiled step pipeline against a plain-Python reference, and reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock import rng
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.geometry.rngkernel import hash_uniform
from skyflock.sim import controllers, loop, run
from skyflock.sim.collisions import collision_candidates
from skyflock.sim.comms import new_link_state
from skyflock.sim.energy import BATTERY, CRASH
from skyflock.sim.faults import P_MAX, P_START
from skyflock.sim.init import arena_array, initial_state, mission_array
from skyflock.sim.loop import STATUS_SIZE
from skyflock.sim.state import ACC_COLL_EVENTS, ACC_COLL_STEPS, ACC_SIZE
from skyflock.sim.step import build_model
from skyflock.testing import call
from test_mac import heard_reference, schedule_reference


def braking(r, a, p):
    if r <= 0:
        return 0.0
    return r * p if r < a / p**2 else np.sqrt(2 * a * r - a * a / p**2)


def vasarhelyi_reference(x, v, nb_x, nb_v, c, arena_shape, arena_size):
    """Vásárhelyi et al. 2018 desired velocity, written from the equations (no mission)."""
    out = c.v_flock * v / np.linalg.norm(v) if np.linalg.norm(v) > 0 else np.zeros_like(v)
    for xj, vj in zip(nb_x, nb_v, strict=True):
        r = np.linalg.norm(x - xj)
        if 0 < r < c.r0_rep:
            out = out + min(c.p_rep * (c.r0_rep - r), c.v_rep_max) * (x - xj) / r
        dv = np.linalg.norm(v - vj)
        allowed = max(c.v_frict, braking(r - c.r0_frict, c.a_frict, c.p_frict))
        if dv > allowed:
            out = out + c.c_frict * (dv - allowed) * (vj - v) / dv
    walls = []
    if arena_shape == "square":
        for axis in range(2):
            for side in (-1, 1):
                shill = np.zeros_like(x)
                shill[axis] = -side * c.v_shill
                walls.append((arena_size / 2 - side * x[axis], shill))
    for dist, shill in walls:
        dv = np.linalg.norm(v - shill)
        allowed = braking(dist - c.r0_shill, c.a_shill, c.p_shill)
        if dv > allowed:
            out = out + (dv - allowed) * (shill - v) / dv
    speed = np.linalg.norm(out)
    return out * c.v_max / speed if speed > c.v_max else out


def image(d, period):
    """Minimum-image version of difference vectors d (..., D): x and y wrap in a box."""
    d = np.array(d, dtype=float)
    if period > 0:
        d[..., :2] -= period * np.floor(d[..., :2] / period + 0.5)
    return d


def wind_reference(sc, model, x, t):
    """Wind (D,) in m/s at x (D,) m and t s, from the equations of docs/model.md section 8:
    W(h) = W_ref (h / h_ref)^alpha along e_w, plus the frozen gust field G(x . e_w - U t)
    interpolated linearly (its grid from the model: the field itself has its own tests)."""
    w, dim = sc.weather, len(x)
    e_w = np.array([np.cos(w.wind_direction), np.sin(w.wind_direction)])
    across = np.array([-e_w[1], e_w[0]])
    height = w.altitude + (x[2] if dim == 3 else 0.0)
    out = np.zeros(dim)
    out[:2] = w.wind_speed * (max(height, 0.1) / w.reference_height) ** w.shear_exponent * e_w
    g = model.wind.gusts
    if len(g):
        advection = w.wind_speed * (max(w.altitude, 0.1) / w.reference_height) ** w.shear_exponent
        grid = model.wind.gust_s0 + model.wind.gust_ds * np.arange(len(g))
        s = x[:2] @ e_w - advection * t
        u, v, up = (np.interp(s, grid, g[:, c]) for c in range(3))
        out[:2] += u * e_w + v * across
        if dim == 3:
            out[2] += up
    return out


def rotor_power_reference(v, speed):
    """Zeng, Xu and Zhang 2019, Eq. 12: P(V) in W at airspeed V (m/s)."""
    parasite = 0.5 * v.fuselage_drag_ratio * v.air_density * v.rotor_solidity * v.rotor_area
    return (v.profile_power * (1 + 3 * speed**2 / v.tip_speed**2)
            + v.induced_power * np.sqrt(np.sqrt(1 + speed**4 / (4 * v.hover_induced_velocity**4))
                                        - speed**2 / (2 * v.hover_induced_velocity**2))
            + parasite * speed**3)  # fmt: skip


def clamp(vec, limit):
    norm = np.linalg.norm(vec)
    return vec * (limit / norm) if norm > limit else vec


class EstimatorReference:
    """Each drone's fault estimate (docs/model.md section 7), written from the formulas:
    batch least squares over the last W samples, solved from the window itself, or
    recursive least squares with forgetting, one scalar update per axis."""

    def __init__(self, f, n, dim, dt):
        self.f, self.dim = f, dim
        self.window = round(f.window / dt)
        self.samples = [[] for _ in range(n)]  # batch: (u, y) of each step
        self.theta = np.tile(np.r_[np.zeros(dim), 1.0], (n, 1))
        self.cov = np.tile(P_START * np.eye(dim + 1), (n, 1, 1))
        self.moments = np.zeros((n, 3))  # rls: weighted count, sum u, sum u^2
        self.est = np.full((n, dim + 1), np.nan)
        self.ok = np.zeros(n, bool)

    def update(self, i, u, y):
        if self.f.estimator == "batch":
            self._batch(i, u, y)
        else:
            self._rls(i, u, y)

    def _batch(self, i, u, y):
        self.samples[i] = (self.samples[i] + [(u, y)])[-self.window :]
        if len(self.samples[i]) < 2:
            self.ok[i] = False
            return
        us = np.array([a for a, _ in self.samples[i]])
        ys = np.array([b for _, b in self.samples[i]])
        du, dy = us - us.mean(axis=0), ys - ys.mean(axis=0)
        spread = (du * du).sum()
        self.ok[i] = spread / us.size >= self.f.min_excitation  # pooled variance of u
        if not self.ok[i]:
            self.est[i] = np.nan
            return
        beta = (du * dy).sum() / spread
        self.est[i] = np.r_[ys.mean(axis=0) - beta * us.mean(axis=0), beta]

    def _rls(self, i, u, y):
        dim, lam = self.dim, self.f.forgetting ** (1 / self.dim)
        theta, cov, mom = self.theta[i], self.cov[i], self.moments[i]
        for a in range(dim):
            phi = np.zeros(dim + 1)
            phi[a], phi[dim] = 1.0, u[a]
            gain = cov @ phi / (lam + phi @ cov @ phi)
            theta += gain * (y[a] - phi @ theta)
            cov[:] = (cov - np.outer(gain, phi @ cov)) / lam
            if np.trace(cov) > P_MAX:
                cov *= P_MAX / np.trace(cov)
            mom[:] = lam * mom + [1.0, u[a], u[a] ** 2]
        excitation = mom[2] / mom[0] - (mom[1] / mom[0]) ** 2
        self.ok[i] = excitation >= self.f.min_excitation and mom[0] > 2 * dim
        self.est[i] = theta if self.ok[i] else np.nan


def reference_run(sc, n_steps, noise, gps):
    """Plain-Python run of the agent model (DESIGN section 2), full history kept.

    Every stage of the step: GPS errors, delayed broadcasts, links (disk, lossy, sinr under
    each MAC) and the neighbour table, the controller, the vehicle with integral action,
    actuator faults and their estimation and compensation, wind with shear and gusts, outer
    noise, positions in a box, battery drain with landing, and collisions (crash mode).
    Numbers of the model are read from the scenario, not from the compiled parameters.
    """
    L = sc.arena.period
    model = build_model(sc)
    st = initial_state(sc, model)
    dt, veh, f = sc.run.dt, sc.vehicle, sc.faults
    r_steps = round(sc.sensing.refresh_period / dt)
    d_steps = round(sc.comms.delay / dt)
    classic = sc.run.mode == "classic"
    tau = dt if classic else veh.tau
    a_max, v_max = (np.inf, np.inf) if classic else (veh.a_max, veh.v_max)
    k_i = 0.0 if classic else veh.integral_gain
    h, lam, k_s = sc.sensing.refresh_period, sc.sensing.gps_damping, sc.sensing.gps_spring
    gain = np.sqrt(2 * lam * sc.gps_noise * h)
    outer = np.sqrt(2 * sc.outer_noise * dt)
    pos, vel, cmd = st.pos.copy(), st.vel.copy(), st.command.copy()
    n, dim = pos.shape
    own_e, own_r, sent_e, sent_r = (a.copy() for a in (st.own_err, st.own_rate, st.sent_err,
                                                         st.sent_rate))  # fmt: skip
    first_message = (pos + sent_e, vel + sent_r)
    spec = controllers.for_scenario(sc)
    params = controllers.agent_params(sc)
    key = rng.stream_key(sc.run.seed, spec.name) % 2**52  # the controller's stream
    links = model.links
    sent = {}
    held = [{} for _ in pos]  # per receiver: sender -> refresh at which it was last heard
    table = sc.comms.link != "disk" and links.medium.hold > 0
    active = np.ones(n, bool)
    integ, wind, fault_u = np.zeros((n, dim)), np.zeros((n, dim)), np.zeros((n, dim))
    battery = np.full(n, veh.battery_energy if veh.power_model != "none" else np.inf)
    off_time, off_cause = np.full(n, np.nan), np.zeros(n, np.int64)
    faulty = np.isin(np.arange(n), f.agents)
    alpha = np.array(f.additive) if f.additive else np.zeros(dim)
    estimator = EstimatorReference(f, n, dim, dt) if f.estimator != "none" else None
    coll_steps = coll_events = compensated = 0
    used = 0

    def leave(i, t, cause):
        active[i] = False
        off_time[i], off_cause[i] = t, cause

    for k in range(n_steps):
        t = k * dt
        refresh = k % r_steps == 0
        if refresh:
            for e, r, xi in ((own_e, own_r, gps[used, 0]), (sent_e, sent_r, gps[used, 1])):
                r += -lam * h * r - k_s * h * e + gain * xi
                e += h * r
            used += 1
        sent[k] = (pos + sent_e, vel + sent_r)
        if refresh:
            q = k // r_steps
            src_x, src_v = sent.get(k - d_steps, first_message)
            slots = schedule_reference(model, pos, active, q) if sc.comms.link == "sinr" else None
            for i in np.flatnonzero(active):
                heard = []
                for j in np.flatnonzero(active):
                    r = np.linalg.norm(image(pos[i] - pos[j], L))
                    if j == i or r > sc.comms.range:
                        continue
                    weather = sc.weather.link_loss
                    if weather > 0 and hash_uniform(links.extra_key, q, i, j) < weather:
                        continue
                    if sc.comms.link == "lossy":
                        drop = min(sc.comms.loss_probability * (r / sc.comms.loss_range) ** 2, 1)
                        if hash_uniform(links.link_key, q, i, j) < drop:
                            continue
                    if sc.comms.link == "sinr" and not heard_reference(model, pos, slots, q, i, j):
                        continue
                    heard.append(j)
                own = pos[i] + own_e[i]
                if table:  # the last message of each sender, until held longer than max_age
                    for j in [j for j, at in held[i].items()
                              if q - at > links.medium.hold or not active[j]]:  # fmt: skip
                        del held[i][j]
                    held[i].update(dict.fromkeys(heard, q))
                    msgs = [sent.get(at * r_steps - d_steps, first_message)
                            for at in held[i].values()]  # fmt: skip
                    ids = list(held[i])
                    nb_x = np.array([x[j] for (x, _), j in zip(msgs, ids, strict=True)])
                    nb_v = np.array([v[j] for (_, v), j in zip(msgs, ids, strict=True)])
                    nb_x = nb_x.reshape(-1, dim)
                    nb_v = nb_v.reshape(-1, dim)
                else:
                    nb_x, nb_v = src_x[heard], src_v[heard]
                nb_x = own + image(nb_x - own, L)  # the images nearest the agent
                own_v = vel[i] + own_r[i]
                if sc.controller.name == "vasarhelyi":  # the controller in plain Python too
                    cmd[i] = vasarhelyi_reference(own, own_v, nb_x, nb_v, sc.controller,
                                                  sc.arena.shape, sc.arena.size)  # fmt: skip
                    continue
                ages = (np.array([d_steps + (q - at) * r_steps for at in held[i].values()])
                        if table else np.full(len(nb_x), d_steps)) * dt  # fmt: skip
                mission = mission_array(sc) if st.informed[i] else np.zeros(9)
                out = call(spec.kernel, own, own_v, nb_x, nb_v, params[i], arena_array(sc),
                           mission, ages, [q, i, key])  # fmt: skip
                cmd[i] = own_v + tau * out if spec.output == "acceleration" else out
        new_v = vel.copy()
        for i in np.flatnonzero(active):
            err = cmd[i] - vel[i] - own_r[i]
            acc = clamp(err / tau + integ[i], a_max)  # the integral of the previous steps
            integ[i] = clamp(integ[i] + k_i * err * dt, a_max)
            new_v[i] = clamp(vel[i] + acc * dt, v_max)
            if f.active:  # compensation with the last estimate, then the actuator fault
                acc = (new_v[i] - vel[i]) / dt
                if f.compensate and estimator.ok[i] and estimator.est[i, dim] > 0.1:
                    acc = (acc - estimator.est[i, :dim]) / estimator.est[i, dim]
                    compensated += 1
                fault_u[i] = acc
                if t >= f.start and faulty[i]:
                    acc = alpha + f.multiplicative * acc
                new_v[i] = vel[i] + acc * dt
            if sc.weather.wind_speed > 0 or sc.weather.turbulence != "none":
                wind[i] = wind_reference(sc, model, pos[i], t)
                new_v[i] += veh.drag * wind[i] * dt
            new_v[i] += outer * noise[k, i]
            if estimator is not None:
                estimator.update(i, fault_u[i].copy(), (new_v[i] - vel[i]) / dt)
        prev = pos.copy()
        pos[active] += vel[active] * dt
        if L > 0:
            pos[:, :2] = image(pos[:, :2], L)
        for i in np.flatnonzero(active):
            if veh.power_model != "none":  # the airspeed flown during the step
                power = rotor_power_reference(veh, np.linalg.norm(vel[i] - wind[i]))
                battery[i] -= power * dt / veh.efficiency
                if battery[i] <= veh.battery_reserve:
                    leave(i, (k + 1) * dt, BATTERY)
                    new_v[i] = 0.0
        vel = new_v
        hit = set()
        for i in range(n):
            for j in range(i + 1, n):
                if not (active[i] and active[j]):
                    continue
                if np.linalg.norm(image(pos[i] - pos[j], L)) < veh.collision_distance:
                    coll_steps += 1
                    coll_events += (np.linalg.norm(image(prev[i] - prev[j], L))
                                    >= veh.collision_distance)  # fmt: skip
                    hit |= {i, j}
        if veh.collisions == "crash":  # every drone in contact, after all pairs were tested
            for c in sorted(hit):
                leave(c, (k + 1) * dt, CRASH)
                vel[c] = 0.0
    est = estimator.est if estimator is not None else np.full((n, dim + 1), np.nan)
    return {"pos": pos, "vel": vel, "command": cmd, "collision_steps": coll_steps,
            "collision_events": coll_events, "active": active, "battery": battery,
            "off_time": off_time, "off_cause": off_cause, "integ": integ, "est": est,
            "compensated": compensated}  # fmt: skip


def compiled_run(sc, n_steps, noise, gps):
    model = build_model(sc)
    st = initial_state(sc, model)
    params = controllers.agent_params(sc)
    acc = np.zeros(ACC_SIZE, np.int64)
    ii, jj = collision_candidates(model.collisions, st)
    entry = controllers.for_scenario(sc).advance
    # lossy links: a table of N - 1 entries, never full
    link_state = new_link_state(model.links, len(st.pos))
    status = np.zeros(STATUS_SIZE, np.int64)
    entry(model, st, link_state, 0, n_steps, params, arena_array(sc), mission_array(sc), noise,
          gps, ii, jj, acc, status, False, False, None)  # fmt: skip
    names = ("pos", "vel", "command", "active", "battery", "off_time", "off_cause", "integ", "est")
    out = {name: getattr(st, name) for name in names}
    return out | {"collision_steps": acc[ACC_COLL_STEPS],
                  "collision_events": acc[ACC_COLL_EVENTS]}  # fmt: skip


FAULTS = ["faults.agents=[1, 4]", "faults.additive=[0.8, -0.5]", "faults.multiplicative=0.6",
          "faults.start=0.2", "faults.min_excitation=0.001", "noise.outer=0.001"]  # fmt: skip
CRASH_CASE = ["swarm.min_separation=1", "swarm.extent=12", "comms.delay=0.02",
              "controller.p_rep=0", 'vehicle.collisions="crash"']  # fmt: skip
BATTERY_CASE = ['vehicle.power_model="rotary_wing"', "vehicle.battery_energy=100",
                "vehicle.battery_reserve=30", "vehicle.efficiency=0.9"]  # fmt: skip
WIND = ["weather.wind_speed=7", "weather.wind_direction=0.6", "weather.shear_exponent=0.2",
        'weather.turbulence="dryden"', "weather.turbulence_scale=2", "weather.altitude=15",
        "vehicle.drag=0.5"]  # fmt: skip

CASES = {
    "delay_longer_than_refresh": ["comms.delay=0.12", "sensing.refresh_period=0.05"],
    "no_delay": ["comms.delay=0", "sensing.refresh_period=0.03"],
    "delay_not_multiple_of_refresh": ["comms.delay=0.07", "sensing.refresh_period=0.03"],
    "lossy_links": ["comms.delay=0.05", 'comms.link="lossy"', "comms.loss_range=30"],
    "lossy_fresh_only": ["comms.delay=0.05", 'comms.link="lossy"', "comms.loss_range=30",
                         "comms.max_age=0"],
    "lossy_held": ['comms.link="lossy"', "comms.loss_range=30", "comms.delay=0.07",
                   "sensing.refresh_period=0.03", "comms.max_age=0.1"],
    "weather_link_loss": ["weather.link_loss=0.3", "comms.delay=0.05", "comms.max_age=0.1"],
    "sinr_tdma": ['comms.link="sinr"', "comms.slots=3", "comms.delay=0.05",
                  "sensing.refresh_period=0.03", "comms.max_age=0.1"],
    "sinr_csma": ['comms.link="sinr"', 'comms.mac="csma"', "comms.slots=3", "comms.delay=0.05",
                  "sensing.refresh_period=0.03", "comms.max_age=0.1"],
    "sinr_aloha": ['comms.link="sinr"', 'comms.mac="aloha"', "comms.tx_probability=0.8",
                   "comms.delay=0.05", "sensing.refresh_period=0.03", "comms.max_age=0.1"],
    "close_quarters": ["swarm.min_separation=1", "swarm.extent=12", "comms.delay=0.02",
                       "controller.p_rep=0"],
    "periodic_box": ['arena.shape="periodic"', "arena.size=60", "comms.range=25",
                     "swarm.speed=6", "controller.r0_frict=20", "comms.delay=0.05",
                     "vehicle.collision_distance=4"],
    "wind_gusts_integral": [*WIND, "vehicle.integral_gain=0.8", "comms.delay=0.05"],
    "wind_3d": [*WIND, "run.dims=3", 'arena.shape="none"', "comms.delay=0.05"],
    "faults_injected": FAULTS,
    "faults_rls_compensated": [*FAULTS, 'faults.estimator="rls"', "faults.compensate=true",
                               "faults.forgetting=0.99"],
    "faults_batch_compensated": [*FAULTS, 'faults.estimator="batch"', "faults.window=0.2",
                                 "faults.compensate=true"],
    "battery_landing": [*BATTERY_CASE, "vehicle.battery_reserve=10", "weather.wind_speed=8",
                        "swarm.speed=4"],
    "crash": CRASH_CASE,
    "crash_battery_sinr": [*CRASH_CASE, *BATTERY_CASE, 'comms.link="sinr"', "comms.max_age=0.1",
                           "sensing.refresh_period=0.03"],
}  # fmt: skip


def controller_case(name: str) -> list[str]:
    """A whole controller section: the tiny preset's Vasarhelyi keys do not carry over."""
    return [f'controller={{name = "{name}"}}', 'mission.kind="target"',
            "mission.target=[30.0, 10.0]", "comms.delay=0.05", 'comms.link="lossy"',
            "comms.loss_range=30", "comms.max_age=0.1"]  # fmt: skip


CASES |= {f"controller_{name}": controller_case(name) for name in sorted(controllers.REGISTRY)
          if name != "vasarhelyi"}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_steps_match_python_reference(case):
    sc = load_scenario("tiny", ["swarm.count=7", "arena.size=100", "swarm.extent=60",
                                "sensing.gps_noise=0.05", *CASES[case]])  # fmt: skip
    n_steps, dim = 61, sc.run.dims
    r_steps = round(sc.sensing.refresh_period / sc.run.dt)
    rng_ = np.random.default_rng(11)
    noise = rng_.standard_normal((n_steps, 7, dim))
    gps = rng_.standard_normal((run.refreshes_in(0, n_steps, r_steps), 2, 7, dim))
    ref = reference_run(sc, n_steps, noise, gps)
    got = compiled_run(sc, n_steps, noise, gps)
    for name in ("pos", "vel", "command", "battery", "off_time", "integ", "est"):
        np.testing.assert_allclose(got[name], ref[name], rtol=1e-10, atol=1e-10, err_msg=name)
    for name in ("collision_steps", "collision_events", "active", "off_cause"):
        np.testing.assert_array_equal(got[name], ref[name], err_msg=name)
    # each case exercises what it is named after
    coverage = {
        "close_quarters": ref["collision_steps"] > 0,
        "crash": (ref["off_cause"] == CRASH).sum() >= 2,
        "battery_landing": 0 < (ref["off_cause"] == BATTERY).sum() < 7,
        "crash_battery_sinr": {CRASH, BATTERY} <= set(ref["off_cause"]),
        "faults_rls_compensated": ref["compensated"] > 0 and np.isfinite(ref["est"]).any(),
        "faults_batch_compensated": ref["compensated"] > 0 and np.isfinite(ref["est"]).any(),
        "wind_gusts_integral": np.abs(ref["integ"]).max() > 0.1,
    }
    assert coverage.get(case, True), case
    if case == "periodic_box":  # someone crossed the seam (a jump of about L = 60 m)
        start = initial_state(sc, build_model(sc)).pos
        assert np.abs(ref["pos"]).max() < 30.0
        assert np.abs(ref["pos"] - start).max() > 50.0


def test_same_seed_is_bit_identical_and_seed_matters():
    a = simulate("tiny", ["run.seed=4"], metrics=False)
    b = simulate("tiny", ["run.seed=4"], metrics=False)
    c = simulate("tiny", ["run.seed=5"], metrics=False)
    assert np.array_equal(a.pos.values, b.pos.values)
    assert np.array_equal(a.vel.values, b.vel.values)
    assert not np.array_equal(a.pos.values, c.pos.values)


def test_chunking_does_not_change_the_numbers(monkeypatch):
    sc = load_scenario("tiny", ["run.duration=5"])
    a = simulate(sc, metrics=False)
    monkeypatch.setattr(run, "NOISE_BUDGET", 7 * 24)  # chunks of 7 steps
    b = simulate(sc, metrics=False)
    assert np.array_equal(a.pos.values, b.pos.values)


def test_thread_count_does_not_change_the_numbers():
    """Above PARALLEL_MIN_AGENTS the refresh runs on threads: same numbers as serial."""
    sc = load_scenario("default", ["swarm.count=2500", "arena.size=2300", "swarm.extent=1000",
                                   "run.duration=2", 'comms.link="lossy"'])  # fmt: skip
    assert sc.swarm.count >= loop.PARALLEL_MIN_AGENTS
    a = simulate(sc, metrics=False, threads=1)
    for threads in (2, 3):  # both cores of a small machine, and blocks that do not split evenly
        b = simulate(sc, metrics=False, threads=threads)
        assert np.array_equal(a.pos.values, b.pos.values)
        assert np.array_equal(a.vel.values, b.vel.values)
        assert np.array_equal(a.neighbors_heard.values[1:], b.neighbors_heard.values[1:])


def test_a_dense_swarm_threads_its_refresh_by_work(monkeypatch):
    """1000 drones in the default arena (~130 neighbours each): below PARALLEL_MIN_AGENTS,
    but the pairs in range thread every refresh after the first; same numbers as serial."""
    sc = load_scenario("default", ["swarm.count=1000", "swarm.extent=460", "run.duration=1"])
    assert sc.swarm.count < loop.PARALLEL_MIN_AGENTS
    threaded = []
    close = loop.Loop.close
    monkeypatch.setattr(loop.Loop, "close", lambda self: (threaded.append(
        self.threaded_refreshes), close(self))[1])  # fmt: skip
    a = simulate(sc, metrics=False, threads=1)
    b = simulate(sc, metrics=False, threads=2)
    assert threaded == [0, 4]  # refreshes at steps 0, 20, .., 80: the first one serial
    assert np.array_equal(a.pos.values, b.pos.values)
    assert np.array_equal(a.vel.values, b.vel.values)
    assert np.array_equal(a.neighbors_heard.values[1:], b.neighbors_heard.values[1:])
    sparse = load_scenario("default", ["swarm.count=1000", "arena.size=4600",
                                       "swarm.extent=4000", "run.duration=1"])  # fmt: skip
    simulate(sparse, metrics=False, threads=2)
    assert threaded[-1] == 0  # ~2 neighbours each: never worth a thread hand-off


def test_interrupted_run_keeps_what_was_recorded(monkeypatch):
    """Ctrl-C (KeyboardInterrupt) with keep_partial: the records so far, marked incomplete."""
    calls = {"n": 0}

    def progress(k, total):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt

    sc = load_scenario("tiny")
    traj = simulate(sc, progress=progress, keep_partial=True)
    assert traj.attrs["complete"] == 0
    assert traj.sizes["time"] == 6  # t = 0 and the five records before the interrupt
    full = simulate(sc)
    assert full.attrs["complete"] == 1
    np.testing.assert_array_equal(traj.pos.values, full.pos.values[:6])
    calls["n"] = 0
    with pytest.raises(KeyboardInterrupt):
        simulate(sc, progress=progress)


def test_chunk_plan_covers_the_run_and_respects_boundaries():
    for total, every, cap, boundary in [(600, 100, 16, 20), (61, 7, 5, 3), (10, 10, 100, 10)]:
        plan = run.chunk_plan(total, every, cap, boundary)
        starts = [k for k, _ in plan]
        assert sum(n for _, n in plan) == total and starts[0] == 0
        assert all(a + n == b for (a, n), b in zip(plan, [*starts[1:], total], strict=True))
        assert all(n <= cap for _, n in plan)
        assert set(range(0, total, boundary)) <= set(starts)
        assert set(range(0, total, every)) <= set(starts)
