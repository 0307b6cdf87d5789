"""Battery drain by the Zeng et al. 2019 power model, landing, and crash mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import quiet_single
from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.sections import VEHICLE_PRESETS, rotary_wing_constants
from skyflock.errors import ConfigError
from skyflock.metrics import summary
from skyflock.sim.energy import BATTERY, CRASH, rotor_power

ZENG = VEHICLE_PRESETS["zeng2019"]
QUAD = VEHICLE_PRESETS["quad_1kg"]


def power(v, c):
    """Zeng, Xu and Zhang 2019, Eq. 12, typed out again."""
    p0, pi, u, v0 = (
        c["profile_power"],
        c["induced_power"],
        c["tip_speed"],
        c["hover_induced_velocity"],
    )
    fus = 0.5 * c["fuselage_drag_ratio"] * c["air_density"] * c["rotor_solidity"] * c["rotor_area"]
    return (p0 * (1 + 3 * v**2 / u**2)
            + pi * math.sqrt(math.sqrt(1 + v**4 / (4 * v0**4)) - v**2 / (2 * v0**2))
            + fus * v**3)  # fmt: skip


def kernel_power(v, c):
    fus = 0.5 * c["fuselage_drag_ratio"] * c["air_density"] * c["rotor_solidity"] * c["rotor_area"]
    return rotor_power(v, c["profile_power"], c["induced_power"], c["tip_speed"],
                       c["hover_induced_velocity"], fus)  # fmt: skip


def test_power_curve_of_zeng_2019():
    assert kernel_power(0.0, ZENG) == pytest.approx(79.86 + 88.63)  # hover: P0 + P_i
    # at 10 m/s, by hand: blade 79.86 (1 + 300/14400) = 81.524; induced: V^2/(2 v0^2) = 3.0786,
    # sqrt(1 + 9.478) = 3.2370, 88.63 sqrt(0.1584) = 35.27; parasite 0.5 * 0.6 * 1.225 * 0.05 *
    # 0.503 * 1000 = 9.243
    assert kernel_power(10.0, ZENG) == pytest.approx(126.03, abs=0.02)
    speeds = np.linspace(0, 40, 40001)
    curve = np.array([kernel_power(v, ZENG) for v in speeds])
    np.testing.assert_allclose(curve, [power(v, ZENG) for v in speeds], rtol=1e-12)
    v_min = speeds[curve.argmin()]
    assert v_min == pytest.approx(10.2, abs=0.3)  # Zeng et al. Fig. 2: about 10.2 m/s
    assert 0 < v_min < 40 and curve.min() < curve[0]


def test_zeng_constants_follow_from_their_airframe():
    got = rotary_wing_constants(weight=20.0, rotor_area=0.503, tip_speed=120.0, solidity=0.05,
                                flat_plate_area=0.0151)  # fmt: skip
    assert got["profile_power"] == pytest.approx(ZENG["profile_power"], abs=0.01)
    assert got["induced_power"] == pytest.approx(ZENG["induced_power"], abs=0.01)
    assert got["hover_induced_velocity"] == pytest.approx(ZENG["hover_induced_velocity"], abs=0.005)
    assert got["fuselage_drag_ratio"] == pytest.approx(ZENG["fuselage_drag_ratio"], abs=0.001)


def _endurance(speed):
    """Closed form: usable energy times efficiency over the power at ``speed``."""
    usable = QUAD["battery_energy"] - QUAD["battery_reserve"]
    return usable * QUAD["efficiency"] / power(speed, QUAD)


def test_quad_battery_empties_at_the_documented_hover_time():
    sc = quiet_single(['vehicle.preset="quad_1kg"', "swarm.speed=0", "swarm.extent=0.001",
                       'mission.kind="target"', "mission.target=[0.0, 0.0]",
                       "noise.outer=0", "sensing.gps_noise=0", "run.duration=800"])  # fmt: skip
    traj = simulate(sc, metrics=False)
    assert traj.off_cause.values[0] == BATTERY
    assert _endurance(0.0) == pytest.approx(698.5, abs=1.0)  # documented in docs/model.md
    assert traj.off_time.values[0] == pytest.approx(_endurance(0.0), abs=0.02)
    assert not traj.active.values[-1, 0]
    assert np.all(traj.vel.values[-1] == 0.0)  # landed


def test_quad_battery_empties_at_the_documented_cruise_time():
    sc = load_scenario("tiny", ['vehicle.preset="quad_1kg"', "swarm.count=1", 'arena.shape="none"',
                                'controller.name="vicsek"', "controller.v0=10", "swarm.speed=10",
                                'swarm.heading="aligned"', "noise.outer=0", "sensing.gps_noise=0",
                                "run.duration=1100"])  # fmt: skip
    traj = simulate(sc, metrics=False)
    assert _endurance(10.0) == pytest.approx(984.4, abs=0.5)  # cruising outlasts hover
    assert traj.off_time.values[0] == pytest.approx(_endurance(10.0), abs=0.02)


def test_landed_drones_leave_the_flock_and_the_summary_counts_them():
    traj = simulate("tiny", ['vehicle.preset="quad_1kg"', "vehicle.battery_energy=30000",
                             "vehicle.battery_reserve=0", "run.duration=400"])  # fmt: skip
    assert (traj.off_cause.values == BATTERY).all()
    out = summary(traj)
    assert out["landed"] == 12 and out["active_end"] == 0
    assert out["first_landing_s"] <= out["last_landing_s"] < 400
    assert out["energy_used_mean_J"] == pytest.approx(30000, rel=1e-3)
    # intervals that start after the last landing: nobody is in anybody's range
    gone = traj.time.values - 1.0 > out["last_landing_s"]
    assert gone.sum() > 10 and (traj.neighbors_in_range.values[gone] == 0).all()


def test_crash_mode_takes_both_drones_out():
    sc = quiet_single(["swarm.count=2", 'swarm.placement="grid"', "swarm.extent=40",
                       "swarm.min_separation=1", "comms.range=0.001", 'vehicle.collisions="crash"',
                       "swarm.speed=4", "run.duration=10", "run.record_interval=0.01"])  # fmt: skip
    from skyflock.sim import run as run_module

    real_initial = run_module.initial_state

    def head_on(sc, m):  # the grid puts them side by side; aim them at each other
        st = real_initial(sc, m)
        st.pos[:] = [[-20.0, 0.3], [20.0, 0.0]]
        st.vel[:] = [[4.0, 0.0], [-4.0, 0.0]]
        st.command[:] = st.vel
        st.hist_pos[:] = st.pos
        st.hist_vel[:] = st.vel
        return st

    run_module.initial_state = head_on
    try:
        traj = simulate(sc)
    finally:
        run_module.initial_state = real_initial
    assert list(traj.off_cause.values) == [CRASH, CRASH]
    # first contact: dx = 40 - 8 t < sqrt(9 - 0.09) at the end of step k
    k = math.ceil((40.0 - math.sqrt(9 - 0.09)) / 0.08)
    np.testing.assert_allclose(traj.off_time.values, k * 0.01)
    assert int(traj.collision_events.sum()) == 1
    after = traj.time.values > k * 0.01
    assert np.all(traj.vel.values[after] == 0.0) and not traj.active.values[after].any()


def test_crashed_drones_are_nobodys_neighbour():
    traj = simulate(
        "default",
        [
            'vehicle.collisions="crash"',
            "swarm.count=60",
            "swarm.min_separation=1",
            "controller.p_rep=0",
            "run.duration=60",
        ],
    )
    crashed = traj.off_cause.values == CRASH
    assert crashed.sum() >= 2
    out = summary(traj)
    assert out["crashed"] == crashed.sum() and out["active_end"] == 60 - crashed.sum()
    # graph metrics count only active drones: the disconnected count never exceeds them
    assert (traj.n_disconnected.values <= traj.n_active.values).all()


@pytest.mark.parametrize(
    ("override", "field"),
    [("vehicle.battery_energy=-5", "vehicle.battery_energy"),
     ("vehicle.battery_reserve=-1", "vehicle.battery_reserve"),
     ("vehicle.battery_reserve=4e5", "vehicle.battery_reserve"),
     ("vehicle.efficiency=1.5", "vehicle.efficiency"),
     ('vehicle.preset="quad_2kg"', "vehicle.preset")],
)  # fmt: skip
def test_bad_energies_are_config_errors(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_scenario("default", ['vehicle.power_model="rotary_wing"', override])


def test_overview_shows_the_fleet_and_its_energy():
    from skyflock.viz.overview import overview

    traj = simulate("tiny", ['vehicle.preset="quad_1kg"', "vehicle.battery_energy=3000",
                             "vehicle.battery_reserve=0", "run.duration=40"])  # fmt: skip
    fig = overview(traj)
    fleet = next(ax for ax in fig.axes if ax.get_title() == "Fleet")
    active = fleet.get_lines()[0].get_ydata()
    assert active[0] == 12 and active[-1] == 0 and (np.diff(active) <= 0).all()
    assert any(ax.get_ylabel() == "energy (kJ)" for ax in fig.axes)
