"""Experiments: properties of their data, not just that files exist."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from skyflock.analysis.delay import delay_margin, simulate_consensus
from skyflock.analysis.poisson import (
    RANGE,
    SIDE,
    pair_probability,
    uniform_counts,
    waypoint_counts,
)
from skyflock.experiments import REGISTRY

# One sweep worker: a cold test run spends most of its time compiling, and two workers would
# compile every variant twice (the worker count's effect is tested in test_sweep.py).
WORKERS = 1


def ring(n: int) -> np.ndarray:
    lap = 2.0 * np.eye(n)
    for i in range(n):
        lap[i, (i + 1) % n] = lap[i, (i - 1) % n] = -1.0
    return lap


def test_consensus_convergence_flips_at_the_analytic_margin():
    lap = ring(10)  # lambda_max = 4: tau* = pi / 8 s
    margin = delay_margin(lap)
    assert margin == pytest.approx(math.pi / 8)
    x0 = np.random.default_rng(1).normal(size=10)
    below = simulate_consensus(lap, 0.95 * margin, 200 * margin, x0)[1]
    above = simulate_consensus(lap, 1.05 * margin, 200 * margin, x0)[1]
    assert below[-1] < 1e-3 * below[0]
    assert above[-1] > 10 * above[0]


def test_delay_margin_experiment(tmp_path):
    result = REGISTRY["delay_margin"].run(tmp_path, quick=True)
    table = pd.read_csv(result.data["runs"])
    margined = table[(table.placement == "whole-state") | table.model.str.startswith("agent")]
    assert len(margined) == 5
    assert (margined.converges == (margined.tau_over_margin < 1)).all()  # flips at the margin
    neighbour = table[(table.placement == "neighbour-only") & table.model.str.startswith("first")]
    assert neighbour.converges.all() and neighbour.tau_over_margin.max() >= 5  # no margin
    pair = table[table.model.str.startswith("agent pair")]
    # skyflock's pair follows the delay equation; explicit Euler adds w^2 dt / 2 of growth
    euler = 2 * pair.k_p.iloc[0] * 0.001 / 2
    np.testing.assert_allclose(pair.rate_simulated_per_s, pair.rate_theory_per_s + euler,
                               atol=0.005)  # fmt: skip
    assert all(p.exists() for p in result.figures)


def test_pair_growth_rate_is_fitted_in_the_linear_regime_of_a_long_run():
    """At full size (80 s) the diverging pair swings far past the linear range; the fit
    must stop there and still match the delay equation plus the Euler term."""
    from skyflock.experiments.delay import pair_runs

    _, pair, _ = pair_runs((1.25,), 80.0)
    assert pair.amplitude_end.iloc[0] > 0.3  # well outside the linear regime at the end
    euler = pair.k_p.iloc[0] * 0.001
    assert abs(pair.rate_simulated_per_s.iloc[0] - pair.rate_theory_per_s.iloc[0] - euler) < 0.005


def second_order(adj, k_p, k_v, tau, duration, own_delayed, dt=1e-3):
    """x'' = -(k_p + k_v d/dt)(D x_own - A x(t - tau)) by semi-implicit Euler (Laplacian
    coupling; x_own delayed too when ``own_delayed``); returns |x - mean x| over time."""
    n, lag = len(adj), round(tau / dt)
    deg = adj.sum(axis=1)
    x = np.random.default_rng(5).normal(size=n) * 0.01
    v = np.zeros(n)
    hist_x, hist_v = np.repeat(x[None], lag + 1, 0), np.repeat(v[None], lag + 1, 0)
    out = []
    for k in range(round(duration / dt)):
        old_x, old_v = hist_x[k % (lag + 1)], hist_v[k % (lag + 1)]
        own_x, own_v = (old_x, old_v) if own_delayed else (x, v)
        u = -k_p * (deg * own_x - adj @ old_x) - k_v * (deg * own_v - adj @ old_v)
        hist_x[k % (lag + 1)], hist_v[k % (lag + 1)] = x, v
        v = v + dt * u
        x = x + dt * v
        out.append(np.linalg.norm(x - x.mean()))
    return np.array(out)


@pytest.mark.parametrize("own_delayed", [False, True])
def test_second_order_margins_on_a_ring_match_linear_simulation(own_delayed):
    from skyflock.analysis.delay import pair_margin, regular_mode_margin, whole_state_margin

    n, k_p, k_v = 8, 4.0, 0.5
    adj = np.roll(np.eye(n), 1, axis=1) + np.roll(np.eye(n), -1, axis=1)
    mus = 2 * np.cos(2 * np.pi * np.arange(1, n) / n)  # adjacency eigenvalues but the 2
    if own_delayed:
        margin = min(whole_state_margin(k_p, k_v, 2 - mu) for mu in mus)
    else:
        margin = min(regular_mode_margin(k_p, k_v, 2.0, mu) for mu in mus)
    assert regular_mode_margin(1.0, 0.2, 1.0, -1.0) == pytest.approx(pair_margin(1.0, 0.2))
    below = second_order(adj, k_p, k_v, 0.8 * margin, 60.0, own_delayed)
    above = second_order(adj, k_p, k_v, 1.2 * margin, 60.0, own_delayed)
    assert below[-2000:].max() < below[:2000].max()
    assert above[-2000:].max() > 3 * above[:2000].max()


def test_pair_probability_in_a_square_matches_monte_carlo():
    gen = np.random.default_rng(3)
    a, b = gen.uniform(0, 1, (2, 400_000, 2))
    hits = (np.linalg.norm(a - b, axis=1) <= 0.3).mean()
    assert pair_probability(0.3, 1.0) == pytest.approx(hits, abs=4 * math.sqrt(hits / 4e5))


def test_measured_neighbours_match_the_exact_mean_and_waypoints_crowd_the_centre():
    n, samples = 200, 60
    per_sample = uniform_counts(n, samples, 7).reshape(samples, n).mean(axis=1)
    exact = (n - 1) * pair_probability(RANGE, SIDE)
    se = per_sample.std(ddof=1) / math.sqrt(samples)
    assert abs(per_sample.mean() - exact) < 4 * se
    eq1 = (n - 1) / SIDE**2 * math.pi * RANGE**2
    assert eq1 - exact > 8 * se  # the border matters: Eq. 1 overestimates
    assert waypoint_counts(n, 20, 8).mean() > exact * 1.2  # not uniform


@pytest.mark.slow
def test_vicsek_transition_quick(tmp_path):
    result = REGISTRY["vicsek_transition"].run(tmp_path, quick=True, workers=WORKERS)
    table = pd.read_csv(result.data["order"])
    for _, part in table.groupby("N"):
        order = part.sort_values("eta")["v_a"].to_numpy()
        assert np.all(np.diff(order) < 0)  # monotone decrease
        assert order[0] > 0.9 and order[-1] < 0.4  # ordered and disordered ends
    assert len(result.figures) == 2


def test_vicsek_rise_weighs_a_rise_against_the_replicate_spread():
    from skyflock.experiments.vicsek_transition import rise

    table = pd.DataFrame({"eta": [1.0, 2.0, 3.0, 4.0], "v_a": [0.9, 0.5, 0.52, 0.1],
                          "sem": [0.0, 0.03, 0.04, 0.0]})  # fmt: skip
    size, noise = rise(table)
    assert size == pytest.approx(0.02) and noise == pytest.approx(0.05)
    assert rise(table.assign(v_a=[0.9, 0.6, 0.3, 0.1])) == (0.0, 0.0)


def test_geometric_median_minimises_the_summed_distance():
    from scipy.optimize import minimize

    from skyflock.analysis.centroid import geometric_median

    pts = np.random.default_rng(2).normal(size=(50, 2)) * [3.0, 1.0]
    pts[:5] += 40.0
    best = minimize(
        lambda y: np.linalg.norm(pts - y, axis=1).sum(),
        pts.mean(axis=0),
        method="Nelder-Mead",
        options={"xatol": 1e-9, "fatol": 1e-12},
    ).x
    np.testing.assert_allclose(geometric_median(pts), best, atol=1e-5)


def test_centroid_error_follows_the_closed_form_and_the_median_resists_outliers():
    from skyflock.experiments.centroid import errors

    gen = np.random.default_rng(4)
    true = gen.uniform(-100, 100, (100, 2))
    mean_err, _ = errors(true, 1.0, 0.0, 500.0, 2000, gen)
    # |mean of 100 N(0, 1) 2-D errors| is Rayleigh with scale 1/10: mean sqrt(pi/2)/10
    assert mean_err == pytest.approx(math.sqrt(math.pi / 2) / 10, rel=0.05)
    mean_err, median_err = errors(true, 1.0, 0.1, 500.0, 200, gen)
    assert median_err < 0.6 * mean_err


def test_lyapunov_experiment(tmp_path):
    from skyflock.analysis.lyapunov import stacked_pair_rate
    from skyflock.config import load_scenario

    result = REGISTRY["lyapunov"].run(tmp_path, quick=True)
    energy = pd.read_csv(result.data["energy"]).set_index("case")
    assert energy.groupby("case").seed.nunique().eq(2).all()  # replicates of every case
    ideal = energy.loc["ideal"]
    assert ideal.non_increasing.all()  # Olfati-Saber 2006, Theorem 2
    assert (ideal.stacked_pairs_end == 0).all() and (ideal.min_distance_steady_m > 5.0).all()
    assert (ideal.state == "lattice").all()
    assert (energy.loc["delay 0.5 s", "state"] != "lattice").all()
    assert not energy.loc["outer noise 0.05 m²/s³", "non_increasing"].any()
    preset = energy.loc["ideal, preset c1 = 0.2 s⁻²"]
    assert preset.non_increasing.all() and (preset.stacked_pairs_end > 0).all()  # pairs merge
    assert (preset.state == "collapsed").all()
    assert "ideal (c1 = 0.05 s⁻², 2 seeds): H never rises" in result.finding
    lyap = pd.read_csv(result.data["lyapunov_equation"]).set_index("case")
    flock = lyap.loc["flock lattice"]
    assert flock.verdict == "stable" and flock.equilibrium_residual < 1e-8
    assert flock.max_real_eig_A < 0 and flock.min_eig_P > 0 and flock.residual < 1e-8
    pair = lyap.loc["stacked pair"]
    assert pair.verdict == "unstable" and pair.unstable_modes == 2  # both axes
    rate = stacked_pair_rate(load_scenario("olfati2006").controller)
    assert pair.max_real_eig_A == pytest.approx(rate, rel=1e-9)
    assert pair.negative_eig_P == pair.unstable_modes  # inertia theorem
    for case in ("3 x 3 square lattice", "two triangles 100 m apart"):
        assert lyap.loc[case, "verdict"] == "marginal" and lyap.loc[case, "marginal_modes"] > 0


def test_lyapunov_linearisation_is_the_controllers_jacobian():
    """alpha_forces is the compiled controller's lattice term; alpha_jacobian its
    derivative (central differences); the relative loop keeps every other eigenvalue."""
    from skyflock.analysis import lyapunov as ly
    from skyflock.config import load_scenario
    from skyflock.sim.controllers.olfati_saber import lattice, pack

    cfg = load_scenario("olfati2006").controller
    gen = np.random.default_rng(3)
    patch = 7.0 * np.array([[i + 0.5 * (j % 2), 0.87 * j] for i in range(4) for j in range(3)])
    rough = patch + gen.normal(0, 0.5, patch.shape)  # links under tension and compression
    for pts in (rough, np.column_stack([rough, gen.normal(0, 1.0, 12)])):  # 2-D and 3-D
        n, dim = pts.shape
        force = np.zeros_like(pts)
        for i in range(n):
            lattice(pts[i], np.zeros(dim), np.delete(pts, i, 0), np.zeros((n - 1, dim)),
                    pack(cfg), force[i])  # fmt: skip
        np.testing.assert_allclose(ly.alpha_forces(cfg, pts), force, atol=1e-12)
        step, jac = 1e-6, ly.alpha_jacobian(cfg, pts)
        for k in range(pts.size):
            dq = np.zeros(pts.size)
            dq[k] = step
            diff = ly.alpha_forces(cfg, pts + dq.reshape(n, dim)) - ly.alpha_forces(
                cfg, pts - dq.reshape(n, dim))  # fmt: skip
            np.testing.assert_allclose(jac[:, k], diff.ravel() / (2 * step), atol=1e-6)
    q = ly.relax(cfg, patch + gen.normal(0, 0.2, patch.shape))  # a triangulated patch
    assert np.abs(ly.alpha_forces(cfg, q)).max() < 1e-9
    full = np.linalg.eigvals(ly.closed_loop(cfg, q))
    loop = ly.relative_loop(cfg, q)
    assert loop.shape == (2 * 24 - 2 * 2 - 1,) * 2  # 12 agents in 2-D, less the rigid motions
    assert np.sum(np.abs(full) < 1e-6) == 2 * 2 + 1  # translation (a Jordan pair), rotation
    np.testing.assert_allclose(np.sort_complex(full[np.abs(full) >= 1e-6]),
                               np.sort_complex(np.linalg.eigvals(loop)), atol=1e-8)  # fmt: skip
    assert ly.lyapunov_check(loop)["verdict"] == "stable"
    dangling = ly.relax(cfg, np.vstack([q, q[0] + [0.0, -7.0]]))  # one link: it swings freely
    assert ly.lyapunov_check(ly.relative_loop(cfg, dangling))["verdict"] == "marginal"


def test_centroid_experiment(tmp_path):
    result = REGISTRY["centroid"].run(tmp_path, quick=True)
    table = pd.read_csv(result.data["errors"])
    clean, dirty = table[table.outlier_fraction == 0], table[table.outlier_fraction == 0.2]
    assert (clean.centroid_error_m < clean.median_error_m).all()  # Gaussian: the mean wins
    assert (dirty.median_error_m < 0.6 * dirty.centroid_error_m).all()  # outliers: the median


def test_table1_maps_every_entry(tmp_path):
    result = REGISTRY["table1"].run(tmp_path)
    table = pd.read_csv(result.data["parameters"], dtype=str)
    assert set(table.symbol) >= {"N", "B_d", "m", "v0", "c_r", "d", "E"}
    values = table.set_index("symbol")["skyflock value"]
    assert values["N"] == "100" and float(values["v0"]) == 2.0 and values["m"] == "quad_1kg"


@pytest.mark.slow
def test_fig3_reads_d_both_ways_and_counts_flocking_drones_while_they_fly(tmp_path):
    from skyflock.config.sections import VEHICLE_PRESETS
    from skyflock.experiments import fig3
    from skyflock.sim.energy import rotor_power

    result = REGISTRY["fig3"].run(tmp_path, quick=True, workers=WORKERS)
    data = pd.read_csv(result.data["flight"])
    runs = pd.read_csv(result.data["runs"])
    q = VEHICLE_PRESETS["quad_1kg"]
    parasite = 0.5 * q["fuselage_drag_ratio"] * q["air_density"] * q["rotor_solidity"] * q[
        "rotor_area"]  # fmt: skip

    def endurance(v):  # the quick battery: 25 kJ, no reserve
        p = rotor_power(v, q["profile_power"], q["induced_power"], q["tip_speed"],
                        q["hover_induced_velocity"], parasite)  # fmt: skip
        return 25000 * q["efficiency"] / p

    assert set(data.reading) == set(runs.reading) == {"transition width", "spacing"}
    assert set(data["mode"]) == {"static target", "random directions"}
    for _, part in data.groupby(["reading", "mode", "d_m", "c_r_m", "replicate"]):
        flight = part.sort_values("time_s")
        assert (np.diff(flight.active) <= 0).all()  # never increases
        assert (flight.flocking <= flight.active).all()  # a cluster of airborne drones
        gone = flight.time_s[flight.active == 0].min()
        assert gone <= endurance(6.0) + 3  # the battery ends every flight
    landed = runs[runs.landed > 0]
    assert (landed.first_landing_s >= endurance(0.0) - 3).all()  # not before hovering allows
    # measured while flying: the window ends before the first landing, with drones up
    assert (runs.flight_end_s < runs.first_landing_s.fillna(np.inf)).all()
    assert (runs.flocking_flight_end <= runs.active_flight_end).all()
    assert (runs[runs.reading == "transition width"].flocking_flight_end > 0).all()
    spacing = runs[runs.reading == "spacing"]
    assert set(spacing.c_r_m) == set(fig3.QUICK["c_r"]["spacing"])  # c_r as the radio range
    for reading in fig3.READINGS:
        assert f"{reading} reading" in result.finding
    assert any(w in result.finding for w in ("reproduced", "refuted", "not shown"))


def test_fig3_judges_the_difference_by_the_declared_rule():
    from skyflock.analysis.stats import Estimate
    from skyflock.experiments.fig3 import EQUIVALENCE, judge

    assert judge(Estimate(-30, -50, -10, 8, "t")) == "reproduced"
    assert judge(Estimate(0, -1, 1, 8, "t")) == "refuted"  # no decrease
    assert judge(Estimate(10, 2, 18, 8, "t")) == "refuted"  # the other way
    assert judge(Estimate(-4, -2 * EQUIVALENCE, 1, 8, "t")) == "not shown"
    assert judge(Estimate(-4, np.nan, np.nan, 2, "none")) == "not testable"


def test_fig3_tells_two_drone_contacts_from_a_drone_touching_two():
    from skyflock.experiments.fig3 import _contacts

    pairs = pd.DataFrame({"crashed": [4, 0, 2], "collision_events": [2, 0, 1]})
    assert _contacts(pairs).startswith("All 6 crashes come from 3 contacts of two drones")
    three = pd.DataFrame({"crashed": [3, 2], "collision_events": [2, 1]})  # i-j and j-k at once
    assert _contacts(three).startswith("1 of 2 runs had a drone touching two others")
    assert _contacts(pairs.assign(crashed=0, collision_events=0)) == "No drone crashed"


def test_fig2_effects_leave_out_runs_without_a_flock_and_never_average_a_cap():
    from skyflock.experiments.fig2 import effect, rise, shown

    status = ["ok", "collisions", "ok", "ok", "colliding", "ok", "fragmented", "ok"]
    data = pd.DataFrame({"delay_s": [0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0],
                         "arrival_s": [250.0, 260.0, 300.0, 310.0, 10.0, np.nan, 20.0, 400.0],
                         "duration_s": 600.0, "status": status})  # fmt: skip
    data["arrived"] = data.arrival_s.notna()
    assert shown(data, "delay_s") == [0.0, 1.0, 2.0]  # 2 flock runs at each delay
    est, span, falls = rise(data.iloc[:4], "delay_s")  # every flock run arrived: the mean
    assert span == (0.0, 1.0) and est.value == pytest.approx(50.0) and est.method == "t"
    assert not falls
    at2 = effect([data[data.delay_s == 0.0], data[data.delay_s == 2.0]], [-1.0, 1.0])
    # one of the two flock runs at 2 s never arrived: KM medians, over (400, >600) 400 s (S
    # falls to 1/2 there) and over (250, 260) 250 s, never an average with 600 s; the
    # colliding 10 s and the fragmented 20 s runs are not in
    assert at2.method == "bootstrap" and at2.value == pytest.approx(400.0 - 250.0)
    assert shown(data.assign(status="collapsed"), "delay_s") == []


def test_fig2_radio_claim_quotes_the_links_of_the_range_its_effect_spans():
    """The links delivered beside an N effect are those of the N it spans, not of the whole
    panel (the larger N, where shared slots break the flock, deliver far fewer)."""
    from skyflock.experiments.fig2 import _radio_claims

    n = [25, 25, 50, 50, 100, 100]
    data = pd.DataFrame({"N": n, "panel": "shared", "algorithm": "a", "slots": 50,
                         "sinr_threshold": "10 dB", "duration_s": 600.0,
                         "arrival_s": [200.0, 210.0, 240.0, 250.0, np.nan, np.nan],
                         "status": ["ok"] * 4 + ["collapsed"] * 2,
                         "link_success": [0.99, 0.98, 0.97, 0.96, 0.05, 0.06]})  # fmt: skip
    data["arrived"] = data.arrival_s.notna()
    (claim,) = _radio_claims(data, "a")
    assert claim.startswith("N = 25 → 50 under TDMA") and "links delivered 96.0-99.0 %" in claim


@pytest.mark.slow
def test_fig4_compares_the_schemes_under_the_same_conditions(tmp_path):
    from skyflock.experiments import fig4
    from skyflock.metrics.quality import STATUSES, is_intact

    result = REGISTRY["fig4"].run(tmp_path, quick=True, workers=WORKERS)
    data = pd.read_csv(result.data["runs"])
    assert set(data.scheme) == set(fig4.schemes({"10 %": 1.0, "all": 1.0}))
    assert set(data.status) <= set(STATUSES)
    assert data.groupby(["scheme", "N"]).replicate.nunique().min() == fig4.QUICK["replicates"]
    np.testing.assert_allclose(data.traffic_intensity, data.N * 100.0**2 / 2000.0**2)
    assert (data.off_target_share.between(0, 1)).all()
    ours = data[data.scheme == "viragh_ctt (proposed), all"]
    # the formation holds (one cluster, no contact), though a 300 s quick run off a moving
    # target is mostly `lost` (off target over the whole last third)
    assert is_intact(ours.status).all() and (ours.n_clusters == 1).all()
    assert (ours.collision_events == 0).all()
    trials = pd.read_csv(result.data["baseline"])  # the stated choice, per share, on seeds
    assert set(trials.share) == set(fig4.SHARES)
    assert trials.groupby(["share", "a_m_s2"]).seed_index.nunique().min() == 2
    chosen = fig4.choose_stiffness(trials)
    for share, a in chosen.items():
        assert f"{share}: a = b = {a:g} m/s²" in result.finding
        used = data[data.scheme == f"implicit leaders, {share}"].stiffness_m_s2
        assert (used == a).all()
    for criterion in fig4.CRITERIA:
        assert criterion in result.finding
    paths = pd.read_csv(result.data["trajectories"])
    assert paths.target_path_m.nunique() == 1  # each run's own target: the same path


def test_fig4_stiffness_rule_prefers_flocks_then_integrity_then_error():
    from skyflock.experiments.fig4 import choose_stiffness

    rows = [("all", 0.1, "collapsed", 5.0, 900), ("all", 0.1, "ok", 4.0, 0),
            ("all", 0.5, "ok", 30.0, 0), ("all", 0.5, "collisions", 20.0, 3),
            ("all", 1.0, "ok", 50.0, 0), ("all", 1.0, "ok", 60.0, 0),
            ("10 %", 0.1, "fragmented", 90.0, 0), ("10 %", 0.1, "fragmented", 80.0, 0),
            ("10 %", 0.5, "lost", 300.0, 0), ("10 %", 0.5, "fragmented", 70.0, 0)]  # fmt: skip
    trial = pd.DataFrame(rows, columns=["share", "a_m_s2", "status", "tracking_error_m",
                                        "collision_events"])  # fmt: skip
    # all: 0.5 and 1.0 keep two flocks each, 0.5 tracks closer; 10 %: no flock, 0.5 more intact
    assert choose_stiffness(trial) == {"all": 0.5, "10 %": 0.5}


def test_faults_experiment(tmp_path):
    result = REGISTRY["faults"].run(tmp_path, quick=True)
    per_seed = pd.read_csv(result.data["errors"])
    assert per_seed.seed.nunique() == 2 and len(per_seed) == 8  # replicates of every variant
    # quick runs are short: on seed 1 the batch estimate is 0.153 off; the full-size runs (5
    # seeds, docs/results) stay within 0.142
    assert (per_seed.filter(like="|Δ") < 0.2).all().all()
    errors = per_seed.groupby(["estimator", "compensated"]).mean(numeric_only=True)
    dev, healthy = errors["deviation (m/s)"], errors["healthy (m/s)"]
    # without compensation the estimate does not act: batch and rls fly the same flight
    assert dev[("batch", False)] == pytest.approx(dev[("rls", False)], rel=1e-12)
    for est in ("batch", "rls"):
        assert dev[(est, True)] < 0.6 * dev[(est, False)]
        assert dev[(est, False)] > 2 * healthy[(est, False)]  # the fault shows
        assert dev[(est, True)] < 1.3 * healthy[(est, True)]  # compensated: nearly healthy
    # the healthy reference is each run's own: its last quarter of the series
    series = pd.read_csv(result.data["series"])
    for (est, comp, seed), part in series.groupby(["estimator", "compensate", "seed"]):
        late = part[part.time_s >= 0.75 * part.time_s.max()]
        row = per_seed[(per_seed.estimator == est) & (per_seed.compensated == comp)
                       & (per_seed.seed == seed)]  # fmt: skip
        assert row["healthy (m/s)"].item() == pytest.approx(late.healthy_spread_m_s.mean())
    assert (per_seed["outer noise (m²/s³)"] == 0.01).all()
    assert (per_seed["GPS σ (m²/s²)"] == 0.005).all()
    assert "outer noise 0.01 m²/s³" in result.finding and "σ_gps = 0.005 m²/s²" in result.finding
    assert "batch, not compensated" in result.finding and "the fault shows" in result.finding
    assert (per_seed.collisions == 0).all() and (per_seed.clusters == 1).all()


def test_experiment_sweeps_resume_and_replace_stale_definitions(tmp_path):
    from skyflock.experiments.framework import sweep_dir, sweep_table
    from skyflock.sweep import Sweep
    from skyflock.sweep.spec import Axis

    first = Sweep("tiny", ("run.duration=2",), (Axis("run.seed", "grid", (1, 2)),))
    table = sweep_table(tmp_path, "demo", first, quick=True)
    results = sweep_dir(tmp_path, "demo", True) / "results"
    stamp = {p.name: p.stat().st_mtime_ns for p in results.iterdir()}
    again = sweep_table(tmp_path, "demo", first, quick=True)  # nothing re-run
    assert {p.name: p.stat().st_mtime_ns for p in results.iterdir()} == stamp
    pd.testing.assert_frame_equal(table, again)
    changed = Sweep("tiny", ("run.duration=2",), (Axis("run.seed", "grid", (1, 2, 3)),))
    assert len(sweep_table(tmp_path, "demo", changed, quick=True)) == 3  # old one replaced
    assert not sweep_dir(tmp_path, "demo", False).exists()  # quick and full kept apart
    broken = Sweep("tiny", ("run.duration=2",), (Axis("swarm.min_separation", "grid", (1, 900)),))
    with pytest.raises(RuntimeError, match="1 of 2 runs"):  # no silent gap in the data
        sweep_table(tmp_path, "broken", broken, quick=True)


def test_poisson_experiment(tmp_path):
    result = REGISTRY["poisson"].run(tmp_path, quick=True)
    dist = pd.read_csv(result.data["distribution"])
    means = pd.read_csv(result.data["means"]).set_index("quantity")["value"]
    for column in ("uniform", "random_waypoint"):
        assert dist[column].sum() == pytest.approx(1.0)
    mean = (dist.k * dist.uniform).sum()
    assert mean == pytest.approx(means["measured, uniform"])
    sd = math.sqrt((dist.k**2 * dist.uniform).sum() - mean**2)
    # conservative: one independent value per sample (40 samples in the quick form)
    assert abs(mean - means["exact mean with borders"]) < 4 * sd / math.sqrt(40)
    assert means["Eq. 1 mean rho pi r^2"] > means["exact mean with borders"]
    assert means["measured, random waypoint"] > 1.2 * means["exact mean with borders"]


def test_results_page_lists_command_figure_data_finding_and_small_tables(tmp_path):
    from skyflock.experiments import Result
    from skyflock.experiments.report import write_results

    small, big = tmp_path / "poisson_means.csv", tmp_path / "poisson_distribution.csv"
    pd.DataFrame({"case": ["a|b"], "mean": [5.7312345]}).to_csv(small, index=False)
    pd.DataFrame({"k": range(40), "p": 0.025}).to_csv(big, index=False)
    figures = [tmp_path / "poisson.png", tmp_path / "poisson.svg"]
    result = Result("poisson", {"means": small, "distribution": big}, figures, "It matches.")
    page = write_results([result], tmp_path / "results.md", quick=True).read_text()
    assert "`skyflock experiment run poisson --quick`" in page
    assert "![poisson](poisson.png)" in page and "poisson.svg)" not in page
    assert "[means](poisson_means.csv)" in page
    assert "[distribution](poisson_distribution.csv)" in page
    assert "| a\\|b | 5.731 |" in page  # the small table inline, pipes escaped
    assert "| 39 |" not in page  # the big one only linked
    assert page.rstrip().endswith("It matches.")
    assert "Tables made before this metadata existed" in page


def test_a_run_records_its_commit_dates_command_and_reused_sweep_runs(tmp_path):
    import re

    from skyflock.experiments import Result
    from skyflock.experiments.framework import RERUN_STALE, read_provenance, recorded, sweep_table
    from skyflock.experiments.report import made
    from skyflock.sweep import Sweep
    from skyflock.sweep.spec import Axis

    tiny = Sweep("tiny", ("run.duration=2",), (Axis("run.seed", "grid", (1, 2)),))

    def demo(out, quick=False, workers=None, scheduler=None):
        sweep_table(out, "demo", tiny, quick)
        return Result("demo")

    first = recorded("demo", demo)(tmp_path, quick=True)
    assert (first.made.simulated, first.made.reused) == (2, 0)
    again = recorded("demo", demo)(tmp_path, quick=True, workers=1)
    assert (again.made.simulated, again.made.reused) == (0, 2)
    assert read_provenance(tmp_path, "demo") == again.made
    command = f"skyflock experiment run demo --quick --out {tmp_path} --workers 1"
    assert again.made.command == command
    assert re.fullmatch(r"[0-9a-f]{40}( \+ uncommitted changes)?|unknown.*", again.made.commit)
    assert first.made.finished <= again.made.started <= again.made.finished
    assert made(again).startswith(f"Tables made by `{again.made.command}` at commit")
    assert "2 sweep runs 0 were simulated by it and 2 reused" in made(again)
    assert again.made.other_code == 0 and "other code" not in made(again)
    results = tmp_path / "sweeps" / "demo_quick" / "results"
    older = sorted(results.glob("*.parquet"))[0]  # a row as other sources left it
    pd.read_parquet(older).assign(code="skyflock 0.1.0, sources 0").to_parquet(older, index=False)
    stale = recorded("demo", demo)(tmp_path, quick=True)
    assert (stale.made.simulated, stale.made.reused, stale.made.other_code) == (0, 2, 1)
    assert "2 reused from an earlier run's sweep store, 1 of them computed by other code" in (
        made(stale))  # fmt: skip
    RERUN_STALE["on"] = True
    try:
        fresh = recorded("demo", demo)(tmp_path, quick=True)
    finally:
        RERUN_STALE["on"] = False
    assert (fresh.made.simulated, fresh.made.reused, fresh.made.other_code) == (1, 1, 0)

    def broken(out, quick=False, workers=None, scheduler=None):
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        recorded("demo", broken)(tmp_path, quick=True)
    assert read_provenance(tmp_path, "demo") is None  # an interrupted run's tables have none


@pytest.mark.slow
def test_weights_experiment_iterates_against_random_search_and_re_evaluates(tmp_path):
    from skyflock.experiments import weights

    result = REGISTRY["weights"].run(tmp_path, quick=True, workers=WORKERS)
    table = pd.read_csv(result.data["evaluations"])
    q = weights.QUICK
    assert table.groupby("search").size().to_dict() == {s: q["budget"] for s in weights.SEARCHES}
    pso = table[table.search == "pso"]
    assert pso.generation.nunique() == q["budget"] // q["population"] >= 3  # it iterates
    assert table.alpha.between(0, 1).all() and table.beta.between(0, 1).all()
    best = pso.loc[pso.fitness.idxmax()]
    assert f"best alpha = {best.alpha:.2f}, beta = {best.beta:.2f}" in result.finding
    fresh = pd.read_csv(result.data["fresh"])
    assert fresh.groupby("point").seed_index.nunique().eq(q["fresh"]).all()
    assert set(fresh.point) == {
        "paper (0.5, 0.5)",
        "paper (0.5, 0.5), v_max = v0",
        "best of pso",
        "best of random",
        "best of pso, v_max = v0",
    }
    capped = fresh[fresh.point.str.contains("v_max = v0")]
    assert (capped.v_max_m_s == 2.0).all() and (fresh.fitness < 600).all()
    assert "best of pso minus paper (0.5, 0.5)" in result.finding
    files = sorted((tmp_path / "sweeps").rglob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in files]
    again = REGISTRY["weights"].run(tmp_path, quick=True, workers=WORKERS)  # resumes: nothing new
    assert [p.stat().st_mtime_ns for p in files] == stamps
    pd.testing.assert_frame_equal(pd.read_csv(again.data["evaluations"]), table)
    assert again.finding == result.finding


def test_the_committed_results_page_rebuilds_from_its_csv_tables_byte_for_byte():
    """`skyflock experiment report docs/results` states the findings from the committed CSV
    tables alone (no simulation) and gives the committed docs/results.md byte for byte: the
    page cannot say what its data do not."""
    from pathlib import Path

    from skyflock.experiments.report import ordered, page

    root = Path(__file__).resolve().parents[1]
    results = [REGISTRY[name].report(root / "docs" / "results", False) for name in ordered()]
    committed = (root / "docs" / "results.md").read_text()
    assert page(results, root / "docs" / "results.md", quick=False) == committed


def test_experiment_report_cli_rebuilds_a_page_and_names_a_missing_table(tmp_path):
    import shutil
    from pathlib import Path

    from typer.testing import CliRunner

    from skyflock.cli import app

    root = Path(__file__).resolve().parents[1] / "docs" / "results"
    data = tmp_path / "results"
    shutil.copytree(root, data, ignore=shutil.ignore_patterns("sweeps"))
    runner = CliRunner()
    done = runner.invoke(app, ["experiment", "report", str(data)])
    assert done.exit_code == 0, done.output
    text = (data / "results.md").read_text()
    assert text.count("## ") == len(REGISTRY) and "Made by `skyflock experiment run all`" in text
    assert text.count("Tables made ") == len(REGISTRY)  # each experiment's provenance
    (data / "fig2_runs.csv").unlink()
    failed = runner.invoke(app, ["experiment", "report", str(data)])
    assert failed.exit_code == 2 and "fig2_runs.csv" in failed.output
