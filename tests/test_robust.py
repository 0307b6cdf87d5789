"""The core stays whole whatever a controller does, and a run stays readable without its code
(issue 21): non-finite commands and states stop the run with one line and keep what was
recorded; an exception in a controller is one line; a plugin's run folder is read after the
plugin is gone; a resume refuses a changed plugin; sweeps and environments report the same.

One plugin file serves every test (its ``fail`` parameter picks the failure), so the time
loop is compiled for it once.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from skyflock import plugins
from skyflock.cli import app
from skyflock.errors import RunError

cli = CliRunner()

FLAKY = '''
"""A controller that flies at a fixed velocity, then fails as its parameters say."""

from typing import Literal

import numpy as np

from skyflock.extend import CTX_AGENT, CTX_REFRESH, ControllerConfig, Field, compiled


class Params(ControllerConfig):
    name: Literal["flaky"] = "flaky"
    speed: float = Field(2.0, ge=0, description="Cruise speed along x and y, in m/s.")
    fail: int = Field(0, ge=0, le=2, description="0 none, 1 NaN commands, 2 raise (dimensionless).")
    after: int = Field(50, ge=0, description="Refreshes before it fails (a count).")
    drone: int = Field(-1, ge=-1, description="The drone that fails, -1: all (dimensionless).")

    @property
    def preferred_speed(self) -> float:
        return self.speed


@compiled
def kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    for a in range(own_pos.shape[0]):
        out[a] = params[0]
    if ctx[CTX_REFRESH] > params[2] and (params[3] < 0 or ctx[CTX_AGENT] == params[3]):
        if params[1] == 1:
            out[0] = np.nan
        elif params[1] == 2:
            raise ValueError("boom")
'''


@pytest.fixture(autouse=True)
def _own_permissions(monkeypatch):
    """What a test allows (--plugin in-process, plugins.allow) is undone after it."""
    monkeypatch.setenv(plugins.ENV, os.environ.get(plugins.ENV, ""))


@pytest.fixture(scope="module")
def flaky(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plugin") / "flaky.py"
    path.write_text(textwrap.dedent(FLAKY))
    return path


def run(*args: str, cwd: Path | None = None):
    """``skyflock ARGS`` in-process (stderr apart), from ``cwd``; SKYFLOCK_DEBUG (set by
    --debug) is restored afterwards."""
    here = os.getcwd()
    os.chdir(cwd or here)
    try:
        return cli.invoke(app, list(args), env={"SKYFLOCK_DEBUG": None})
    finally:
        os.chdir(here)


def controller(path: Path, **params) -> str:
    extra = "".join(f", {k} = {v}" for k, v in params.items())
    return f'controller={{module = "{path}"{extra}}}'


def test_a_nan_after_50_refreshes_stops_at_once_and_keeps_the_records(flaky, tmp_path):
    out = tmp_path / "nan"
    got = run("--plugin", str(flaky), "run", "tiny", "--set", controller(flaky, fail=1),
              "--quiet", "--out", str(out))  # fmt: skip
    assert got.exit_code == 2, got.output
    lines = got.stderr.strip().splitlines()
    assert lines == [f"error: controller flaky ({flaky}) produced a non-finite command for "
                     "drone 0 at t = 10.2 s"], got.stderr  # fmt: skip
    shown = run("plot", str(out))
    assert shown.exit_code == 0, shown.output
    assert "incomplete run: records up to t = 10 s (controller flaky" in shown.output
    summary = run("summary", str(out))
    assert summary.exit_code == 0 and "phi_corr" in summary.output, summary.output
    record = json.loads((out / "metrics.json").read_text())
    assert not record["complete"] and "non-finite command" in record["stopped"]
    resumed = run("--plugin", str(flaky), "run", "--resume", str(out))
    assert resumed.exit_code == 2 and "the run stopped" in resumed.stderr


def test_one_bad_drone_is_named_and_nothing_non_finite_is_recorded(flaky):
    from skyflock import simulate
    from skyflock.config import load_scenario

    plugins.allow(str(flaky))
    sc = load_scenario("tiny", [controller(flaky, fail=1, after=3, drone=7)])
    with pytest.raises(RunError, match=r"for drone 7 at t = 0.8 s"):
        simulate(sc)


def test_an_exception_in_a_controller_is_one_line_and_exit_2(flaky, tmp_path):
    args = ["run", "tiny", "--set", controller(flaky, fail=2, after=2), "--quiet", "--out"]
    got = run("--plugin", str(flaky), *args, str(tmp_path / "a"))
    assert got.exit_code == 2, got.output
    assert got.stderr.strip().splitlines() == [
        f"error: {flaky}: ValueError: boom (controller flaky, at t = 0.6 s)"
    ], got.stderr
    debug = run("--debug", "--plugin", str(flaky), *args, str(tmp_path / "b"))
    assert debug.exit_code == 2 and "Traceback" in debug.stderr


def test_a_plugin_run_is_read_without_the_plugin(flaky, tmp_path):
    """Copied elsewhere with the plugin deleted: plot, view, animate, summary and
    load_trajectory read it from another folder, without --plugin and without importing it;
    the run folder keeps the plugin's parameters, name, sha256 and a copy of its source."""
    work = tmp_path / "work"
    work.mkdir()
    source = work / "mine.py"
    shutil.copy(flaky, source)
    made = run("--plugin", "mine.py", "run", "tiny", "--set", 'controller={module = "mine.py"}',
               "--set", "run.duration=4", "--quiet", "--out", "r", cwd=work)  # fmt: skip
    assert made.exit_code == 0, made.output
    record = json.loads((work / "r" / "controller.json").read_text())
    assert record["name"] == "flaky" and record["params"]["speed"] == 2.0
    assert (work / "r" / "controller" / "mine.py").read_text() == source.read_text()
    import hashlib

    assert record["sha256"] == hashlib.sha256(source.read_bytes()).hexdigest()
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(work / "r", elsewhere / "copy")
    shutil.rmtree(work)
    code = textwrap.dedent("""
        import sys
        from skyflock.cli import app
        from skyflock.metrics import summary
        from skyflock.record import load_trajectory
        for args in (["plot", "copy"], ["summary", "copy"], ["view", "copy"],
                     ["animate", "copy", "--max-frames", "3"]):
            try:
                app(args, prog_name="skyflock")
            except SystemExit as done:
                assert done.code in (0, None), (args, done.code)
        out = summary(load_trajectory("copy"))
        assert abs(out["fitness"] - out["fitness"]) == 0  # finite: the recorded preferred speed
        loaded = [m for m in sys.modules if m.startswith("skyflock_plugin_")]
        assert not loaded, loaded
    """)  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != plugins.ENV}
    done = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_resume_refuses_a_changed_plugin(flaky, tmp_path):
    source = tmp_path / "flaky_copy.py"  # another stem: flaky.py is loaded in this process
    shutil.copy(flaky, source)
    out = tmp_path / "r"
    args = ["--plugin", str(source), "run", "tiny", "--set", controller(source, fail=1, after=60),
            "--quiet", "--checkpoint-every", "0", "--out", str(out)]  # fmt: skip
    assert run(*args).exit_code == 2
    manifest = out / "trajectory.parts" / "run.json"
    body = json.loads(manifest.read_text())
    del body["stopped"]  # as if the run had been killed there
    manifest.write_text(json.dumps(body))
    source.write_text(source.read_text() + "\n# edited\n")
    refused = run("--plugin", str(source), "run", "--resume", str(out))
    assert refused.exit_code == 2 and "changed since the run started" in refused.stderr


def test_a_sweep_records_the_failing_task_and_runs_the_others(flaky, tmp_path):
    from skyflock.sweep import Sweep, run_sweep, store
    from skyflock.sweep.spec import Axis

    plugins.allow(str(flaky))
    sweep = Sweep("tiny", (controller(flaky, after=10), "run.duration=4"),
                  (Axis("controller.fail", "list", (0, 1)),), 1, 0)  # fmt: skip
    counts = run_sweep(sweep, tmp_path / "s", workers=1)
    assert counts["failed"] == 1 and counts["done"] == 1, counts
    errors = [f["error"] for f in store.failures(tmp_path / "s")]
    assert len(errors) == 1 and "produced a non-finite command" in errors[0], errors


def test_an_environment_reports_a_non_finite_state():
    from skyflock.config import load_scenario
    from skyflock.envs import Swarm

    sw = Swarm(load_scenario("tiny", ["run.duration=2"]), neighbours=3)
    sw.reset(seed=1)
    sw.st.vel[5, 1] = np.inf
    with pytest.raises(RunError, match="the state of drone 5 turned non-finite"):
        sw.step(np.zeros((12, 2)))
