"""Sweeps on a real Dask LocalCluster (loopback): determinism, failures, kill and resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from skyflock.errors import ConfigError
from skyflock.sweep import Sweep, expand, parse_axis, resume, run_sweep, store

BASE = ("run.duration=4", "swarm.count=6")


def _sweep(*axes: str, replicates: int = 2, seed: int = 5) -> Sweep:
    return Sweep("tiny", BASE, tuple(parse_axis("grid", a) for a in axes), replicates, seed)


def _rows(directory: Path) -> pd.DataFrame:
    return store.table(directory).drop(columns=["wall_s", "code"])


def test_seeds_come_from_the_task_identity_not_the_order():
    small = {(tuple(t.params.items()), t.replicate): t.seed
             for t in expand(_sweep("comms.delay=0,0.5"))}  # fmt: skip
    big = {(tuple(t.params.items()), t.replicate): t.seed
           for t in expand(_sweep("comms.delay=1,0.5,0"))}  # fmt: skip
    assert all(big[k] == v for k, v in small.items())  # same task, same seed
    assert len(set(big.values())) == len(big)
    assert len(expand(_sweep("comms.delay=0,1", "swarm.speed=1,2,3", replicates=3))) == 18


def test_list_axes_zip_and_lhs_fills_every_stratum():
    sw = Sweep("tiny", BASE, (parse_axis("list", "comms.delay=0,0.5,1"),
                              parse_axis("list", "swarm.speed=1,2,3")))  # fmt: skip
    assert [(t.params["comms.delay"], t.params["swarm.speed"]) for t in expand(sw)] == [
        (0, 1),
        (0.5, 2),
        (1, 3),
    ]
    lhs = Sweep("tiny", BASE, (parse_axis("lhs", "swarm.speed=0:2"),), samples=8)
    speeds = sorted(t.params["swarm.speed"] for t in expand(lhs))
    assert [int(s // 0.25) for s in speeds] == list(range(8))


@pytest.mark.parametrize(
    ("make", "field"),
    [(lambda: expand(_sweep("swarm.colour=1,2")), "swarm.colour"),
     (lambda: parse_axis("grid", "comms.delay="), "--grid comms.delay"),
     (lambda: parse_axis("random", "comms.delay=a:b"), "--random comms.delay"),
     (lambda: parse_axis("lhs", "comms.delay=2:1"), "--lhs comms.delay"),
     (lambda: expand(Sweep("tiny", BASE, (parse_axis("list", "comms.delay=0,1"),
                                          parse_axis("list", "swarm.speed=1")))), "--list"),
     (lambda: expand(Sweep("tiny", BASE, (parse_axis("random", "comms.delay=0:1"),))),
      "--samples")],
)  # fmt: skip
def test_bad_sweeps_are_config_errors(make, field):
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.field.startswith(field)


def test_unreachable_scheduler_is_a_config_error(tmp_path):
    start = time.perf_counter()
    with pytest.raises(ConfigError, match="--scheduler"):
        run_sweep(_sweep("comms.delay=0"), tmp_path / "s", scheduler="tcp://127.0.0.1:9")
    assert time.perf_counter() - start < 30


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted two-worker run of the sweep the kill tests interrupt."""
    out = tmp_path_factory.mktemp("reference")
    counts = run_sweep(_sweep("comms.delay=0,0.5", "swarm.speed=1,2"), out, workers=2, batch=1)
    assert counts == {"tasks": 8, "done": 8, "failed": 0, "pending": 0, "stale": 0}
    return _rows(out)


def test_one_worker_and_two_workers_give_the_same_table(tmp_path, reference):
    run_sweep(_sweep("comms.delay=0,0.5", "swarm.speed=1,2"), tmp_path, workers=1)
    pd.testing.assert_frame_equal(_rows(tmp_path), reference)
    assert np.isfinite(reference["phi_corr"]).all()


def test_a_finished_sweep_leaves_no_worker_processes(tmp_path):
    """An experiment runs many sweeps in one process: each LocalCluster must shut down."""
    import multiprocessing

    before = {p.pid for p in multiprocessing.active_children()}
    for k in range(2):
        run_sweep(_sweep("swarm.speed=1,2", replicates=1), tmp_path / str(k), workers=2)
    time.sleep(0.5)
    assert {p.pid for p in multiprocessing.active_children()} <= before


