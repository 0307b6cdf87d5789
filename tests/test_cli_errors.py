"""Failures that are the user's to fix give one line naming the path and the cause, and exit
code 2; ``--debug`` adds the traceback. A bug (any other exception) keeps its traceback."""

from __future__ import annotations

import errno
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from skyflock.cli import app
from skyflock.config import dump_toml, load_scenario

runner = CliRunner()


def invoke(*args: str):
    """Run the CLI in-process; SKYFLOCK_DEBUG (set by --debug) is restored afterwards."""
    return runner.invoke(app, list(args), env={"SKYFLOCK_DEBUG": None})


def assert_user_error(args: list[str], *texts: str) -> None:
    """Exit code 2, one ``error:`` line on stderr holding ``texts``, no traceback; the same
    with ``--debug`` shows the traceback before that line."""
    result = invoke(*args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: "), lines[0]
    for text in texts:
        assert text in lines[0], (text, lines[0])
    debug = invoke("--debug", *args)
    assert debug.exit_code == 2, debug.output
    assert "Traceback (most recent call last)" in debug.stderr
    assert debug.stderr.rstrip().splitlines()[-1] == lines[0]


def test_every_command_reports_user_errors():
    """The one wrapper is on every command, so no command can print a user error as a
    traceback (a command added later without it fails here)."""
    commands = [c.callback for c in app.registered_commands]
    for group in app.registered_groups:
        commands += [c.callback for c in group.typer_instance.registered_commands]
    assert len(commands) >= 9
    for callback in commands:
        assert getattr(callback, "user_errors", False), callback.__name__


# --- output folders -----------------------------------------------------------------------


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
def test_run_out_on_a_virtual_file_system():
    assert_user_error(["run", "tiny", "--quiet", "--out", "/proc/skyflock-x"], "/proc/skyflock-x",
                      "cannot create the folder")  # fmt: skip


def test_run_out_is_a_file(tmp_path):
    path = tmp_path / "taken"
    path.write_text("")
    assert_user_error(["run", "tiny", "--quiet", "--out", str(path)], str(path), "is a file")
    below = path / "sub"
    assert_user_error(["run", "tiny", "--quiet", "--out", str(below)], str(below),
                      "cannot create the folder", os.strerror(errno.ENOTDIR))  # fmt: skip


@pytest.mark.parametrize("code", [errno.EACCES, errno.EROFS])
@pytest.mark.parametrize("command", [["run", "tiny", "--quiet"], ["experiment", "run", "fig2"]])
def test_out_cannot_be_created(tmp_path, monkeypatch, code, command):
    """Permission denied or a read-only file system (root ignores chmod, so the OS call is
    made to fail as it would)."""
    out = tmp_path / "out"
    mkdir = Path.mkdir

    def refuse(self, *args, **kwargs):
        if self == out:
            raise OSError(code, os.strerror(code), str(self))
        return mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", refuse)
    assert_user_error([*command, "--out", str(out)], str(out), os.strerror(code))


def test_out_cannot_be_written(tmp_path, monkeypatch):
    out = tmp_path / "out"
    write = Path.write_bytes

    def refuse(self, data):
        if self.parent == out:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        return write(self, data)

    monkeypatch.setattr(Path, "write_bytes", refuse)
    assert_user_error(["run", "tiny", "--quiet", "--out", str(out)], str(out),
                      "cannot write in the folder", "Permission denied")  # fmt: skip


def test_full_disk_while_writing(tmp_path, monkeypatch):
    """ENOSPC while the results are written (as PIL raises it: no file name, here in the
    process that draws overview.png, ``viz.drawer``) names the output folder; the
    simulation itself ran."""
    from skyflock.viz import drawer

    child = ("import errno, os, sys\n"
             "import skyflock.viz.overview as o\n"
             "def full(*args, **kwargs):\n"
             "    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
             "o.draw_overview.__wrapped__ = full\n"
             "from skyflock.viz.drawer import main\n"
             "main()\n")  # fmt: skip
    monkeypatch.setattr(drawer, "CHILD", ["-c", child])
    monkeypatch.setattr(drawer, "_READY", None)
    out = tmp_path / "out"
    assert_user_error(["run", "tiny", "--quiet", "--out", str(out)], str(out),
                      "No space left on device")  # fmt: skip
    assert (out / "metrics.json").is_file()


def test_full_disk_while_writing_a_part(tmp_path, monkeypatch):
    """ENOSPC while a part of the records is written (on the runner's writer thread, while the
    time loop goes on) ends the command with the same one line."""
    from skyflock.record import parts

    def full(path, arrays):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(parts, "_write_npz", full)
    out = tmp_path / "out"
    assert_user_error(["run", "tiny", "--quiet", "--out", str(out), "--checkpoint-every", "0"],
                      str(out), "No space left on device")  # fmt: skip
    assert not (out / "trajectory.nc").exists()


def test_no_room_for_the_trajectory(tmp_path, monkeypatch):
    """Too little free space for trajectory.nc is refused before HDF5 starts the file (HDF5
    cannot clean up after a failed write: h5py then crashes at exit), and no half file is left."""
    import shutil

    real = shutil.disk_usage

    def nearly_full(path):
        return real(path)._replace(free=2**19)  # 0.5 MiB: less than the headers' allowance

    monkeypatch.setattr(shutil, "disk_usage", nearly_full)
    out = tmp_path / "out"
    assert_user_error(["run", "tiny", "--quiet", "--out", str(out)], str(out),
                      "no space left for the trajectory", "MiB are free")  # fmt: skip
    assert not (out / "trajectory.nc").exists()


def test_a_bug_keeps_its_traceback(tmp_path, monkeypatch):
    """An exception inside the simulator, or an OSError on a path the user did not give,
    is not a user error: exit code 1 and the exception itself."""
    from skyflock.metrics.summary import RunMetrics  # the summary `skyflock run` computes

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(RunMetrics, "summary", broken)
    result = invoke("run", "tiny", "--quiet", "--out", str(tmp_path / "a"))
    assert result.exit_code == 1 and isinstance(result.exception, ZeroDivisionError)

    def missing(*args, **kwargs):
        raise FileNotFoundError(errno.ENOENT, "No such file", "/elsewhere/kernel.cache")

    monkeypatch.setattr(RunMetrics, "summary", missing)
    result = invoke("run", "tiny", "--quiet", "--out", str(tmp_path / "b"))
    assert result.exit_code == 1 and isinstance(result.exception, FileNotFoundError)


# --- run folders and trajectories ----------------------------------------------------------


def write_dataset(path: Path, variables: dict, attrs: dict) -> None:
    xr.Dataset(variables, attrs=attrs).to_netcdf(path, engine="h5netcdf")


def skyflock_like(scenario: str) -> tuple[dict, dict]:
    """The variables and attributes a trajectory needs, with a given scenario text."""
    pos = np.zeros((2, 3, 2))
    return ({"pos": (("time", "agent", "axis"), pos), "vel": (("time", "agent", "axis"), pos),
             "active": (("time", "agent"), np.ones((2, 3), np.int8))},
            {"scenario": scenario})  # fmt: skip


def bad_run_folders(tmp_path: Path) -> list[tuple[Path, str, str]]:
    """(folder, path named in the message, cause) of each kind of folder that is not a run."""
    cases = [(tmp_path / "nowhere", "nowhere", "no such folder")]
    empty = tmp_path / "empty"
    empty.mkdir()
    cases.append((empty, str(empty), "holds no trajectory.nc nor trajectory.parts"))
    file = tmp_path / "file"
    file.write_text("")
    cases.append((file, str(file), "is a file"))
    for name, content in (("zero", b""), ("garbage", b"not a netcdf file\n" * 10)):
        folder = tmp_path / name
        folder.mkdir()
        (folder / "trajectory.nc").write_bytes(content)
        cases.append((folder, str(folder / "trajectory.nc"), "not a skyflock trajectory"))
    broken = tmp_path / "broken" / "trajectory.parts"  # a killed run's parts, no manifest
    broken.mkdir(parents=True)
    cases.append((broken.parent, "broken/trajectory.parts", "not the parts folder"))
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    write_dataset(foreign / "trajectory.nc", {"temperature": ("x", np.arange(3.0))}, {})
    cases.append((foreign, "foreign/trajectory.nc", "lacks pos, vel, active"))
    newer = tmp_path / "newer"
    newer.mkdir()
    write_dataset(newer / "trajectory.nc", *skyflock_like("[swarm]\ncolour = 'red'\n"))
    cases.append((newer, "newer/trajectory.nc", "swarm.colour"))
    untoml = tmp_path / "untoml"
    untoml.mkdir()
    write_dataset(untoml / "trajectory.nc", *skyflock_like("swarm = [[["))
    cases.append((untoml, "untoml/trajectory.nc", "not TOML"))
    return cases


@pytest.mark.parametrize("command", [["plot"], ["animate"]])
def test_not_a_run_folder(tmp_path, command):
    for folder, named, cause in bad_run_folders(tmp_path):
        assert_user_error([*command, str(folder)], named, cause)


def test_read_run_accepts_a_trajectory_that_lacks_nothing(tmp_path):
    """The check of read_run is not stricter than a trajectory: the same minimal file with
    a valid scenario loads."""
    from skyflock.cli.files import read_run

    write_dataset(tmp_path / "trajectory.nc", *skyflock_like(dump_toml(load_scenario("tiny"))))
    assert read_run(tmp_path).pos.shape == (2, 3, 2)


# --- scenario files ----------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["run", "validate"])
def test_bad_scenario_files(tmp_path, command):
    garbage = tmp_path / "garbage.toml"
    garbage.write_text("swarm = [[[")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[swarm]\ncolour = 'red'\n")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    cases = [
        (tmp_path / "missing.toml", "an existing TOML file"),
        (garbage, "a valid TOML file"),
        (unknown, "swarm.colour"),
        (binary, "UTF-8"),
        (tmp_path, "an existing TOML file"),
    ]
    for path, cause in cases:  # fmt: skip
        assert_user_error([command, str(path)], str(path) if path != unknown else "", cause)


