"""Long runs survive: `skyflock run` writes as it goes, a killed run resumes bit-identically,
results are replaced atomically (issue 13).

The kill tests start `skyflock run` in a subprocess, SIGKILL it once a few parts are on
disk, check that the folder reads as incomplete with the first records of the uninterrupted
run, resume it and compare every array of trajectory.nc and metrics.json with the run never
killed. The uninterrupted run goes first, in-process, so the subprocess finds the kernels
compiled.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from skyflock.cli import app
from skyflock.record import load_trajectory, parts
from skyflock.record.atomic import atomic_path, write_atomic
from skyflock.record.code import fingerprint

cli = CliRunner()

SINR = ['comms.link="sinr"', "comms.delay=0.2", "comms.max_age=0.6", 'comms.mac="tdma"',
        "comms.slots=5"]  # fmt: skip
FAULTS_BATTERY = ["faults.agents=[0, 3, 7]", "faults.additive=[0.4, -0.3]",
                  "faults.multiplicative=0.6", "faults.start=4", 'faults.estimator="rls"',
                  "faults.compensate=true", 'vehicle.power_model="rotary_wing"',
                  "vehicle.battery_energy=4000", "vehicle.battery_reserve=1000"]  # fmt: skip
# name: (preset, overrides, SKYFLOCK_THREADS); long enough (in records) to be killed part-way
CASES = {
    "tiny": ("tiny", ["run.duration=400"], 1),
    "sinr_table": ("tiny", [*SINR, "run.duration=300"], 1),
    "faults_estimator_battery": ("tiny", [*FAULTS_BATTERY, "run.duration=300"], 1),
    "threaded": ("default", ["swarm.count=2000", "arena.size=2000", "swarm.extent=900",
                             "run.duration=3", "run.record_interval=0.2", 'comms.link="lossy"'],
                 2),
}  # fmt: skip


def run_cli(*args: str, threads: int = 1):
    os.environ["SKYFLOCK_THREADS"] = str(threads)
    try:
        return cli.invoke(app, list(args))
    finally:
        del os.environ["SKYFLOCK_THREADS"]


def sets(overrides: list[str]) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def assert_same_run(a: Path, b: Path) -> None:
    """Every array and attribute of two run folders' trajectories, and metrics.json, equal."""
    ta, tb = load_trajectory(a / "trajectory.nc"), load_trajectory(b / "trajectory.nc")
    assert ta.attrs == tb.attrs
    assert set(ta.variables) == set(tb.variables)
    for name in ta.variables:
        x, y = ta[name].values, tb[name].values
        assert x.dtype == y.dtype, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name
    assert (a / "metrics.json").read_text() == (b / "metrics.json").read_text()


def kill_part_way(preset: str, overrides: list[str], out: Path, threads: int) -> None:
    """Start `skyflock run` in a subprocess and SIGKILL it once records 0-2 are on disk."""
    cmd = [sys.executable, "-m", "skyflock.cli", "run", preset, *sets(overrides), "--out",
           str(out), "--quiet", "--checkpoint-every", "0"]  # fmt: skip
    env = {**os.environ, "SKYFLOCK_THREADS": str(threads)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    third = out / parts.PARTS / parts.part_name(2)
    try:
        while not third.exists() and proc.poll() is None:
            time.sleep(0.002)
        assert proc.poll() is None, f"the run ended before it was killed: {proc.stderr.read()}"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL


@pytest.mark.parametrize("case", list(CASES))
def test_killed_run_resumes_bit_identical(case, tmp_path):
    preset, overrides, threads = CASES[case]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    result = run_cli("run", preset, *sets(overrides), "--out", str(whole), "--quiet",
                     threads=threads)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert not (whole / parts.PARTS).exists()  # assembled and removed
    kill_part_way(preset, overrides, killed, threads)

    partial, full = load_trajectory(killed), load_trajectory(whole / "trajectory.nc")
    assert partial.attrs["complete"] == 0 and full.attrs["complete"] == 1
    done = partial.sizes["time"]
    assert 3 <= done < full.sizes["time"]
    for name, var in partial.data_vars.items():  # the records of the parts, not metrics
        if "time" in var.dims:
            first = full[name].isel(time=slice(done)).values
            assert np.array_equal(var.values, first, equal_nan=first.dtype.kind == "f"), name
    assert not (killed / "trajectory.nc").exists() and not (killed / "metrics.json").exists()

    result = run_cli("run", "--resume", str(killed), "--quiet", threads=threads)
    assert result.exit_code == 0, result.output
    assert not (killed / parts.PARTS).exists()
    assert_same_run(killed, whole)


def test_ctrl_c_writes_the_records_and_resumes(tmp_path, monkeypatch):
    """Ctrl-C: the records so far are kept (incomplete metrics.json), and the run resumes to
    the uninterrupted result (from the last checkpoint, before the interrupt)."""
    from skyflock import runner

    whole, stopped = tmp_path / "whole", tmp_path / "stopped"
    assert run_cli("run", "tiny", "--out", str(whole), "--quiet").exit_code == 0
    real, calls = runner._Writer.checkpoint, []

    def interrupt_at_the_fourth(writer, arrays):  # in the time loop's thread, as Ctrl-C is
        calls.append(int(arrays["records"]))
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(writer, arrays)

    monkeypatch.setattr(runner._Writer, "checkpoint", interrupt_at_the_fourth)
    result = run_cli("run", "tiny", "--out", str(stopped), "--quiet", "--checkpoint-every", "0")
    assert result.exit_code == 0, result.output
    monkeypatch.undo()
    assert json.loads((stopped / "metrics.json").read_text())["complete"] is False
    assert (stopped / "overview.png").is_file()
    assert load_trajectory(stopped).sizes["time"] == 4  # the part written before the interrupt
    assert int(parts.read_checkpoint(stopped / parts.PARTS)["records"]) == 3
    paths, _ = runner.resume_run(stopped, progress=False)
    assert paths["trajectory"] == stopped / "trajectory.nc"
    assert_same_run(stopped, whole)


def test_checkpoints_are_the_same_copied_or_not(tmp_path, monkeypatch):
    """The writer thread writes each checkpoint from a copy of the state made at its hand-over
    (reused from one to the next), or, above runner.COPY_SHARE of the RAM, from the state
    itself while the loop waits: the checkpoints written, and the run, are the same."""
    from skyflock import runner

    real, written = parts.write_checkpoint, []

    def keep(folder, arrays):
        written[-1].append({name: np.array(value) for name, value in arrays.items()})
        return real(folder, arrays)

    monkeypatch.setattr(parts, "write_checkpoint", keep)
    for share in (runner.COPY_SHARE, 0.0):
        monkeypatch.setattr(runner, "COPY_SHARE", share)
        written.append([])
        out = tmp_path / str(share)
        result = run_cli("run", "tiny", "--out", str(out), "--quiet", "--checkpoint-every", "0")
        assert result.exit_code == 0, result.output
    copied, direct = written
    assert len(copied) == len(direct) == 20  # one after each record but the last
    for a, b in zip(copied, direct, strict=True):
        assert a.keys() == b.keys()
        assert all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a)
    assert [int(c["records"]) for c in copied] == list(range(1, 21))
    assert_same_run(tmp_path / str(runner.COPY_SHARE), tmp_path / "0.0")


