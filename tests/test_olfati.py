"""Olfati-Saber 2006 flocking: kernel against the equations, invariants, energy, behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from conftest import random_rotation, views
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.controllers import OlfatiSaber
from skyflock.errors import ConfigError
from skyflock.metrics import summary as metric_summary
from skyflock.metrics.olfati import (
    lattice_energy,
    pair_potential,
    relative_connectivity,
    velocity_mismatch,
)
from skyflock.sim.controllers.olfati_saber import acceleration, action, pack
from skyflock.testing import call

NO_ARENA = np.zeros(3)  # no walls, no obstacles


def reference_u(q, p, nq, nv, cfg: OlfatiSaber, target=None):
    """Olfati-Saber 2006 Eq. (23) plus the gamma term, written directly from the paper."""
    eps = cfg.epsilon

    def snorm(z):
        return (np.sqrt(1 + eps * np.dot(z, z)) - 1) / eps

    def rho(z):
        if z < cfg.h:
            return 1.0
        return 0.5 * (1 + np.cos(np.pi * (z - cfg.h) / (1 - cfg.h))) if z <= 1 else 0.0

    r_a, d_a = snorm(np.array([cfg.r])), snorm(np.array([cfg.d]))
    c = abs(cfg.a - cfg.b) / np.sqrt(4 * cfg.a * cfg.b)

    def phi(z):
        s1 = (z + c) / np.sqrt(1 + (z + c) ** 2)
        return 0.5 * ((cfg.a + cfg.b) * s1 + (cfg.a - cfg.b))

    u = np.zeros_like(q)
    for qj, pj in zip(nq, nv, strict=True):
        z = snorm(qj - q)
        n_ij = (qj - q) / np.sqrt(1 + eps * np.dot(qj - q, qj - q))
        u += rho(z / r_a) * phi(z - d_a) * n_ij + cfg.alignment_weight * rho(z / r_a) * (pj - p)
    if target is not None:
        off = q - target
        if cfg.gamma == "bounded":
            off = off / np.sqrt(1 + np.dot(off, off))
        u -= cfg.tracking_weight * (cfg.c1 * off + cfg.velocity_gain * p)
    return u


def run_kernel(q, p, nq, nv, cfg, target=None):
    mission = np.zeros(10)
    if target is not None:
        mission[0] = 1.0
        mission[3 : 3 + len(target)] = target
    return call(acceleration, q, p, nq, nv, pack(cfg), NO_ARENA, mission)


CONFIGS = [OlfatiSaber(), OlfatiSaber(a=3.0, b=7.0, gamma="bounded", alignment_weight=0.5,
                                     tracking_weight=0.5)]  # fmt: skip


@pytest.mark.parametrize("cfg", CONFIGS, ids=["paper", "asymmetric-bounded-weighted"])
def test_kernel_matches_the_equations(cfg):
    rng = np.random.default_rng(4)
    for _ in range(40):
        q, p = rng.uniform(-5, 5, 2), rng.normal(0, 1, 2)
        nq, nv = q + rng.uniform(-9, 9, (8, 2)), rng.normal(0, 1, (8, 2))
        target = rng.uniform(-50, 50, 2)
        np.testing.assert_allclose(run_kernel(q, p, nq, nv, cfg, target),
                                   reference_u(q, p, nq, nv, cfg, target), atol=1e-10)  # fmt: skip
        np.testing.assert_allclose(run_kernel(q, p, nq, nv, cfg),
                                   reference_u(q, p, nq, nv, cfg), atol=1e-10)  # fmt: skip


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from([2, 3]).flatmap(lambda d: st.tuples(views(d, 10, 3, 10), st.integers(0, 9999))),
    arrays(np.float64, (3,), elements=st.floats(-100, 100)),
)
def test_equivariance(case, shift):
    (q, p, nq, nv), seed = case
    assume(len(nq) == 0 or np.linalg.norm(nq - q, axis=1).min() > 1e-6)
    dim = len(q)
    cfg, rot, shift = CONFIGS[0], random_rotation(seed, dim), shift[:dim]
    target = np.full(dim, 20.0)
    base = run_kernel(q, p, nq, nv, cfg, target)
    moved = run_kernel(q + shift, p, nq + shift, nv, cfg, target + shift)
    turned = run_kernel(rot @ q, rot @ p, nq @ rot.T, nv @ rot.T, cfg, rot @ target)
    order = np.random.default_rng(seed).permutation(len(nq))
    shuffled = run_kernel(q, p, nq[order], nv[order], cfg, target)
    np.testing.assert_allclose(moved, base, atol=1e-7)
    np.testing.assert_allclose(turned, rot @ base, atol=1e-8)
    np.testing.assert_allclose(shuffled, base, atol=1e-9)


def test_pair_potential_is_the_integral_of_the_action():
    prm = pack(OlfatiSaber())
    z, psi = pair_potential(prm)
    d_alpha = prm[4]
    assert np.interp(d_alpha, z, psi) == pytest.approx(0.0, abs=1e-12)
    slope = np.gradient(psi, z)
    phi = np.array([action(v, prm) for v in z])
    np.testing.assert_allclose(slope[1:-1], phi[1:-1], atol=1e-3)
    assert psi.min() == pytest.approx(0.0, abs=1e-6)  # the lattice distance is the minimum


def _run(seed, *extra):
    return simulate("olfati2006", [f"run.seed={seed}", "swarm.speed=2.0", *extra], metrics=False)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_energy_is_non_increasing_without_delay_and_noise(seed):
    for extra in ((), ('mission.kind="none"',), ('controller.gamma="bounded"',)):
        energy = lattice_energy(_run(seed, *extra)).values
        assert np.diff(energy).max() <= 1e-6 * energy[0]
        assert energy[-1] < energy[0]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_algorithm_1_fragments_and_algorithm_2_does_not(seed):
    free = relative_connectivity(_run(seed, 'mission.kind="none"')).values[-1]
    guided = _run(seed)
    assert free < 0.8
    assert relative_connectivity(guided).values[-1] == pytest.approx(1.0)


@pytest.mark.slow
def test_gamma_agent_gives_velocity_agreement_and_reaches_the_target():
    traj = _run(0)
    assert velocity_mismatch(traj).values[-1] < 1e-6
    centroid = traj.pos.isel(time=-1).mean("agent").values
    np.testing.assert_allclose(centroid, [150.0, 100.0], atol=0.5)


def test_realistic_model_turns_accelerations_into_desired_velocities():
    """With delay, refresh and noise the controller still runs and the flock stays finite."""
    traj = simulate("olfati2006", ["comms.delay=0.2", "sensing.refresh_period=0.1",
                                   "noise.outer=0.05", "sensing.gps_noise=0.001",
                                   "vehicle.a_max=6", "run.duration=20"])  # fmt: skip
    assert np.isfinite(traj.pos.values).all()
    assert float(traj.phi_vel.max()) <= 50.0


RWP = ['mission.kind="random_waypoint"', "mission.region_low=[-100.0, -100.0]",
       "mission.region_high=[100.0, 100.0]", "mission.speed_min=1.0", "mission.speed_max=2.0",
       'controller.gamma="bounded"', "controller.c1=1.0"]  # fmt: skip


@pytest.mark.slow
def test_the_flock_follows_a_random_waypoint_target():
    """With a moving gamma agent (q_r, p_r), the flock's centroid and velocity track it."""
    from skyflock.metrics.mission import centroid_distance

    traj = simulate("olfati2006", [*RWP, "run.duration=300"])
    assert float(centroid_distance(traj)[-1]) < 5.0
    target_vel = np.gradient(traj.target.values, traj.time.values, axis=0)
    error = np.linalg.norm(traj.vel.values.mean(axis=1) - target_vel, axis=1)
    assert error[-20:].mean() < 0.1  # m/s, over the last 10 s
    assert relative_connectivity(traj).values[-1] == pytest.approx(1.0)
    moved = np.linalg.norm(traj.target.values[-1] - traj.target.values[0])
    assert moved > 50.0  # the target really moved