def test_unreadable_scenario(tmp_path, monkeypatch):
    path = tmp_path / "secret.toml"
    path.write_text("")
    read = Path.read_text

    def refuse(self, *args, **kwargs):
        if self == path:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        return read(self, *args, **kwargs)

    monkeypatch.setattr(Path, "read_text", refuse)
    assert_user_error(["validate", str(path)], str(path), "Permission denied")


# --- sweep and optimisation folders ---------------------------------------------------------


def bad_manifest_folders(tmp_path: Path, name: str) -> list[tuple[Path, str, str]]:
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [(tmp_path / "nowhere", "nowhere", "no such folder"),
             (empty, str(empty), f"holds no {name}")]  # fmt: skip
    for label, text in (("garbage", "{"), ("list", "[]"), ("alien", '{"a": 1}')):
        folder = tmp_path / label
        folder.mkdir()
        (folder / name).write_text(text)
        cases.append((folder, str(folder / name), "manifest"))
    return cases


MANIFEST_COMMANDS = [["sweep", "status", "DIR"], ["sweep", "table", "DIR"],
                     ["sweep", "plot", "DIR", "--x", "a", "--y", "b"],
                     ["sweep", "--resume", "DIR"], ["optimize", "--resume", "DIR"]]  # fmt: skip


@pytest.mark.parametrize("command", MANIFEST_COMMANDS)
def test_not_a_sweep_or_optimisation_folder(tmp_path, command):
    name = "optimize.json" if command[0] == "optimize" else "sweep.json"
    for folder, named, cause in bad_manifest_folders(tmp_path, name):
        assert_user_error([str(folder) if a == "DIR" else a for a in command], named, cause)


