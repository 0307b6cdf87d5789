"""Tests of the configuration layer: schema, TOML loading, overrides and error messages."""

from __future__ import annotations

import math
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skyflock.config import (
    CONTROLLERS,
    SCHEMA_VERSION,
    Scenario,
    apply_overrides,
    dump_toml,
    list_presets,
    load_scenario,
    validate,
)
from skyflock.config.loader import parse_override
from skyflock.errors import ConfigError


def config_error(source="tiny", overrides=None) -> ConfigError:
    """The ConfigError raised by loading ``source`` with ``overrides``."""
    with pytest.raises(ConfigError) as info:
        load_scenario(source, overrides or [])
    return info.value


# --- errors: field, value and allowed range ------------------------------------------------

# (overrides on the `tiny` preset, field, text of the bad value, text of what is allowed)
BAD_VALUES = [
    pytest.param(["swarm.cout=3"], "swarm.cout", "got 3", "count", id="unknown-key"),
    pytest.param(["bogus.x=1"], "bogus", "{'x': 1}", "swarm, arena, sensing", id="unknown-section"),
    pytest.param(
        ["controller.foo=1"], "controller.foo", "got 1", "v_flock", id="unknown-controller-key"
    ),
    pytest.param(["swarm.count=0"], "swarm.count", "got 0", "> 0", id="count-zero"),
    pytest.param(["swarm.count=-5"], "swarm.count", "got -5", "> 0", id="count-negative"),
    pytest.param(
        ["sensing.refresh_period=0.015"],
        "sensing.refresh_period",
        "got 0.015",
        "whole multiple of run.dt = 0.01",
        id="refresh-not-whole-steps",
    ),
    pytest.param(
        ["comms.delay=0.015"],
        "comms.delay",
        "got 0.015",
        "whole multiple of run.dt = 0.01",
        id="delay-not-whole-steps",
    ),
    pytest.param(
        ["run.record_interval=0.015"],
        "run.record_interval",
        "got 0.015",
        "whole multiple of run.dt = 0.01",
        id="record-interval-not-whole-steps",
    ),
    pytest.param(
        ["run.dt=0.02", "comms.delay=0.05"],
        "comms.delay",
        "got 0.05",
        "whole multiple of run.dt = 0.02",
        id="delay-not-whole-steps-of-other-dt",
    ),
    pytest.param(
        ["run.record_interval=3"],
        "run.duration",
        "got 20.0",
        "whole multiple of run.record_interval = 3.0",
        id="duration-not-whole-records",
    ),
    pytest.param(
        ["sensing.refresh_period=1e-9"],
        "sensing.refresh_period",
        "got 1e-09",
        "at least one",
        id="refresh-zero-steps",
    ),
    pytest.param(["comms.delay=30"], "comms.delay", "got 30", "<= run.duration", id="delay-long"),
    pytest.param(
        ["run.dt=0.5", "vehicle.tau=0.2", "sensing.refresh_period=0.5", "comms.delay=0"],
        "run.dt",
        "got 0.5",
        "<= vehicle.tau = 0.2",
        id="dt-above-tau",
    ),
    pytest.param(
        ["sensing.gps_damping=15"], "sensing.gps_damping", "got 15", "stable", id="gps-unstable"
    ),
    pytest.param(["noise.outer=nan"], "noise.outer", "got nan", "finite", id="outer-nan"),
    pytest.param(["vehicle.tau=inf"], "vehicle.tau", "got inf", "finite", id="tau-inf"),
    pytest.param(["comms.range=-inf"], "comms.range", "got -inf", "finite", id="range-minus-inf"),
    pytest.param(["comms.range=0"], "comms.range", "got 0", "> 0", id="range-zero"),
    pytest.param(["comms.range=-3.5"], "comms.range", "got -3.5", "> 0", id="range-negative"),
    pytest.param(
        ["arena.size=50"],
        "arena.size",
        "got 50",
        ">= swarm.extent = 80.0",
        id="square-arena-smaller-than-placement",
    ),
    pytest.param(
        ["arena.shape='circle'", "arena.size=100"],
        "arena.size",
        "got 100",
        ">= 113.137",
        id="circle-arena-smaller-than-square-diagonal",
    ),
    pytest.param(
        ['controller.name="foo"'], "controller.name", "got 'foo'", "vasarhelyi", id="controller"
    ),
]


