"""Tests of the ``skyflock`` command line (typer app in skyflock.cli)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import skyflock
from skyflock.cli import app
from skyflock.config import dump_toml, load_scenario, validate
from skyflock.record import load_trajectory, scenario_of

runner = CliRunner()

OUTPUTS = ("trajectory.nc", "metrics.json", "overview.png", "scenario.toml")


def invoke(*args: str):
    return runner.invoke(app, list(args))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """One `skyflock run tiny` shared by the tests that only read its outputs."""
    out = tmp_path_factory.mktemp("tiny-run") / "out"
    result = invoke("run", "tiny", "--out", str(out), "--quiet")
    assert result.exit_code == 0, result.output
    return out


# --- run --------------------------------------------------------------------------------------


def test_run_writes_all_outputs(tiny_run):
    for name in OUTPUTS:
        path = tiny_run / name
        assert path.is_file(), name
        assert path.stat().st_size > 0, name
    assert (tiny_run / "overview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_prints_summary_and_paths(tmp_path):
    out = tmp_path / "out"
    result = invoke("run", "tiny", "--out", str(out), "--quiet", "--set", "run.duration=5.0")
    assert result.exit_code == 0, result.output
    assert "phi_corr" in result.output
    assert str(out / "trajectory.nc") in result.output
    assert str(out / "metrics.json") in result.output


def test_run_trajectory_attrs_and_dims(tiny_run):
    sc = load_scenario("tiny")
    traj = load_trajectory(tiny_run / "trajectory.nc")
    assert scenario_of(traj) == sc
    assert int(traj.attrs["seed"]) == sc.run.seed
    assert traj.attrs["skyflock_version"] == skyflock.__version__
    records = round(sc.run.duration / sc.run.record_interval) + 1
    assert traj["pos"].dims == ("time", "agent", "axis")
    assert traj["vel"].dims == ("time", "agent", "axis")
    assert dict(traj["pos"].sizes) == {"time": records, "agent": sc.swarm.count, "axis": 2}
    assert list(traj["axis"].values) == ["x", "y"]
    np.testing.assert_allclose(traj["time"].values, np.arange(records) * sc.run.record_interval)
    assert traj["active"].dims == ("time", "agent")
    assert traj["active"].dtype == bool
    assert "skyflock_bool" not in traj["active"].attrs
    assert bool(traj["active"].values.all())
    assert np.isfinite(traj["pos"].values).all()


def test_run_saved_scenario_toml_matches(tiny_run):
    text = (tiny_run / "scenario.toml").read_text()
    assert validate(tomllib.loads(text)) == load_scenario("tiny")
    assert text == dump_toml(load_scenario("tiny"))


def test_run_metrics_json(tiny_run):
    data = json.loads((tiny_run / "metrics.json").read_text())
    summary = data["summary"]
    assert "phi_corr" in summary
    assert isinstance(summary["phi_corr"], float)
    assert -1.0 <= summary["phi_corr"] <= 1.0
    assert data["seed"] == 0


def test_run_overrides_are_saved(tmp_path):
    out = tmp_path / "out"
    result = invoke(
        "run", "tiny", "--set", "run.seed=3", "--set", "swarm.count=7", "--quiet", "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    saved = validate(tomllib.loads((out / "scenario.toml").read_text()))
    assert saved.run.seed == 3
    assert saved.swarm.count == 7
    assert saved == load_scenario("tiny", ["run.seed=3", "swarm.count=7"])
    traj = load_trajectory(out / "trajectory.nc")
    assert int(traj.attrs["seed"]) == 3
    assert traj.sizes["agent"] == 7
    assert scenario_of(traj).swarm.count == 7
    assert json.loads((out / "metrics.json").read_text())["seed"] == 3


def test_run_default_out_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = invoke("run", "tiny", "--quiet", "--set", "run.duration=2.0", "--set", "run.seed=5")
    assert result.exit_code == 0, result.output
    folders = list((tmp_path / "runs").iterdir())
    assert len(folders) == 1
    assert folders[0].name.startswith("tiny-seed5-")
    for name in OUTPUTS:
        assert (folders[0] / name).is_file(), name


# --- config errors ------------------------------------------------------------------------


def assert_config_error(result, *texts: str) -> None:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ")
    for text in texts:
        assert text in result.output


@pytest.mark.parametrize("command", ["run", "validate"])
def test_bad_count_exits_2(tmp_path, command):
    args = [command, "tiny", "--set", "swarm.count=0"]
    if command == "run":
        args += ["--out", str(tmp_path / "out"), "--quiet"]
    result = invoke(*args)
    assert_config_error(result, "swarm.count", "got 0")
    assert not (tmp_path / "out").exists()


def test_unknown_key_exits_2():
    assert_config_error(invoke("run", "tiny", "--set", "swarm.cout=3"), "swarm.cout", "count")


def test_unknown_preset_exits_2():
    assert_config_error(invoke("run", "no-such-preset"), "scenario", "no-such-preset", "tiny")


def test_missing_file_exits_2(tmp_path):
    path = tmp_path / "missing.toml"
    assert_config_error(invoke("validate", str(path)), "scenario", str(path))


def test_non_toml_file_exits_2(tmp_path):
    path = tmp_path / "garbage.toml"
    path.write_text("this is [[ not toml = =\n")
    assert_config_error(invoke("run", str(path), "--quiet"), "scenario", str(path))


def test_binary_file_exits_2(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00\x9c garbage \x80")
    assert_config_error(invoke("validate", str(path)), "scenario")


# --- presets, validate, plot, help ---------------------------------------------------------


def test_presets_lists_shipped_presets():
    result = invoke("presets")
    assert result.exit_code == 0, result.output
    names = {line.split()[0] for line in result.output.splitlines() if line.strip()}
    assert {"default", "free", "tiny"} <= names
    assert "12 drones" in result.output


def test_validate_prints_toml():
    result = invoke("validate", "default")
    assert result.exit_code == 0, result.output
    data = tomllib.loads(result.stdout)
    assert data["version"] == 1
    assert data["swarm"]["count"] == 100
    assert data["run"]["dt"] == 0.01
    assert data["controller"]["name"] == "vasarhelyi"


def test_validate_applies_overrides():
    result = invoke("validate", "tiny", "--set", "swarm.count=5", "-s", "run.seed=9")
    assert result.exit_code == 0, result.output
    sc = validate(tomllib.loads(result.stdout))
    assert sc == load_scenario("tiny", ["swarm.count=5", "run.seed=9"])


def test_validate_prints_controller_parameters():
    result = invoke("validate", "tiny", "--set", "controller.v_flock=3.0")
    assert result.exit_code == 0, result.output
    assert tomllib.loads(result.stdout)["controller"]["v_flock"] == 3.0


def test_plot_regenerates_overview(tiny_run, tmp_path):
    run_dir = tmp_path / "copy"
    run_dir.mkdir()
    shutil.copy(tiny_run / "trajectory.nc", run_dir / "trajectory.nc")
    assert not (run_dir / "overview.png").exists()
    result = invoke("plot", str(run_dir))
    assert result.exit_code == 0, result.output
    png = run_dir / "overview.png"
    assert png.is_file()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(png) in result.output


def test_plot_overwrites_old_overview(tiny_run, tmp_path):
    run_dir = tmp_path / "copy"
    shutil.copytree(tiny_run, run_dir)
    (run_dir / "overview.png").write_bytes(b"stale")
    result = invoke("plot", str(run_dir))
    assert result.exit_code == 0, result.output
    assert (run_dir / "overview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_help_in_subprocess_lists_the_commands():
    """Speed is a benchmark matter; the import test below checks that --help stays light."""
    proc = subprocess.run(
        [sys.executable, "-m", "skyflock.cli", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    for command in ("run", "presets", "validate", "plot"):
        assert command in proc.stdout


def test_no_args_shows_help():
    result = invoke()
    assert "Usage" in result.output
    assert "run" in result.output


def test_importing_cli_does_not_import_numba():
    proc = subprocess.run(
        [sys.executable, "-c", "import skyflock.cli, sys; print('numba' in sys.modules)"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_importing_cli_does_not_import_heavy_modules():
    code = (
        "import skyflock.cli, sys; "
        "print(','.join(m for m in ('numba', 'xarray', 'matplotlib') if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""


def test_readme_error_example_is_what_the_cli_prints():
    """The README shows a config error; keep it true."""
    import re
    import shlex
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    command, expected = re.search(r"\$ skyflock (.+)\n(error: .+)\n", text).groups()
    result = invoke(*shlex.split(command))
    assert result.exit_code == 2
    assert expected in result.output


def test_animate_writes_a_gif_with_one_frame_per_record(tiny_run):
    from PIL import Image

    from skyflock.viz.animate import frame_indices

    result = invoke("animate", str(tiny_run), "--links", "--max-frames", "8")
    assert result.exit_code == 0, result.output
    gif = Image.open(tiny_run / "animation.gif")
    assert gif.n_frames == 8
    first = np.asarray(gif.convert("RGB"))
    gif.seek(7)
    assert not np.array_equal(first, np.asarray(gif.convert("RGB")))  # the drones moved
    assert list(frame_indices(5, 8)) == [0, 1, 2, 3, 4]
    assert list(frame_indices(101, 3)) == [0, 50, 100]


def test_animation_view_takes_in_a_nearby_arena_but_not_a_far_one():
    from types import SimpleNamespace

    from skyflock.viz.animate import arena_in_view, view_box

    pos = np.array([[[0.0, 0.0], [30.0, 20.0]], [[10.0, 5.0], [40.0, 25.0]]])  # (T, N, 2) m
    near = SimpleNamespace(arena=SimpleNamespace(shape="square", size=100.0))
    lo, hi = view_box(pos, None, near)
    assert np.allclose(lo, [-50, -50]) and np.allclose(hi, [50, 50])
    assert arena_in_view(near, lo, hi)
    far = SimpleNamespace(arena=SimpleNamespace(shape="square", size=5000.0))
    lo, hi = view_box(pos, np.array([[60.0, 0.0]]), far)
    assert np.allclose(lo, [0, 0]) and np.allclose(hi, [60, 25])  # flock and target only
    assert not arena_in_view(far, lo, hi)
    none = SimpleNamespace(arena=SimpleNamespace(shape="none", size=100.0))
    assert not arena_in_view(none, *view_box(pos, None, none))


@pytest.mark.slow
def test_the_paper_preset_reaches_its_target_as_one_flock_within_its_battery(tmp_path):
    """`skyflock run paper` as shipped: the flock arrives (a finite arrival time is printed),
    without a collision, as one cluster, with every drone still flying and some energy left
    above the landing reserve (docs/paper-mapping.md)."""
    result = runner.invoke(app, ["run", "paper", "--quiet", "--out", str(tmp_path / "p")])
    assert result.exit_code == 0, result.output
    rows = {}
    for line in result.output.splitlines():
        cells = [c.strip() for c in line.split("│") if c.strip()]
        if len(cells) == 2:
            rows[cells[0]] = cells[1]
    arrival = float(rows["arrival: centroid within R + d (s; nan: never)"])
    assert np.isfinite(arrival) and arrival < load_scenario("paper").run.duration
    assert rows["collisions in the run"] == "0" and float(rows["clusters (mean)"]) == 1.0
    assert rows["drones flying at the end"] == "100"
    assert float(rows["energy left above the reserve per drone (J)"]) > 0
    metrics = json.loads((tmp_path / "p" / "metrics.json").read_text())
    assert metrics["summary"]["centroid_arrival_s"] == arrival
    assert metrics["summary"]["landed"] == 0 and metrics["complete"]
