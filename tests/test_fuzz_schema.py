"""Scenarios drawn from the whole schema (``skyflock.config.strategies``): every valid one
runs, every invalid one is refused naming its field.

- Invalid: ``validate`` raises a ConfigError whose field is a real path of the schema, and
  ``skyflock run FILE`` prints exactly that one line and exits with code 2. A valid scenario
  with one field put out of its range or choices is refused naming that field.
- Valid: the scenario, made cheap by ``strategies.capped`` (at most 12 drones, a few
  refreshes), still validates, runs, keeps every position and velocity finite, and its
  summary has no NaN where the value is defined (:func:`undefined`).

Compiling: each controller and set of optional stages is its own numba variant (20-30 s
cold). The run test only runs scenarios whose variant (:func:`variant`) is one that
tests/test_regression_digests.py compiles anyway; ``benchmarks/fuzz_schema.py`` runs every
variant with a larger budget.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel
from typer.testing import CliRunner

from skyflock.cli import app
from skyflock.config import CONTROLLERS, Scenario, dump_toml, load_scenario, validate
from skyflock.config.rules import bounds
from skyflock.config.strategies import capped, scenarios
from skyflock.errors import ConfigError
from test_regression_digests import SCENARIOS

runner = CliRunner()


# --- shared with benchmarks/fuzz_schema.py -------------------------------------------------


def model_at(path: list[str], data: dict) -> type[BaseModel] | None:
    """The model a dotted path (without its last part) leads to, with data's controller."""
    model: type[BaseModel] = Scenario
    for part in path:
        if model is Scenario and part == "controller":
            name = (data.get("controller") or {}).get("name", "vasarhelyi")
            model = CONTROLLERS.get(name) if isinstance(name, str) else None
        else:
            info = model.model_fields.get(part)
            inner = info and next((a for a in _args(info.annotation) if isinstance(a, type)
                                   and issubclass(a, BaseModel)), None)  # fmt: skip
            model = inner
        if model is None:
            return None
    return model


def _args(annotation) -> list:
    """The annotation and the types inside it (tuple[Obstacle, ...] -> Obstacle)."""
    out, todo = [], [annotation]
    while todo:
        a = todo.pop()
        out.append(a)
        todo.extend(getattr(a, "__args__", ()))
    return out


def names_a_field(field: str, data: dict) -> bool:
    """True if ``field`` (``arena.obstacles.radius``, ``weather``, ``scenario``) is a path of
    the schema, or the unknown key that the data holds."""
    parts = field.replace("]", "").replace("[", ".").split(".")
    parts = [p for p in parts if not p.isdigit()]
    if field == "scenario" or (len(parts) == 1 and parts[0] in data):
        return True
    model = model_at(parts[:-1], data)
    if model is None:
        return False
    return parts[-1] in model.model_fields or _holds_key(data, parts)


def _holds_key(data: dict, parts: list[str]) -> bool:
    node = data
    for part in parts:
        if isinstance(node, list):
            node = next((n for n in node if isinstance(n, dict) and part in n), None)
            node = node[part] if node is not None else None
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return False
    return True


def check_rejected(data: dict, error: ConfigError, tmp: Path) -> None:
    """The error names a field, and ``skyflock run FILE`` prints it as its one line, exit 2."""
    assert names_a_field(error.field, data), (error.field, data)
    path = tmp / "scenario.toml"
    path.write_text(tomli_w.dumps(data))
    result = runner.invoke(app, ["run", str(path), "--quiet", "--out", str(tmp / "out")],
                           env={"SKYFLOCK_DEBUG": None})  # fmt: skip
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert lines == [f"error: {validate_error(tomllib.loads(path.read_text()))}"], lines


def validate_error(data: dict) -> ConfigError:
    try:
        validate(data)
    except ConfigError as exc:
        return exc
    raise AssertionError("valid")