@pytest.mark.parametrize(("overrides", "field", "value", "allowed"), BAD_VALUES)
def test_bad_value_names_field_value_and_allowed(overrides, field, value, allowed):
    err = config_error("tiny", overrides)
    msg = str(err)
    assert err.field == field
    assert msg.startswith(f"{field}: ")
    assert value in msg
    assert allowed in msg
    assert "\n" not in msg


def test_unknown_key_lists_the_known_keys_of_its_section():
    err = config_error("tiny", ["swarm.cout=3"])
    assert err.value == 3
    assert "known keys" in err.allowed
    assert set(err.allowed.split(": ", 1)[1].split(", ")) == {
        "count",
        "placement",
        "extent",
        "min_separation",
        "speed",
        "heading",
    }


def test_count_error_gives_range_and_description():
    err = config_error("tiny", ["swarm.count=0"])
    assert err.value == 0
    assert "int > 0 and <= 10000000" in err.allowed
    assert "Number of drones" in err.allowed


@pytest.mark.parametrize(
    ("override", "field"),
    [("noise.outer=nan", "noise.outer"), ("vehicle.tau=inf", "vehicle.tau")],
)
def test_non_finite_value_is_kept_in_error(override, field):
    err = config_error("tiny", [override])
    assert err.field == field
    assert isinstance(err.value, float)
    assert not math.isfinite(err.value)


def test_circle_arena_just_big_enough_is_accepted():
    diagonal = 80.0 * math.sqrt(2)
    sc = load_scenario("tiny", ["arena.shape='circle'", f"arena.size={diagonal + 1e-6}"])
    assert sc.arena.shape == "circle"
    err = config_error("tiny", ["arena.shape='circle'", f"arena.size={diagonal - 0.01}"])
    assert err.field == "arena.size"


def test_disc_placement_fits_circle_of_its_diameter():
    sc = load_scenario("tiny", ["swarm.placement=disc", "arena.shape=circle", "arena.size=80.0"])
    assert sc.swarm.placement == "disc"
    assert sc.arena.size == 80.0


def test_square_arena_equal_to_extent_is_accepted():
    assert load_scenario("tiny", ["arena.size=80.0"]).arena.size == 80.0


def test_non_toml_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("this is [[ not = = toml\n\x01 at all ]]\n[swarm\ncount 3\n")
    err = config_error(path)
    assert err.field == "scenario"
    assert str(path) in str(err)
    assert "TOML" in str(err)
    assert "\n" not in str(err)