def test_random_waypoint_mission_checks():
    from skyflock.config import load_scenario
    from skyflock.errors import ConfigError

    cases = [(["mission.region_high=[-200.0, 100.0]"], "mission.region_high"),
             (["mission.speed_min=3.0"], "mission.speed_min"),
             (["mission.region_low=[0.0, 0.0, 0.0]"], "mission.region_low")]  # fmt: skip
    for extra, field in cases:
        with pytest.raises(ConfigError) as info:
            load_scenario("olfati2006", [*RWP, *extra])
        assert info.value.field == field


def test_deviation_energy_and_cohesion_radius_by_hand():
    from skyflock.metrics.olfati import cohesion_radius, deviation_energy
    from test_metrics import synthetic

    pos = np.zeros((2, 3, 2))
    pos[0, :, 0] = [0.0, 7.0, 14.0]  # a perfect chain at d = 7 m: two edges, zero deviation
    pos[1, :, 0] = [0.0, 8.0, 100.0]  # one edge of 8 m, one agent far away
    traj = synthetic(pos, np.ones((2, 3, 2)), overrides=('controller.name="olfati_saber"',))
    energy = deviation_energy(traj).values
    assert energy[0] == pytest.approx(0.0)
    assert energy[1] == pytest.approx((1.0 / 49.0) / 2)
    radius = cohesion_radius(traj).values
    assert radius[0] == pytest.approx(7.0)
    assert radius[1] == pytest.approx(100.0 - 36.0)


