"""Weather: presets, the toll on sensors and links, wind and gusts."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.sections import WEATHER_PRESETS
from skyflock.errors import ConfigError
from skyflock.sim import sensing, step, wind


@pytest.mark.parametrize("name", sorted(WEATHER_PRESETS))
def test_weather_presets_fill_what_is_not_given(name):
    sc = load_scenario("default", [f'weather.preset="{name}"', "weather.link_loss=0.5"])
    for key, value in WEATHER_PRESETS[name].items():
        if key != "link_loss":
            assert getattr(sc.weather, key) == value
    assert sc.weather.link_loss == 0.5  # a single field overridden on top of the preset


def test_weather_adds_sensor_and_outer_noise():
    sc = load_scenario("default", ["weather.gps_noise_extra=0.01", "weather.outer_noise_extra=0.3"])
    base = load_scenario("default")
    assert sc.gps_noise == pytest.approx(base.sensing.gps_noise + 0.01)
    assert step.params(sc).outer_gain == pytest.approx(np.sqrt(2 * (base.noise.outer + 0.3)
                                                               * sc.run.dt))  # fmt: skip
    assert sensing.params(sc).gain > sensing.params(base).gain


@pytest.mark.parametrize("loss", [0.0, 0.3])
def test_extra_link_loss_drops_that_share_of_links(loss):
    traj = simulate("default", [f"weather.link_loss={loss}", "run.duration=30"])
    pairs = traj.neighbors_in_range.values[1:].mean()
    assert pairs > 5
    assert traj.link_success.values[1:].mean() == pytest.approx(1 - loss, abs=0.01)


def test_unknown_weather_preset_is_a_config_error():
    with pytest.raises(ConfigError, match=r"weather\.preset"):
        load_scenario("default", ['weather.preset="hail"'])


HOVER = ["swarm.count=1", 'arena.shape="none"', "swarm.speed=0", "swarm.extent=0.001",
         'mission.kind="target"', "mission.target=[0.0, 0.0]", "mission.radius=100000",
         "sensing.gps_noise=0", "noise.outer=0", "comms.delay=0", "run.duration=60",
         "weather.wind_speed=10", "weather.wind_direction=0.5"]  # fmt: skip


def test_steady_wind_leaves_the_closed_form_offset_without_integral_action():
    """Hovering (v_d = 0): 0 = -v/tau + k_drag w, so v -> k_drag tau w."""
    traj = simulate("default", HOVER, metrics=False)
    sc = load_scenario("default", HOVER)
    w = 10.0 * np.array([np.cos(0.5), np.sin(0.5)])
    want = sc.vehicle.drag * sc.vehicle.tau * w
    np.testing.assert_allclose(traj.vel.values[-1, 0], want, rtol=1e-6)
    assert np.linalg.norm(want) == pytest.approx(3.0)  # 0.3 1/s * 1 s * 10 m/s


def test_integral_action_rejects_steady_wind():
    traj = simulate("default", [*HOVER, "vehicle.integral_gain=0.2", "run.duration=120"],
                    metrics=False)  # fmt: skip
    speed = np.linalg.norm(traj.vel.values[:, 0], axis=-1)
    assert speed[:20].max() > 1.0  # pushed at first
    assert speed[-1] < 1e-3  # the offset decays to 0


def test_wind_shear_follows_the_power_law():
    shear = ["weather.wind_speed=5", "weather.shear_exponent=0.14", "weather.altitude=20",
             "weather.reference_height=10"]  # fmt: skip
    sc = load_scenario("default", ["run.dims=3", "mission.target=[0.0, 0.0, 0.0]", *shear])
    p = wind.params(sc)
    out = np.empty(3)
    for z in (-10.0, 0.0, 30.0):
        wind.wind_at(p, np.array([3.0, 4.0, z]), 0.0, out)
        assert out[0] == pytest.approx(5.0 * ((20.0 + z) / 10.0) ** 0.14)
        assert out[1] == 0.0 and out[2] == 0.0


def test_dryden_scales_match_the_formulas_by_hand():
    from skyflock.sim.wind import dryden_scales

    # h = 50 m = 164.04 ft: 0.177 + 0.000823 * 164.04 = 0.31201;
    # 0.31201^0.4 = 0.62757, 0.31201^1.2 = 0.24717
    s_u, s_v, s_w, l_u, l_v, l_w = dryden_scales(50.0, 10.0)
    assert s_w == pytest.approx(1.0)
    assert s_u == s_v == pytest.approx(1.0 / 0.62757, rel=1e-4)
    assert l_u == l_v == pytest.approx(50.0 / 0.24717, rel=1e-4)
    assert l_w == 50.0
    # h = 200 m = 656.17 ft: 0.177 + 0.54003 = 0.71703; ^0.4 = 0.87542, ^1.2 = 0.67088
    s_u, _, s_w, l_u, _, l_w = dryden_scales(200.0, 7.0)
    assert s_w == pytest.approx(0.7)
    assert s_u == pytest.approx(0.7 / 0.87542, rel=1e-4)
    assert l_u == pytest.approx(200.0 / 0.67088, rel=1e-4)
    # h = 10 m = 32.81 ft: 0.177 + 0.027 = 0.20400; ^0.4 = 0.52948, ^1.2 = 0.14844
    s_u, _, _, l_u, _, _ = dryden_scales(10.0, 10.0)
    assert s_u == pytest.approx(1.0 / 0.52948, rel=1e-4)
    assert l_u == pytest.approx(10.0 / 0.14844, rel=1e-4)


def _autocorrelation(x, lags):
    x = x - x.mean()
    return np.array([np.mean(x[: x.size - k] * x[k:]) for k in lags]) / x.var()


@pytest.mark.parametrize("component", [0, 1])
def test_gust_field_has_the_dryden_variance_and_correlation(component):
    from skyflock.sim.wind import dryden_lateral, gauss_markov

    gen = np.random.default_rng(4)
    length, sigma, ds, n = 40.0, 1.7, 1.0, 2_000_000  # 50 000 correlation lengths
    make = gauss_markov if component == 0 else dryden_lateral
    g = make(gen, n, ds, length, sigma)
    assert g.var() == pytest.approx(sigma**2, rel=0.03)
    lags = np.array([10, 20, 40, 80])
    xi = lags * ds / length
    want = np.exp(-xi) if component == 0 else np.exp(-xi) * (1 - xi / 2)
    np.testing.assert_allclose(_autocorrelation(g, lags), want, atol=0.02)
    # falls to 1/e at L (u) and at 0.6275 L (v, w: exp(-x)(1 - x/2) = exp(-1))
    lag = 40 if component == 0 else 25
    assert _autocorrelation(g, [lag])[0] == pytest.approx(np.exp(-1), abs=0.02)


def test_a_hovering_drone_feels_gusts_with_the_right_spread_and_time_scale():
    """At a fixed point the frozen field passes by at U: the u-gust decorrelates in L_u / U."""
    sc = load_scenario("default", ["weather.wind_speed=8", 'weather.turbulence="dryden"',
                                   "run.duration=3000", "weather.altitude=30"])  # fmt: skip
    p = wind.params(sc)
    s_u, s_v, _, l_u, _, _ = wind.dryden_scales(30.0, 8.0)
    t = np.arange(0.0, 3000.0, 0.5)
    samples = np.empty((t.size, 2))
    for k, tk in enumerate(t):
        wind.wind_at(p, np.array([10.0, -20.0]), tk, samples[k])
    u = samples[:, 0] - 8.0
    assert u.std() == pytest.approx(s_u, rel=0.1)  # 3000 s hold ~ 200 correlation times
    assert samples[:, 1].std() == pytest.approx(s_v, rel=0.12)
    lag = round(l_u / 8.0 / 0.5)
    assert _autocorrelation(u, [lag])[0] == pytest.approx(np.exp(-1), abs=0.08)


def test_nearby_drones_feel_correlated_gusts():
    sc = load_scenario("default", ["weather.wind_speed=8", 'weather.turbulence="dryden"'])
    p = wind.params(sc)
    t = np.arange(0.0, 600.0, 0.5)

    def series(pos):
        out = np.empty((t.size, 2))
        for k, tk in enumerate(t):
            wind.wind_at(p, np.asarray(pos), tk, out[k])
        return out[:, 0]

    here = series([0.0, 0.0])
    near = np.corrcoef(here, series([5.0, 3.0]))[0, 1]
    far = np.corrcoef(here, series([2000.0, 0.0]))[0, 1]
    assert near > 0.9 and abs(far) < 0.3
