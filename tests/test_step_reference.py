"""The compiled step pipeline against a plain-Python reference, and reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.geometry.rngkernel import hash_uniform
from skyflock.sim import controllers, run
from skyflock.sim.init import arena_array, build_model, initial_state, mission_array
from skyflock.sim.state import ACC_COLL_EVENTS, ACC_COLL_STEPS, ACC_SIZE
from skyflock.sim.step import collision_candidates, stage_flags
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


def reference_run(sc, n_steps, noise, gps):
    """Plain-Python run of the agent model (DESIGN section 2), full history kept."""
    L = sc.arena.period
    m = build_model(sc)
    st = initial_state(sc, m)
    pos, vel, cmd = st.pos.copy(), st.vel.copy(), st.command.copy()
    own_e, own_r, sent_e, sent_r = (a.copy() for a in (st.own_err, st.own_rate, st.sent_err,
                                                         st.sent_rate))  # fmt: skip
    first_message = (pos + sent_e, vel + sent_r)
    spec = controllers.for_scenario(sc)
    params = controllers.agent_params(sc)
    sent = {}
    held = [{} for _ in pos]  # per receiver: sender -> refresh at which it was last heard
    table = sc.comms.link != "disk" and m.medium.hold > 0
    h, lam, k_s, gain = m.gps_h, m.gps_damping, m.gps_spring, m.gps_gain
    coll_steps = coll_events = 0
    used = 0
    for k in range(n_steps):
        refresh = k % m.refresh_steps == 0
        if refresh:
            for e, r, xi in ((own_e, own_r, gps[used, 0]), (sent_e, sent_r, gps[used, 1])):
                r += -lam * h * r - k_s * h * e + gain * xi
                e += h * r
            used += 1
        sent[k] = (pos + sent_e, vel + sent_r)
        if refresh:
            q = k // m.refresh_steps
            src_x, src_v = sent.get(k - m.delay_steps, first_message)
            active = np.ones(len(pos), bool)
            slots = schedule_reference(m, pos, active, q) if sc.comms.link == "sinr" else None
            for i in range(len(pos)):
                heard = []
                for j in range(len(pos)):
                    r = np.linalg.norm(image(pos[i] - pos[j], L))
                    if j == i or r > m.comm_range:
                        continue
                    if sc.comms.link == "lossy":
                        drop = min(m.loss_p * (r / m.loss_range) ** 2, 1.0)
                        if hash_uniform(m.link_key, q, i, j) < drop:
                            continue
                    if sc.comms.link == "sinr" and not heard_reference(m, pos, slots, q, i, j):
                        continue
                    heard.append(j)
                own = pos[i] + own_e[i]
                if table:  # the last message of each sender, until held longer than max_age
                    for j in [j for j, at in held[i].items() if q - at > m.medium.hold]:
                        del held[i][j]
                    held[i].update(dict.fromkeys(heard, q))
                    msgs = [sent.get(at * m.refresh_steps - m.delay_steps, first_message)
                            for at in held[i].values()]  # fmt: skip
                    ids = list(held[i])
                    nb_x = np.array([x[j] for (x, _), j in zip(msgs, ids, strict=True)])
                    nb_v = np.array([v[j] for (_, v), j in zip(msgs, ids, strict=True)])
                    nb_x = nb_x.reshape(-1, pos.shape[1])
                    nb_v = nb_v.reshape(-1, pos.shape[1])
                else:
                    nb_x, nb_v = src_x[heard], src_v[heard]
                nb_x = own + image(nb_x - own, L)  # the images nearest the agent
                own_v = vel[i] + own_r[i]
                if sc.controller.name == "vasarhelyi":  # the controller in plain Python too
                    cmd[i] = vasarhelyi_reference(own, own_v, nb_x, nb_v, sc.controller,
                                                  sc.arena.shape, sc.arena.size)  # fmt: skip
                    continue
                ages = (np.array([m.delay_steps + (q - at) * m.refresh_steps
                                  for at in held[i].values()]) if table
                        else np.full(len(nb_x), m.delay_steps)) * m.dt  # fmt: skip
                mission = mission_array(sc) if st.informed[i] else np.zeros(9)
                out = call(spec.kernel, own, own_v, nb_x, nb_v, params[i], arena_array(sc),
                           mission, ages, [q, i, m.controller_key])  # fmt: skip
                cmd[i] = own_v + m.tau * out if spec.output == "acceleration" else out
        new_v = vel.copy()
        for i in range(len(pos)):
            dv = (m.dt / m.tau) * (cmd[i] - vel[i] - own_r[i])
            if np.linalg.norm(dv) > m.a_max * m.dt:
                dv *= m.a_max * m.dt / np.linalg.norm(dv)
            new_v[i] = vel[i] + dv
            if np.linalg.norm(new_v[i]) > m.v_max:
                new_v[i] *= m.v_max / np.linalg.norm(new_v[i])
        new_v += m.outer_gain * noise[k]
        prev = pos.copy()
        pos = pos + vel * m.dt
        if L > 0:
            pos[:, :2] = image(pos[:, :2], L)
        vel = new_v
        for i in range(len(pos)):
            for j in range(i + 1, len(pos)):
                if np.linalg.norm(image(pos[i] - pos[j], L)) < m.collision_distance:
                    coll_steps += 1
                    coll_events += (np.linalg.norm(image(prev[i] - prev[j], L))
                                    >= m.collision_distance)  # fmt: skip
    return pos, vel, cmd, coll_steps, coll_events


def compiled_run(sc, n_steps, noise, gps):
    m = build_model(sc)
    st = initial_state(sc, m)
    params = controllers.agent_params(sc)
    acc = np.zeros(ACC_SIZE, np.int64)
    ii, jj = collision_candidates(m, st)
    entry = controllers.for_scenario(sc).advance
    stages = stage_flags(m, len(st.pos))  # lossy links: a table of N - 1 entries, never full
    entry(m, st, 0, n_steps, params, arena_array(sc), mission_array(sc), np.zeros(0),
          np.zeros((0, 2)), noise, gps, ii, jj, acc, 0, False, *stages)  # fmt: skip
    return st.pos, st.vel, st.command, acc[ACC_COLL_STEPS], acc[ACC_COLL_EVENTS]


CASES = {
    "delay_longer_than_refresh": ["comms.delay=0.12", "sensing.refresh_period=0.05"],
    "no_delay": ["comms.delay=0", "sensing.refresh_period=0.03"],
    "delay_not_multiple_of_refresh": ["comms.delay=0.07", "sensing.refresh_period=0.03"],
    "lossy_links": ["comms.delay=0.05", 'comms.link="lossy"', "comms.loss_range=30"],
    "lossy_fresh_only": ["comms.delay=0.05", 'comms.link="lossy"', "comms.loss_range=30",
                         "comms.max_age=0"],
    "lossy_held": ['comms.link="lossy"', "comms.loss_range=30", "comms.delay=0.07",
                   "sensing.refresh_period=0.03", "comms.max_age=0.1"],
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
    n_steps = 61
    m = build_model(sc)
    rng = np.random.default_rng(11)
    noise = rng.standard_normal((n_steps, 7, 2))
    gps = rng.standard_normal((run.refreshes_in(0, n_steps, m.refresh_steps), 2, 7, 2))
    ref = reference_run(sc, n_steps, noise, gps)
    got = compiled_run(sc, n_steps, noise, gps)
    for a, b in zip(got[:3], ref[:3], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)
    assert (got[3], got[4]) == (ref[3], ref[4])
    if case == "close_quarters":
        assert ref[3] > 0  # the collision counter is exercised
    if case == "periodic_box":  # someone crossed the seam (a jump of about L = 60 m)
        start = initial_state(sc, m).pos
        assert np.abs(ref[0]).max() < 30.0
        assert np.abs(ref[0] - start).max() > 50.0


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
    assert sc.swarm.count >= run.PARALLEL_MIN_AGENTS
    a = simulate(sc, metrics=False, threads=1)
    b = simulate(sc, metrics=False, threads=3)
    assert np.array_equal(a.pos.values, b.pos.values)
    assert np.array_equal(a.vel.values, b.vel.values)
    assert np.array_equal(a.neighbors_heard.values[1:], b.neighbors_heard.values[1:])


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