def test_sweep_out_cannot_be_created(tmp_path):
    """The sweep library creates its folder: its OSError names a path the user gave."""
    taken = tmp_path / "taken"
    taken.write_text("")
    out = taken / "sweep"
    assert_user_error(["sweep", "tiny", "--grid", "comms.delay=0,1", "--out", str(out)],
                      str(taken), os.strerror(errno.ENOTDIR))  # fmt: skip


def test_a_pso_budget_below_three_generations_is_refused(tmp_path):
    """The default PSO population is 40: a budget of 40 would only draw random particles."""
    base = ["optimize", "tiny", "--param", "controller.v_flock=1:8", "--optimizer", "pso",
            "--out", str(tmp_path / "opt")]  # fmt: skip
    assert_user_error([*base, "--budget", "40"], "--budget", "3 generations of 40")
    assert_user_error([*base, "--budget", "20", "--population", "1"], "--population", ">= 2")
    assert not (tmp_path / "opt").exists()


def test_debug_and_plugin_options_leave_the_process_environment_as_it_was(tmp_path):
    """--debug and --plugin reach child processes through the environment; a command run
    in-process restores both variables when it ends (set or not before)."""
    plugin = tmp_path / "nothing.py"
    plugin.write_text("")
    before = {k: os.environ.get(k) for k in ("SKYFLOCK_DEBUG", "SKYFLOCK_PLUGINS")}
    result = runner.invoke(app, ["--debug", "--plugin", str(plugin), "run", "no-such-preset"])
    assert result.exit_code == 2
    assert {k: os.environ.get(k) for k in before} == before