def test_a_failing_task_is_recorded_and_the_others_finish(tmp_path):
    counts = run_sweep(_sweep("swarm.min_separation=1,900", replicates=1), tmp_path, workers=2)
    assert counts == {"tasks": 2, "done": 1, "failed": 1, "pending": 0, "stale": 0}
    (fail,) = store.failures(tmp_path)
    assert fail["params"] == {"swarm.min_separation": 900} and "ConfigError" in fail["error"]


def _kill_group(proc):
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def test_killed_client_resumes_without_duplicates(tmp_path, reference):
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "skyflock.cli", "sweep", "tiny", "--set", "run.duration=4",
           "--set", "swarm.count=6", "--grid", "comms.delay=0,0.5", "--grid", "swarm.speed=1,2",
           "--replicates", "2", "--seed", "5", "--out", str(out), "--workers", "1",
           "--batch", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.time() + 120
    while len(store.done_ids(out)) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    _kill_group(proc)
    part = store.status(out)
    assert 2 <= part["done"] < 8  # killed part-way
    counts = resume(out, workers=2)
    assert counts["done"] == 8 and counts["pending"] == 0
    pd.testing.assert_frame_equal(_rows(out), reference)


def test_a_resume_counts_results_of_other_code_and_can_run_them_again(tmp_path):
    """Rows record the code that computed them: a resume after the code changed keeps and
    counts the others' rows (the CLI says so in one line), and --rerun-stale runs them again."""
    from typer.testing import CliRunner

    from skyflock.cli.main import app
    from skyflock.record.code import fingerprint

    counts = run_sweep(_sweep("swarm.speed=1,2", replicates=1), tmp_path, workers=1)
    assert counts["stale"] == 0 and set(store.table(tmp_path).code) == {fingerprint()}
    before = _rows(tmp_path)
    older, oldest = sorted((tmp_path / "results").glob("*.parquet"))
    other = "skyflock 0.1.0, sources 000000000000"  # as other sources left it, changed numbers
    pd.read_parquet(older).assign(code=other, phi_corr=-1.0).to_parquet(older, index=False)
    pd.read_parquet(oldest).drop(columns="code").to_parquet(oldest, index=False)  # before codes
    assert store.status(tmp_path, code=fingerprint())["stale"] == 2
    shown = CliRunner().invoke(app, ["sweep", "status", str(tmp_path)])
    assert shown.exit_code == 0 and "stale 2" in shown.output
    assert "2 of the 2 finished runs were computed by other code" in shown.output
    kept = resume(tmp_path, workers=1)
    assert kept["stale"] == 2 and (store.table(tmp_path).phi_corr == -1.0).sum() == 1
    again = resume(tmp_path, workers=1, rerun_stale=True)
    assert again == {"tasks": 2, "done": 2, "failed": 0, "pending": 0, "stale": 0}
    pd.testing.assert_frame_equal(_rows(tmp_path), before)


def test_killed_worker_is_survived(tmp_path, reference):
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")  # fmt: skip
    with cluster, Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        killed = []

        def kill_one(counts):
            if counts["done"] >= 1 and not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        run_sweep(_sweep("comms.delay=0,0.5", "swarm.speed=1,2"), tmp_path,
                  scheduler=cluster.scheduler_address, batch=1, progress=kill_one)  # fmt: skip
    assert killed
    counts = resume(tmp_path, workers=1)  # anything the dead worker lost
    assert counts == {"tasks": 8, "done": 8, "failed": 0, "pending": 0, "stale": 0}
    pd.testing.assert_frame_equal(_rows(tmp_path), reference)


def test_a_sweep_declared_in_toml_equals_the_command_line(tmp_path):
    from skyflock.cli.sweep import build

    spec = tmp_path / "delay.toml"
    spec.write_text(
        '[sweep]\nbase = "tiny"\nset = ["run.duration=4", "swarm.count=6"]\n'
        'replicates = 2\nseed = 5\n[sweep.grid]\n"comms.delay" = [0, 0.5]\n'
    )
    from_file = build(str(spec), [], ["swarm.speed=1,2"], [], [], [], 0, None, None, False)
    assert expand(from_file) == expand(_sweep("comms.delay=0,0.5", "swarm.speed=1,2"))
    spec.write_text('[sweep]\nbase = "tiny"\ncolour = 3\n')
    with pytest.raises(ConfigError, match=r"sweep\.colour"):
        build(str(spec), [], [], [], [], [], 0, None, None, False)
