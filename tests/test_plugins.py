"""Outside controllers: loading (file, module, entry point), permission, bad plugins, caching,
and the example of docs/controllers.md."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from skyflock import plugins, simulate
from skyflock.config import load_scenario
from skyflock.errors import ConfigError
from skyflock.metrics import summary
from skyflock.sim.controllers import registry
from skyflock.testing import check_equivariance, check_reference

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cucker_smale.py"
GOOD = """
from typing import Literal
from skyflock.extend import ControllerConfig, Field, compiled


class Params(ControllerConfig):
    name: Literal["{name}"] = "{name}"
    speed: float = Field(2.0, ge=0, description="Cruise speed, in m/s.")


@compiled
def kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    for a in range(own_pos.shape[0]):
        out[a] = {body}
"""


@pytest.fixture(autouse=True)
def no_permissions(monkeypatch):
    """Every test starts with nothing allowed (the environment carries the permission)."""
    monkeypatch.delenv(plugins.ENV, raising=False)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(text))
    return path


def scenario_with(path: Path, *extra: str):
    return load_scenario("tiny", [f'controller={{module = "{path}"}}', "run.duration=4", *extra])


def test_a_scenario_never_imports_code_by_itself(tmp_path):
    path = write(tmp_path, "quiet", GOOD.format(name="quiet", body="params[0]"))
    with pytest.raises(ConfigError) as err:
        scenario_with(path)
    assert err.value.field == "controller.module"
    assert f"--plugin {path}" in err.value.allowed
    plugins.allow(str(path))
    assert scenario_with(path).controller.name == "quiet"


def test_the_example_runs_in_the_time_loop_and_is_cached(tmp_path):
    plugins.allow(str(EXAMPLE))
    sc = load_scenario("free", [f'controller={{module = "{EXAMPLE}"}}', "run.duration=60"])
    assert sc.controller.name == "cucker_smale" and sc.controller.coupling == 1.0
    s = summary(simulate(sc))
    assert s["collision_events_total"] == 0 and s["n_clusters"] == pytest.approx(1.0)
    assert list(EXAMPLE.parent.glob("__pycache__/cucker_smale.kernel-*.nbi"))  # numba's cache
    entry = registry.get("cucker_smale", str(EXAMPLE))
    assert entry.advance.py_func.__module__ == "skyflock.sim.controllers.registry"


def cucker_smale_reference(params):
    k_, r0, beta, r_rep, p_rep, v_seek, c_seek, v_max = params

    def ref(q, p, nq, nv, mission):
        out = p.copy()
        for x, v in zip(nq, nv, strict=True):
            r = np.linalg.norm(x - q)
            out += k_ / (1 + (r / r0) ** 2) ** beta * (v - p) / (len(nq) + 1)
            if 0 < r < r_rep:
                out += p_rep * (r_rep - r) * (q - x) / r
        if mission[0] == 1.0:
            gap = mission[3 : 3 + len(q)] - q
            dist = np.linalg.norm(gap)
            lo, width = mission[1], mission[2]
            s = 0.0 if dist <= lo else 1.0 if dist >= lo + width else 0.5 * (
                1 - np.cos(np.pi * (dist - lo) / width))  # fmt: skip
            out += c_seek * (v_seek * s * gap / dist - p)
        speed = np.linalg.norm(out)
        return out * v_max / speed if speed > v_max else out

    return ref


def test_the_example_passes_the_equivariance_and_reference_helpers():
    plugins.allow(str(EXAMPLE))
    module = plugins.load(str(EXAMPLE))
    params = registry.default_pack(module.Params())
    check_equivariance(module.kernel, params)
    check_reference(module.kernel, cucker_smale_reference(params), params)
    with pytest.raises(AssertionError):  # the helper can fail: another law is not this one
        check_reference(module.kernel, cucker_smale_reference(params * 1.1), params)


@pytest.mark.parametrize(
    "text,field,allowed",
    [
        ("x = 1\n", ": Params", "ControllerConfig"),
        (GOOD.split("@compiled")[0], ": kernel", "a numba kernel"),
        (GOOD.format(name="n", body="1.0").replace("ctx, out", "out"), "kernel kernel",
         "the 10 arguments"),
        (GOOD.format(name="n", body="1.0").replace("ctx, out", "out, ctx"), "kernel kernel",
         "named and ordered"),
        (GOOD.format(name="n", body="1.0").replace('"Cruise speed, in m/s."', '"Cruise speed."'),
         "Params.speed", "states the unit"),
        ("raise RuntimeError('boom')\n", "controller.module", "RuntimeError: boom"),
        (GOOD.format(name="n", body="params.undefined_thing"), "kernel kernel",
         "does not compile"),
        (GOOD.format(name="n", body="1.0") + "        return 1.0\n", "kernel kernel",
         "returns nothing"),
        (GOOD.format(name="n", body="1.0").replace("range(own_pos.shape[0])", "range(1)"),
         "kernel kernel", "all D components"),
        (GOOD.format(name="n", body="np.sqrt(params[0])"), "kernel kernel",
         "NameError: name 'np' is not defined"),  # numba's reason, in the one line
        (GOOD.format(name="n", body="1.0").replace('name: Literal["n"] = "n"', ""),
         ": Params.name", "a default naming the controller"),
        (GOOD.format(name="vasarhelyi", body="1.0"), ": Params.name", "not a built-in"),
        (GOOD.format(name="n", body="1.0").replace('"Cruise speed, in m/s."',
                                                   '"How much to mix in neighbours."'),
         "Params.speed", "states the unit"),
    ],
)  # fmt: skip
def test_bad_plugins_get_one_clear_error(tmp_path, text, field, allowed):
    path = write(tmp_path, f"bad_{abs(hash(text)) % 10**8}", text)
    plugins.allow(str(path))
    with pytest.raises(ConfigError) as err:
        simulate(scenario_with(path), metrics=False)
    assert field in err.value.field, err.value
    assert allowed in str(err.value), err.value
    assert str(path) in str(err.value), err.value  # every plugin error names its file
    if "compile" in allowed:  # names the file and the function, no numba traceback
        assert str(path) in err.value.field and "--debug" in err.value.allowed


def test_an_unknown_key_lists_the_plugins_own_keys(tmp_path):
    path = write(tmp_path, "keys", GOOD.format(name="keys", body="params[0]"))
    plugins.allow(str(path))
    with pytest.raises(ConfigError) as err:
        scenario_with(path, f'controller={{module = "{path}", sped = 1.0}}')
    assert err.value.field == "controller.sped"
    assert "speed" in err.value.allowed and "v_flock" not in err.value.allowed, err.value


@pytest.mark.parametrize(
    "text,ok",
    [("Speed, in m/s.", True), ("Distance (m).", True), ("Speed [m/s].", True),
     ("Radius, m", True), ("Gain, in 1/s.", True), ("Noise, in m^2/s^3.", True),
     ("Weight, in [0, 1].", True), ("Gain (dimensionless).", True), ("Drones, a count.", True),
     ("How much to mix in neighbours.", False), ("Speed.", False), ("in the flock", False)],
)  # fmt: skip
def test_units_are_read_in_their_common_written_forms(text, ok):
    from skyflock.config.controllers import states_unit

    assert states_unit(text) is ok


def test_every_built_in_parameter_states_its_unit():
    from skyflock.config.controllers import CONTROLLERS, check_units

    for name, model in CONTROLLERS.items():
        check_units(model, name)


def test_an_edited_plugin_gets_a_new_compiled_loop(tmp_path):
    path = write(tmp_path, "edited", GOOD.format(name="edited", body="params[0]"))
    first = registry.ident_of("edited", _exec(path))
    path.write_text(path.read_text().replace("params[0]", "2.0 * params[0]"))
    assert registry.ident_of("edited", _exec(path)) != first


def _exec(path: Path):
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"probe_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_installed_entry_point_loads_without_a_flag(tmp_path, monkeypatch):
    write(tmp_path, "installed_flock", GOOD.format(name="installed_flock", body="params[0]"))
    info = tmp_path / "installed_flock-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: installed-flock\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        f"[{plugins.ENTRY_GROUP}]\ninstalled_flock = installed_flock\n")  # fmt: skip
    monkeypatch.syspath_prepend(str(tmp_path))
    sc = load_scenario("tiny", ['controller={name = "installed_flock"}', "run.duration=2"])
    traj = simulate(sc, metrics=False)
    assert (traj.vel.values[-1].mean(axis=0) > 1.5).all()  # heading for the command (2, 2) m/s
    assert "installed_flock" in sys.modules


def test_an_unknown_controller_lists_what_there_is():
    with pytest.raises(ConfigError) as err:
        load_scenario("tiny", ['controller={name = "nope"}'])
    assert err.value.field == "controller.name"
    assert "viragh_ctt" in err.value.allowed and "controller.module" in err.value.allowed


def test_the_command_line_allows_a_plugin_with_a_flag(tmp_path):
    from typer.testing import CliRunner

    from skyflock.cli import app

    runner = CliRunner()
    args = ["run", "tiny", "--set", f'controller={{module = "{EXAMPLE}"}}', "--set",
            "run.duration=2", "--quiet", "--out", str(tmp_path / "r")]  # fmt: skip
    refused = runner.invoke(app, args)
    assert refused.exit_code == 2 and "--plugin" in refused.output
    assert "Traceback" not in refused.output
    ran = runner.invoke(app, ["--plugin", str(EXAMPLE), *args])
    assert ran.exit_code == 0, ran.output
    assert (tmp_path / "r" / "trajectory.nc").exists()


def test_a_sweep_runs_a_plugin_on_local_workers(tmp_path):
    from skyflock.sweep import Sweep, run_sweep, store
    from skyflock.sweep.spec import Axis

    plugins.allow(str(EXAMPLE))
    sweep = Sweep("tiny", (f'controller={{module = "{EXAMPLE}"}}', "run.duration=3"),
                  (Axis("controller.coupling", "grid", (0.0, 1.0)),), 1, 0)  # fmt: skip
    counts = run_sweep(sweep, tmp_path / "s", workers=2)
    assert counts["failed"] == 0 and counts["done"] == 2, counts
    assert set(store.table(tmp_path / "s")["controller.coupling"]) == {0.0, 1.0}


def test_a_worker_that_cannot_import_the_plugin_is_named_before_any_task():
    from skyflock.sweep.execute import missing_plugins

    assert missing_plugins((str(EXAMPLE), "json")) == []
    assert missing_plugins(("/nowhere/flock.py", "no_such_package_xyz")) == [
        "/nowhere/flock.py", "no_such_package_xyz"]  # fmt: skip


def test_a_remote_cluster_that_lacks_the_plugin_is_refused_before_any_task(tmp_path):
    from dask.distributed import LocalCluster

    from skyflock.sweep import Sweep, run_sweep

    plugins.allow("no_such_flock_package")  # allowed here, importable nowhere
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)  # fmt: skip
    with cluster, pytest.raises(ConfigError) as err:
        run_sweep(Sweep("tiny", ("run.duration=2",)), tmp_path / "s",
                  scheduler=cluster.scheduler_address)  # fmt: skip
    assert err.value.field == "--plugin" and err.value.value == "no_such_flock_package"
    assert not list((tmp_path / "s").glob("results/*"))  # nothing ran


def test_debug_shows_numbas_message_and_keeps_exit_code_2(tmp_path):
    from typer.testing import CliRunner

    from skyflock.cli import app

    path = write(tmp_path, "nonp", GOOD.format(name="nonp", body="np.sqrt(params[0])"))
    args = ["--plugin", str(path), "run", "tiny", "--set", f'controller={{module = "{path}"}}',
            "--quiet", "--out", str(tmp_path / "r")]  # fmt: skip
    clean = {"SKYFLOCK_DEBUG": None}  # --debug sets it: restored after each call
    plain = CliRunner().invoke(app, args, env=clean)
    assert plain.exit_code == 2 and len(plain.stderr.strip().splitlines()) == 1, plain.stderr
    assert "NameError: name 'np' is not defined" in plain.stderr
    debug = CliRunner().invoke(app, ["--debug", *args], env=clean)
    assert debug.exit_code == 2, debug.output
    assert "Traceback" in debug.stderr and "nopython" in debug.stderr


def test_skyflock_controllers_lists_every_controller_and_one_s_parameters(tmp_path):
    from typer.testing import CliRunner

    from skyflock.cli import app
    from skyflock.config.controllers import CONTROLLERS

    path = write(tmp_path, "listed", GOOD.format(name="listed", body="params[0]"))
    clean = {"SKYFLOCK_DEBUG": None, plugins.ENV: None}  # restored after each call
    every = CliRunner().invoke(app, ["--plugin", str(path), "controllers"], env=clean)
    assert every.exit_code == 0, every.output
    names = {line.split()[0] for line in every.stdout.splitlines()[1:] if line.strip()}
    assert names == {*CONTROLLERS, "listed"}, every.stdout
    one = CliRunner().invoke(app, ["controllers", "vasarhelyi"], env=clean)
    assert one.exit_code == 0, one.output
    row = next(line for line in one.stdout.splitlines() if "controller.v_flock" in line)
    assert "4.0" in row and "> 0, ≤ 100" in row and "in m/s" in row, row
    assert "preferred speed (fitness): 4 m/s" in one.stdout
    mine = CliRunner().invoke(app, ["--plugin", str(path), "controllers", "listed"], env=clean)
    assert mine.exit_code == 0 and "controller.speed" in mine.stdout, mine.output
    unknown = CliRunner().invoke(app, ["controllers", "nope"], env=clean)
    assert unknown.exit_code == 2 and "vasarhelyi" in unknown.stderr, unknown.output