def test_a_killed_run_reads_from_every_path(tmp_path):
    """load_trajectory takes the run folder, RUN/trajectory.nc and the parts folder alike, so
    does `skyflock plot`, and a part missing in the middle ends the records there."""
    out = tmp_path / "run"
    kill_part_way("tiny", ["run.duration=400"], out, 1)
    folder = out / parts.PARTS
    ways = [load_trajectory(p) for p in (out, out / "trajectory.nc", folder)]
    assert all(t.attrs["complete"] == 0 for t in ways)
    assert ways[0].identical(ways[1]) and ways[0].identical(ways[2])
    result = run_cli("plot", str(out))  # the commands that read a run folder take it too
    assert result.exit_code == 0, result.output
    assert (out / "overview.png").is_file()
    (folder / parts.part_name(1)).unlink()
    assert load_trajectory(out).sizes["time"] == 1


def test_resume_refuses_what_cannot_resume(tmp_path):
    done = tmp_path / "done"
    assert run_cli("run", "tiny", "--out", str(done), "--quiet").exit_code == 0
    stray = tmp_path / "stray"
    stray.mkdir()
    cases = {done: "the run is complete", stray: "not the folder of an unfinished"}
    killed = tmp_path / "killed"
    kill_part_way("tiny", ["run.duration=400"], killed, 1)
    changed = tmp_path / "changed"
    os.system(f"cp -r {killed} {changed}")
    toml = changed / "scenario.toml"
    toml.write_text(toml.read_text().replace("count = 12", "count = 13"))
    cases[changed] = "the scenario changed"
    other = tmp_path / "other_version"
    os.system(f"cp -r {killed} {other}")
    manifest = other / parts.PARTS / parts.MANIFEST
    body = json.loads(manifest.read_text())
    manifest.write_text(json.dumps(body | {"skyflock_version": "0.0.1"}))
    cases[other] = "made by skyflock 0.0.1"
    edited = tmp_path / "other_code"  # same version, other sources (the code was edited)
    os.system(f"cp -r {killed} {edited}")
    manifest = edited / parts.PARTS / parts.MANIFEST
    assert body["code"] == fingerprint()
    manifest.write_text(json.dumps(body | {"code": "skyflock 0.1.0, sources 000000000000"}))
    cases[edited] = "started by other code (skyflock 0.1.0, sources 000000000000"
    for folder, cause in cases.items():
        result = run_cli("run", "--resume", str(folder), "--quiet")
        assert result.exit_code == 2, (folder, result.output)
        assert cause in result.output and str(folder) in result.output
        assert "Traceback" not in result.output
    result = run_cli("run", "--resume", str(killed), "--set", "run.seed=1")
    assert result.exit_code == 2 and "--resume" in result.output


def test_atomic_files_keep_the_old_content_on_failure(tmp_path):
    path = write_atomic(tmp_path / "metrics.json", "old")
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed while writing")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]
    with atomic_path(tmp_path / "overview.png", keep_suffix=True) as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"png")
    assert (tmp_path / "overview.png").read_bytes() == b"png"


def test_checkpoints_take_a_small_share_of_the_time():
    """A checkpoint that took 13 s to write (a million drones' state on a slow disk) waits
    20 times as long before the next one; a cheap one waits --checkpoint-every; 0: always."""
    from skyflock.runner import CHECKPOINT_SHARE, checkpoint_gap

    assert checkpoint_gap(10.0, 0.01) == 10.0
    assert checkpoint_gap(10.0, 13.0) == pytest.approx(13.0 / CHECKPOINT_SHARE) == 260.0
    assert checkpoint_gap(0.0, 13.0) == 0.0