def test_binary_garbage_file(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00\x9c garbage \x80\x81")
    err = config_error(path)
    assert err.field == "scenario"


def test_bad_value_in_a_toml_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("version = 1\n[swarm]\ncount = 0\n")
    err = config_error(path)
    assert err.field == "swarm.count"
    assert "got 0" in str(err)


@pytest.mark.parametrize("name", ["missing.toml", "sub/dir/missing.toml"])
def test_missing_file(tmp_path, name):
    path = tmp_path / name
    err = config_error(path)
    assert err.field == "scenario"
    assert str(path) in str(err)
    assert "existing TOML file" in err.allowed


def test_directory_is_not_a_scenario(tmp_path):
    err = config_error(tmp_path)
    assert err.field == "scenario"


def test_unknown_preset():
    err = config_error("no-such-preset")
    assert err.field == "scenario"
    assert "got 'no-such-preset'" in str(err)
    for name in ("default", "free", "tiny"):
        assert name in err.allowed


@pytest.mark.parametrize("item", ["swarm.count", "count=3", ".count=3", "swarm..count=3"])
def test_malformed_override(item):
    err = config_error("tiny", [item])
    assert err.field == "--set"
    assert "section.key=value" in err.allowed


def test_override_into_a_value_is_an_error():
    err = config_error("tiny", ["swarm.count.x=3"])
    assert err.field == "swarm.count.x"
    assert "not a section" in err.allowed


# --- whole numbers of steps: property test ---------------------------------------------------

DTS = st.sampled_from([0.01, 0.005, 0.02])


@settings(max_examples=60, deadline=None)
@given(dt=DTS, k_refresh=st.integers(1, 500), k_delay=st.integers(0, 500))
def test_whole_multiples_of_dt_validate(dt, k_refresh, k_delay):
    sc = validate(
        {
            "run": {"dt": dt},
            "sensing": {"refresh_period": k_refresh * dt},
            "comms": {"delay": k_delay * dt},
        }
    )
    assert sc.run.dt == dt
    assert round(sc.sensing.refresh_period / dt) == k_refresh
    assert round(sc.comms.delay / dt) == k_delay
    assert sc.steps == round(600.0 / dt)


@settings(max_examples=60, deadline=None)
@given(
    dt=DTS,
    k=st.integers(1, 500),
    field=st.sampled_from(["sensing.refresh_period", "comms.delay", "run.record_interval"]),
)
def test_non_multiple_of_dt_is_rejected(dt, k, field):
    section, key = field.split(".")
    value = (k + 0.37) * dt
    data: dict = {"run": {"dt": dt}}
    data.setdefault(section, {})[key] = value
    with pytest.raises(ConfigError) as info:
        validate(data)
    assert info.value.field == field
    assert info.value.value == value
    assert f"whole multiple of run.dt = {dt}" in str(info.value)


@pytest.mark.parametrize(
    "overrides",
    [
        ["run.duration=10000.005"],
        ["run.dt=0.001", "run.duration=1000.0005"],
    ],
)
def test_half_step_off_is_rejected_for_long_runs(overrides):
    err = config_error("tiny", overrides)
    assert err.field == "run.duration"


# --- positive tests ------------------------------------------------------------------------


def test_presets_are_listed_with_descriptions():
    presets = list_presets()
    assert {"default", "free", "tiny"} <= set(presets)
    assert "__init__" not in presets
    for name, text in presets.items():
        assert text, name
        assert not text.startswith("#")


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_every_preset_validates(name):
    sc = load_scenario(name)
    assert isinstance(sc, Scenario)
    assert sc.version == SCHEMA_VERSION
    assert sc.controller.name in CONTROLLERS


def test_tiny_preset_values():
    sc = load_scenario("tiny")
    assert sc.swarm.count == 12
    assert sc.run.duration == 20.0
    assert sc.arena.shape == "square"
    assert sc.arena.size == 200.0


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_dump_toml_round_trips_presets(name):
    sc = load_scenario(name)
    back = validate(tomllib.loads(dump_toml(sc)))
    assert back == sc


def test_dump_toml_round_trips_non_default_values():
    sc = load_scenario(
        "tiny",
        [
            "run.seed=42",
            "swarm.placement=disc",
            "mission.kind=target",
            "mission.target=[10.5, -3.0]",
            "comms.link=lossy",
            "comms.delay=0.5",
            "run.dims=2",
        ],
    )
    back = validate(tomllib.loads(dump_toml(sc)))
    assert back == sc
    assert back.mission.target == (10.5, -3.0)


def test_dump_toml_round_trips_controller_parameters():
    sc = load_scenario("tiny", ["controller.v_flock=3.0", "controller.speed_limit=normalize"])
    assert sc.controller.v_flock == 3.0
    data = tomllib.loads(dump_toml(sc))
    assert data["controller"]["v_flock"] == 3.0
    assert validate(data) == sc


def test_default_scenario_round_trips():
    sc = Scenario()
    assert validate(tomllib.loads(dump_toml(sc))) == sc
    assert validate({}) == sc


@pytest.mark.parametrize(
    ("item", "keys", "value"),
    [
        ("run.seed=3", ["run", "seed"], 3),
        ("noise.outer=0.5", ["noise", "outer"], 0.5),
        ("a.b=1e3", ["a", "b"], 1000.0),
        ("swarm.placement=disc", ["swarm", "placement"], "disc"),
        ('swarm.placement="disc"', ["swarm", "placement"], "disc"),
        ("swarm.placement='disc'", ["swarm", "placement"], "disc"),
        ("a.b=true", ["a", "b"], True),
        ("a.b=false", ["a", "b"], False),
        ("a.b.c=[1, 2]", ["a", "b", "c"], [1, 2]),
        (" run.seed = 7 ", ["run", "seed"], 7),
        ("a.b=x=y", ["a", "b"], "x=y"),
    ],
)
def test_parse_override(item, keys, value):
    got_keys, got = parse_override(item)
    assert got_keys == keys
    assert got == value
    assert type(got) is type(value)


def test_parse_override_reads_nan_and_inf():
    assert math.isnan(parse_override("a.b=nan")[1])
    assert parse_override("a.b=inf")[1] == math.inf
    assert parse_override("a.b=-inf")[1] == -math.inf


def test_overrides_set_typed_values():
    sc = load_scenario(
        "tiny", ["run.seed=3", "swarm.count=7", "noise.outer=0.5", "swarm.heading=aligned"]
    )
    assert sc.run.seed == 3
    assert type(sc.run.seed) is int
    assert sc.swarm.count == 7
    assert sc.noise.outer == 0.5
    assert sc.swarm.heading == "aligned"


def test_later_override_wins():
    assert load_scenario("tiny", ["run.seed=1", "run.seed=2"]).run.seed == 2


def test_apply_overrides_does_not_mutate_input():
    data = {"swarm": {"count": 5}}
    out = apply_overrides(data, ["swarm.count=9", "run.seed=4"])
    assert data == {"swarm": {"count": 5}}
    assert out == {"swarm": {"count": 9}, "run": {"seed": 4}}


def test_steps_is_duration_over_dt():
    sc = Scenario()
    assert sc.steps == round(sc.run.duration / sc.run.dt)
    assert sc.steps == 60_000
    assert load_scenario("tiny").steps == 2_000
    assert load_scenario("tiny", ["run.dt=0.005"]).steps == 4_000


def test_scenario_is_frozen():
    sc = Scenario()
    with pytest.raises(ValueError):
        sc.swarm.count = 3  # type: ignore[misc]


def test_load_scenario_from_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(dump_toml(load_scenario("tiny", ["run.seed=11"])))
    assert load_scenario(path).run.seed == 11
    assert load_scenario(str(path), ["run.seed=12"]).run.seed == 12


def test_an_inline_table_replaces_a_whole_section():
    """Swapping the controller of a preset drops the old controller's keys."""
    sc = load_scenario("paper", ['controller={name = "olfati_saber", c1 = 1.0}',
                                 "controller.c2=0.5"])  # fmt: skip
    assert sc.controller.name == "olfati_saber"
    assert (sc.controller.c1, sc.controller.c2) == (1.0, 0.5)
    assert sc.controller.a == 5.0  # the new controller's own default
    err = config_error("paper", ['controller.name="olfati_saber"'])  # keeps viragh keys
    assert err.field.startswith("controller.") and "known keys" in err.allowed


def test_random_waypoint_start_needs_run_dims_coordinates():
    base = ['mission.kind="random_waypoint"', "mission.start=[1.0, 2.0, 3.0]"]
    err = config_error("tiny", base)
    assert err.field == "mission.start"
    sc = load_scenario("tiny", [*base[:1], "mission.start=[1.0, 2.0]"])
    assert sc.mission.start == (1.0, 2.0)