def undefined(traj, sc: Scenario) -> set[str]:
    """The summary values that may be NaN for this run, each because it has no sample:

    - phi_vel, v_a, phi_wall, phi_coll, tracking_error_m, off_target_share: no active drone
      in the steady window (the last third of the run);
    - phi_corr: no record of the window with two active drones that move (a zero velocity
      has no direction);
    - nn_mean, min_distance (min_distance_run: over the run): no two active drones within
      comms.range of each other at a record; phi_corr_cluster: no cluster (drones linked by
      such pairs) with two moving drones;
    - relative_connectivity, velocity_mismatch_m2_s2, deviation_energy (Olfati-Saber family):
      fewer than two active drones at every record of the window;
    - neighbors_in_range: no record interval of the window with an active drone (the
      record at t = 0 has no interval); link_success: no pair in range in the window
      (neighbors_in_range = 0); link_age_mean_s: no neighbour in any view (neighbors_used = 0);
    - fitness, F_speed: the controller has no preferred speed v_flock;
    - time_to_target_s, centroid_arrival_s: not reached; first_landing_s, last_landing_s:
      no drone landed; centroid_distance_end_m: no active drone at the end;
    - obstacle_clearance_min_m: no active drone in the run.
    Every other value, and any value added later, must be a number.
    """
    from skyflock.metrics.summary import steady_window

    window = steady_window(traj)
    n_w = window.active.values.sum(axis=1)
    some, pairs = bool((n_w >= 1).any()), bool((n_w >= 2).any())
    moving = window.active.values & (np.abs(window.vel.values).sum(axis=-1) > 0)
    near_w, near_run = _near(window, sc).any(), _near(traj, sc).any()
    out = set()
    if not some:
        out |= {"phi_vel", "v_a", "phi_wall", "phi_coll", "tracking_error_m", "off_target_share"}
    if not (moving.sum(axis=1) >= 2).any():
        out.add("phi_corr")
    if not pairs:
        out |= {"relative_connectivity", "velocity_mismatch_m2_s2",
                "deviation_energy"}  # fmt: skip
    if not near_w:
        out |= {"nn_mean", "min_distance"}
    if not _moving_pair_in_a_cluster(_near(window, sc), moving):
        out.add("phi_corr_cluster")
    if not near_run:
        out.add("min_distance_run")
    if not (window.time.values > 0).any() or not some:
        out.add("neighbors_in_range")
    if not (np.nan_to_num(window.neighbors_in_range.values) > 0).any():
        out.add("link_success")
    if not (np.nan_to_num(window.neighbors_used.values) > 0).any():
        out.add("link_age_mean_s")
    if not hasattr(sc.controller, "v_flock"):
        out |= {"fitness", "F_speed"}
    out |= {"time_to_target_s", "centroid_arrival_s", "first_landing_s", "last_landing_s"}
    if not traj.active.values[-1].any():
        out.add("centroid_distance_end_m")
    if not traj.active.values.any():
        out.add("obstacle_clearance_min_m")
    return out


def _near(traj, sc: Scenario) -> np.ndarray:
    """(T, N, N): active drones i != j within comms.range at each record (minimum image)."""
    pos, act = traj.pos.values, traj.active.values
    d = pos[:, :, None, :] - pos[:, None, :, :]
    if sc.arena.period:
        d[..., :2] -= sc.arena.period * np.round(d[..., :2] / sc.arena.period)
    close = np.linalg.norm(d, axis=-1) <= sc.comms.range
    both = act[:, :, None] & act[:, None, :] & ~np.eye(act.shape[1], dtype=bool)
    return close & both


def _moving_pair_in_a_cluster(near: np.ndarray, moving: np.ndarray) -> bool:
    """True if at some record two moving drones are connected through ``near`` links."""
    for links, move in zip(near, moving, strict=True):
        reach = links | np.eye(links.shape[0], dtype=bool)
        for _ in range(links.shape[0]):  # transitive closure: N rounds of reach @ reach
            reach = reach | (reach.astype(np.int64) @ reach.astype(np.int64) > 0)
        both = reach & move[:, None] & move[None, :] & ~np.eye(links.shape[0], dtype=bool)
        if both.any():
            return True
    return False


def check_run(sc: Scenario) -> dict[str, float] | None:
    """Run ``sc``; positions and velocities finite, no NaN in its summary where defined.

    None: refused when the run starts, by the rules checked only then (docs/configuration.md:
    the placement must fit ``swarm.min_separation``; the recording must fit in memory)."""
    from skyflock.api import simulate
    from skyflock.metrics import summary

    try:
        traj = simulate(sc)
    except ConfigError as exc:
        assert names_a_field(exc.field, sc.model_dump(mode="json")), str(exc)
        return None
    assert np.isfinite(traj.pos.values).all() and np.isfinite(traj.vel.values).all()
    values = summary(traj)
    allowed = undefined(traj, sc)
    nan = sorted(k for k, v in values.items() if isinstance(v, float) and math.isnan(v))
    assert not set(nan) - allowed, f"NaN where defined: {sorted(set(nan) - allowed)}"
    return values


def variant(sc: Scenario) -> tuple[str, str]:
    """What selects the compiled loop: the controller and the numba types of the stages'
    parameter tuples (an off stage is None)."""
    import numba

    from skyflock.sim.step import build_model

    return sc.controller.name, str(numba.typeof(build_model(sc)))


# --- invalid scenarios are refused naming their field ---------------------------------------


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=scenarios())
def test_drawn_scenarios_are_valid_or_refused_naming_a_field(data, tmp_path_factory):
    try:
        sc = validate(data)
    except ConfigError as exc:
        check_rejected(data, exc, tmp_path_factory.mktemp("bad"))
        return
    assert validate(tomllib.loads(dump_toml(sc))) == sc  # a valid scenario round-trips