@pytest.mark.slow
def test_the_lattice_forms():
    """Algorithm 2: the deviation energy halves and settles low (a quasi alpha-lattice).

    Measured: 0.125 at t = 0, 0.057 from 30 s on (rms edge deviation about 0.24 d: the
    gamma term keeps the lattice slightly compressed around the target).
    """
    from skyflock.metrics.olfati import deviation_energy

    energy = deviation_energy(_run(0)).values
    assert energy[-1] < 0.5 * energy[0]
    assert energy[-1] < 0.1
    assert np.ptp(energy[-20:]) < 1e-3  # settled


def test_energy_is_recorded_when_asked_for():
    traj = simulate("olfati2006", ["run.record_energy=true", "run.duration=10"])
    np.testing.assert_allclose(traj.energy.values, lattice_energy(traj).values)
    assert "energy" not in simulate("olfati2006", ["run.duration=1"])
    summary = metric_summary(traj)
    assert summary["energy_end"] < summary["energy_start"]
    for preset, bad in (("tiny", 'controller.name="vicsek"'),
                        ("olfati2006", 'mission.kind="random_waypoint"')):  # fmt: skip
        with pytest.raises(ConfigError, match=r"run\.record_energy"):
            load_scenario(preset, ["run.record_energy=true", bad])


LATTICE_KEYS = ("relative_connectivity", "velocity_mismatch_m2_s2", "deviation_energy")


def _lattice_by_hand(traj, cfg: OlfatiSaber) -> dict[str, float]:
    """Steady-window (last third) means of the three lattice metrics, from the arrays."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial.distance import pdist, squareform

    times = traj.time.values
    conn, mismatch, dev = [], [], []
    for t in np.flatnonzero(times >= times[-1] * 2 / 3 - 1e-9):
        act = traj.active.values[t]
        q, p = traj.pos.values[t, act], traj.vel.values[t, act]
        dist = squareform(pdist(q))
        n, parts = len(q), connected_components(dist <= cfg.r, directed=False)[0]
        conn.append((n - parts) / (n - 1))  # rank(L) / (N - 1)
        mismatch.append(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean())
        links = dist[np.triu_indices(n, 1)]
        links = links[links <= cfg.r]
        dev.append(((links - cfg.d) ** 2).sum() / cfg.d**2 / (links.size + 1))
    return dict(zip(LATTICE_KEYS, map(np.mean, (conn, mismatch, dev)), strict=True))


def test_summary_and_metrics_json_report_the_lattice_metrics_of_olfati_runs(tmp_path):
    """relative connectivity, velocity mismatch (m^2/s^2) and deviation energy: the
    steady-window means for olfati_saber and implicit_leaders runs, absent for others."""
    import json

    from typer.testing import CliRunner

    from skyflock.cli import app

    small = ["swarm.count=16", "swarm.extent=20", "run.duration=12"]
    runs = {"olfati2006": small, "implicit_leaders": [*small, 'swarm.placement="square"',
                                                      "swarm.min_separation=3"]}  # fmt: skip
    for preset, sets in runs.items():
        traj = simulate(preset, sets)
        got = metric_summary(traj)
        want = _lattice_by_hand(traj, load_scenario(preset, sets).controller)
        for key in LATTICE_KEYS:
            assert got[key] == pytest.approx(want[key], rel=1e-9, abs=1e-12), (preset, key)
        assert 0 < got["relative_connectivity"] <= 1 and got["velocity_mismatch_m2_s2"] > 0
    assert not set(LATTICE_KEYS) & set(metric_summary(simulate("tiny", ["run.duration=3"])))
    out = tmp_path / "out"
    args = ["run", "olfati2006", *(a for s in small for a in ("--set", s)), "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--quiet"])
    assert result.exit_code == 0, result.output
    written = json.loads((out / "metrics.json").read_text())["summary"]
    want = _lattice_by_hand(simulate("olfati2006", small), load_scenario("olfati2006").controller)
    for key in LATTICE_KEYS:
        assert written[key] == pytest.approx(want[key], rel=1e-9, abs=1e-12)