def out_of_range(info) -> list:
    """Values the field refuses: past each of its bounds, off its choices, of another type."""
    lo = [(limit if sym == ">" else limit - 1) for sym, limit in bounds(info) if ">" in sym]
    hi = [(limit if sym == "<" else limit + 1) for sym, limit in bounds(info) if "<" in sym]
    return [*lo, *hi, "not-a-choice" if "Literal" in str(info.annotation) else {"a": 1}]


@st.composite
def mutated(draw):
    """(raw table with one field broken, that field's dotted path)."""
    data = draw(scenarios())
    try:
        validate(data)
    except ConfigError:
        assume(False)
    sections = [k for k, v in Scenario.model_fields.items() if k != "version"]
    section = draw(st.sampled_from(sections))
    table = dict(data.get(section) or {})
    if section == "controller":
        table.setdefault("name", "vasarhelyi")
    model = model_at([section], {"controller": table})
    names = [k for k, v in model.model_fields.items() if k not in ("name", "module")
             and "BaseModel" not in str(v.annotation)]  # fmt: skip
    field = draw(st.sampled_from(names))
    table[field] = draw(st.sampled_from(out_of_range(model.model_fields[field])))
    return {**data, section: table}, f"{section}.{field}"


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])  # fmt: skip
@given(case=mutated())
def test_a_field_out_of_range_is_named(case, tmp_path_factory):
    data, field = case
    error = validate_error(data)
    assert error.field == field, (str(error), field)
    check_rejected(data, error, tmp_path_factory.mktemp("bad"))


# --- valid scenarios run ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def compiled() -> dict[tuple[str, str], dict]:
    """Variant -> table of a scenario in it, for the variants the digests test compiles."""
    out = {}
    for preset, overrides, _threads in SCENARIOS.values():
        sc = load_scenario(preset, overrides)
        if sc.swarm.count < 2000:  # the threaded refresh is a variant of its own
            out.setdefault(variant(sc), sc.model_dump(mode="json"))
    return out


@st.composite
def runnable(draw, compiled: dict):
    """A compiled scenario with values drawn from the schema laid over it, capped."""
    base = draw(st.sampled_from(sorted(compiled.items())))[1]
    over = draw(scenarios())
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for name, table in over.items():
        if name == "controller" and table.get("name") != base["controller"]["name"]:
            continue
        if isinstance(table, dict) and isinstance(data.get(name), dict):
            data[name].update(table)
    try:
        sc = validate(capped(validate(data).model_dump(mode="json")))
    except ConfigError:
        assume(False)
    assume(variant(sc) in compiled)
    return sc


def test_capped_keeps_a_valid_scenario_valid_and_small():
    sc = load_scenario("default", ["comms.delay=50", "sensing.refresh_period=0.5",
                                   "run.record_interval=5", "swarm.count=1000"])  # fmt: skip
    small = validate(capped(sc.model_dump(mode="json")))
    assert small.swarm.count == 12 and small.steps <= 2500
    assert small.comms.delay >= 1.0 and small.run.duration >= small.comms.delay


def test_valid_scenarios_run_finite(compiled):
    lenient = [HealthCheck.too_slow, HealthCheck.filter_too_much]

    @settings(max_examples=20, deadline=None, database=None, suppress_health_check=lenient)
    @given(sc=runnable(compiled))
    def run(sc):
        check_run(sc)

    run()


@pytest.mark.parametrize(("data", "field"), [
    ({"run": {"dt": 5e-324}}, "run.dt"),  # was an OverflowError (a traceback) in the rules
    ({"run": {"dt": 1e-6, "duration": 1e308}}, "run.duration"),  # duration / dt overflows
    ({"arena": {"obstacles": [{"centre": [0, 0], "radius": -1}]}}, "arena.obstacles.radius"),
    # no faulty drone, a 3-D fault in 2-D: passed, then a ValueError building the fault arrays
    ({"faults": {"additive": [0.0, 0.0, 0.0]}}, "faults.additive"),
    # benchmarks/fuzz_schema.py: each passed validation, then failed in the simulator
    ({"sensing": {"gps_damping": 5e-324}}, "sensing.gps_damping"),  # LinAlgError (Cholesky)
    ({"sensing": {"gps_spring": 5e-324}}, "sensing.gps_spring"),  # LinAlgError (Cholesky)
    ({"comms": {"interference_cutoff": 1e-323}}, "comms.interference_cutoff"),  # 1 / 0
    ({"comms": {"noise_floor": "-4000 dBm"}}, "comms.noise_floor"),  # 0 W, 1 / 0
    ({"comms": {"tx_power": "4000 dBm"}}, "comms.tx_power"),  # an OverflowError traceback
    ({"sensing": {"gps_noise": 5e-324}}, "sensing.gps_noise"),  # LinAlgError (Cholesky)
])  # fmt: skip
def test_found_by_fuzzing(data, field):
    """Scenarios the fuzzing found that raised something other than a ConfigError, or an
    error without the field's range."""
    error = validate_error(data)
    assert error.field == field
    assert "Input should" not in error.allowed  # pydantic's words: the range was not found
