"""The viewer's data and page, its command, its server and the sweep-task viewer (no browser:
tests/test_viewer_browser.py drives the page in Chromium)."""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest
from typer.testing import CliRunner

from skyflock.api import simulate
from skyflock.cli import app
from skyflock.config import load_scenario
from skyflock.metrics import add_time_series
from skyflock.metrics.graph import graph_metrics
from skyflock.record import save_trajectory
from skyflock.viewer import payload
from skyflock.viewer.page import read_document, write_page
from skyflock.viewer.serve import make_server, url_of

runner = CliRunner()


@pytest.fixture(scope="module")
def tiny_traj():
    return simulate(load_scenario("tiny", ["run.duration=6"]))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, tiny_traj):
    out = tmp_path_factory.mktemp("view") / "tiny"
    out.mkdir()
    save_trajectory(tiny_traj, out / "trajectory.nc")
    return out


@pytest.fixture(scope="module")
def doc(tmp_path_factory, tiny_traj):
    page = write_page([(tiny_traj, "tiny")], tmp_path_factory.mktemp("page") / "view.html")
    return read_document(page)


# --- data -----------------------------------------------------------------------------------


def test_positions_round_trip_within_the_quantisation_step(doc, tiny_traj):
    run = doc["runs"][0]
    pos = payload.unblob(run["arrays"]["pos"])
    assert pos.shape == tiny_traj.pos.shape
    step = np.asarray(run["arrays"]["pos"]["scale"])  # m per int16 step, per axis
    err = np.abs(pos - tiny_traj.pos.values).max(axis=(0, 1))
    assert np.all(err <= 0.5 * step + 1e-9), (err, step)
    span = np.ptp(tiny_traj.pos.values.reshape(-1, 2), axis=0)
    assert np.all(step <= span / 65534 * 1.0001)  # the box is the data's, not larger


def test_velocities_round_trip(doc, tiny_traj):
    vel = payload.unblob(doc["runs"][0]["arrays"]["vel"])
    vmax = np.abs(tiny_traj.vel.values).max()
    assert np.abs(vel - tiny_traj.vel.values).max() <= 0.5 * vmax / payload.VEL_LEVELS + 1e-12


@pytest.mark.parametrize("dtype", ["int16", "uint8", "uint16", "float32"])
@pytest.mark.parametrize(
    "encoding", [(), ("deflate",), ("delta", "deflate"), ("delta", "delta", "shuffle", "deflate")]
)
def test_blob_encodings_round_trip(dtype, encoding):
    rng = np.random.default_rng(1)
    info = np.iinfo(dtype) if dtype != "float32" else None
    if info is None and "delta" in encoding:
        with pytest.raises(ValueError, match="integer"):
            payload.blob(np.zeros(3), dtype, encoding=encoding)
        return
    if info is None:
        values = rng.normal(size=(9, 5, 3)).astype(dtype)
    else:  # the whole range: deltas wrap around
        values = rng.integers(info.min, info.max, size=(9, 5, 3), endpoint=True).astype(dtype)
    b = payload.blob(values, dtype, encoding=encoding)
    assert b.get("encoding", []) == list(encoding)
    np.testing.assert_array_equal(payload.unblob(b), values)


def test_deltas_make_smooth_motion_smaller():
    """Second differences along time, byte planes and deflate beat the plain int16 bytes
    and deflate alone, for drones flying smoothly (60 records of 200 drones)."""
    rng = np.random.default_rng(2)
    vel = 8.0 * rng.normal(size=(1, 200, 2)) + np.cumsum(0.3 * rng.normal(size=(60, 200, 2)), 0)
    pos = np.cumsum(vel, axis=0)
    centre, half = payload.box(pos)
    q = payload.quantise(pos, centre, half)
    size = {enc: len(payload.blob(q, "int16", encoding=enc)["data"])
            for enc in [(), ("deflate",), ("delta", "delta", "shuffle", "deflate")]}  # fmt: skip
    packed = size[("delta", "delta", "shuffle", "deflate")]
    assert packed < 0.6 * size[()] and packed < 0.7 * size[("deflate",)], size


def test_quantise_clips_and_maps_the_box_to_the_int16_range():
    x = np.array([[-1.0, 10.0], [3.0, 30.0], [np.nan, 20.0]])
    centre, half = payload.box(x)
    np.testing.assert_allclose(centre, [1.0, 20.0])
    q = payload.quantise(x, centre, half)
    assert q.dtype == np.int16
    np.testing.assert_array_equal(q[:, 0], [-32767, 32767, 0])  # NaN -> the centre
    np.testing.assert_array_equal(q[:, 1], [-32767, 32767, 0])


def test_status_codes_from_active_and_off_cause():
    active = np.array([[True, True, True, True], [True, False, False, False]])
    cause = np.array([0, 1, 2, 0])  # flying, battery, crash, left for no recorded reason
    codes = payload.status_codes(active, cause)
    np.testing.assert_array_equal(codes[0], [payload.FLYING] * 4)
    np.testing.assert_array_equal(codes[1], [payload.FLYING, payload.LANDED, payload.CRASHED,
                                             payload.OFF])  # fmt: skip


def test_cluster_labels_are_the_components_within_range():
    # two groups 500 m apart, a chain 0-1-2 within 10 m steps, and an inactive drone
    pos = np.array([[[0.0, 0.0], [9.0, 0.0], [18.0, 0.0], [500.0, 0.0], [505.0, 0.0],
                     [1.0, 1.0]]])  # fmt: skip
    active = np.array([[True, True, True, True, True, False]])
    labels = payload.cluster_labels(pos, active, 10.0, 0.0)
    np.testing.assert_array_equal(labels[0], [0, 0, 0, 1, 1, payload.NO_CLUSTER])


def test_cluster_labels_agree_with_graph_metrics(tiny_traj):
    sc = load_scenario("tiny")
    for radius in (sc.comms.range, 12.0):  # the default, and one that splits the flock
        labels = payload.cluster_labels(tiny_traj.pos.values, tiny_traj.active.values,
                                        radius, 0.0)  # fmt: skip
        counts = [len(set(row[row != payload.NO_CLUSTER])) for row in labels]
        expected = graph_metrics(tiny_traj, radius=radius).n_clusters.values
        np.testing.assert_array_equal(counts, expected)
    assert max(counts) > 1  # the small radius did split it: the check can fail


def test_series_are_the_metrics_values(doc, tiny_traj):
    full = add_time_series(tiny_traj)
    got = {s["key"]: s for s in doc["runs"][0]["series"]}
    keys = ["phi_corr", "phi_vel", "min_distance", "n_active", "n_clusters", "link_success"]
    assert list(got) == keys
    for key, s in got.items():
        values = np.array([np.nan if v is None else v for v in s["values"]])
        np.testing.assert_allclose(values, full[key].values, equal_nan=True)
    assert got["link_success"]["values"][0] is None  # NaN at t = 0 (no interval yet)
    assert got["link_success"]["interval"] and not got["phi_vel"]["interval"]
    # fixed ranges for bounded quantities, the data's for the others
    assert got["link_success"]["range"] == [0.0, 1.0]
    assert got["n_active"]["range"] == [0.0, 12.0] and got["n_active"]["integer"]
    assert got["phi_vel"]["range"] == [0.0, None]
    low = np.nanmin(full["phi_corr"].values)
    assert got["phi_corr"]["range"] == ([-1.0, 1.0] if low < 0 else [0.0, 1.0])


def test_document_fields(doc, tiny_traj):
    assert doc["format"] == "skyflock-viewer" and doc["version"] == payload.FORMAT_VERSION
    run = doc["runs"][0]
    assert run["agents"] == 12 and run["records"] == 7 and run["dims"] == 2
    assert run["arena"] == {"shape": "square", "size": 200.0}
    assert run["comms_range"] == 100.0 and run["period"] == 0.0
    assert run["scenario"] == tiny_traj.attrs["scenario"]
    assert run["target"] is None and run["complete"] is True
    assert run["every"] == 1 and run["records_total"] == 7
    assert "battery" not in run["arrays"]
    assert "cluster" not in run["arrays"]  # the page computes the clusters it shows
    np.testing.assert_allclose(run["time"], tiny_traj.time.values)


def test_battery_and_target_are_kept():
    sc = load_scenario("tiny", ["run.duration=3", 'vehicle.power_model="rotary_wing"',
                                'mission.kind="waypoints"',
                                "mission.waypoints=[[0.0, 0.0], [50.0, 0.0]]"])  # fmt: skip
    traj = simulate(sc)
    run = payload.encode_run(traj, "w")
    left = payload.unblob(run["arrays"]["battery"])
    expected = traj.battery.values / sc.vehicle.battery_energy
    assert np.abs(left - expected).max() <= 0.5 / 255 + 1e-12
    np.testing.assert_allclose(run["target"], traj["target"].values)
    assert run["mission"]["waypoints"] == [[0.0, 0.0], [50.0, 0.0]]


def test_every_keeps_every_kth_record_and_the_last(tiny_traj):
    run = payload.encode_run(tiny_traj, "t", every=3)
    np.testing.assert_allclose(run["time"], tiny_traj.time.values[::3])  # 0, 3, 6: 6 is last
    assert payload.unblob(run["arrays"]["pos"]).shape[0] == 3
    run = payload.encode_run(tiny_traj, "t", every=4)
    np.testing.assert_allclose(run["time"], tiny_traj.time.values[[0, 4, 6]])
    assert run["every"] == 4 and run["records_total"] == 7


def test_every_auto_keeps_the_page_below_its_budget(tiny_traj, monkeypatch):
    assert payload.encode_run(tiny_traj, "t", every=None)["every"] == 1  # small: all of it
    per_record = payload.raw_bytes(1, 12, 2)
    monkeypatch.setattr(payload, "AUTO_BYTES", 3 * per_record)  # room for 3 records of 7
    run = payload.encode_run(tiny_traj, "t", every=None)
    assert run["every"] == 3 and run["records"] == 3
    assert payload.raw_bytes(run["records"], 12, 2) <= payload.AUTO_BYTES


def test_two_runs_list_the_scenario_keys_that_differ(tiny_traj):
    other = tiny_traj.copy()
    other.attrs["scenario"] = tiny_traj.attrs["scenario"].replace("seed = 0", "seed = 7")
    run_a, run_b = (payload.encode_run(t, n) for t, n in ((tiny_traj, "a"), (other, "b")))
    doc = payload.document([run_a, run_b])
    assert doc["differences"] == [{"key": "run.seed", "values": [0, 7]}]
    assert "differences" not in payload.document([run_a])


def test_a_page_too_large_is_refused_with_the_way_out():
    with pytest.raises(ValueError, match="--every"):
        payload.check_size(10_000, 1_000_000, 3)


def test_the_page_is_self_contained(run_dir):
    result = runner.invoke(app, ["view", str(run_dir)])
    assert result.exit_code == 0, result.output
    page = run_dir / "view.html"
    assert f"view: {page}" in result.output
    html = page.read_text()
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", html)  # nothing fetched
    assert not re.search(r"https?://", html.replace(run_dir.name, ""))
    assert html.count("</script>") == 2  # the data and the script, nothing closed early
    assert "{{" not in html.split('<script id="skyflock-data"')[0]  # every placeholder filled


def test_text_cannot_break_out_of_the_page(tiny_traj, tmp_path):
    nasty = "</script><script>alert(1)</script> {{data}} <!--"
    traj = tiny_traj.copy()
    traj.attrs["scenario"] = tiny_traj.attrs["scenario"] + f"\n# {nasty}\n"
    page = write_page([(traj, nasty)], tmp_path / "nasty.html")
    html = page.read_text()
    assert html.count("</script>") == 2
    assert "<title>skyflock: &lt;/script&gt;" in html
    run = read_document(page)["runs"][0]
    assert run["name"] == nasty and run["scenario"].endswith(f"# {nasty}\n")


# --- command --------------------------------------------------------------------------------


def test_view_of_a_trajectory_file_and_two_runs(run_dir, tmp_path):
    out = tmp_path / "one.html"
    result = runner.invoke(app, ["view", str(run_dir / "trajectory.nc"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert read_document(out)["runs"][0]["name"] == "tiny"
    result = runner.invoke(app, ["view", str(run_dir), str(run_dir / "trajectory.nc")])
    assert result.exit_code == 0, result.output
    both = read_document(run_dir / "view-vs-tiny.html")
    assert [r["name"] for r in both["runs"]] == ["tiny", "tiny"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["view", "{tmp}/nowhere"], "no such run folder or trajectory file"),
        (["view", "{tmp}"], "holds no trajectory"),
        (["view", "{run}", "{run}", "{run}"], "one or two runs"),
        (["view", "{run}", "--every", "0"], "--every: got 0"),
        (["view", "{run}", "--serve", "--port", "99999"], "--port: got 99999"),
    ],
)
def test_view_errors_are_one_line(args, message, run_dir, tmp_path):
    args = [a.format(tmp=tmp_path, run=run_dir) for a in args] + ["--out", str(tmp_path / "v.html")]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "v.html").exists()  # refused before anything was written


# --- server ---------------------------------------------------------------------------------


def test_server_serves_the_page_on_localhost_only(tmp_path):
    page = tmp_path / "view.html"
    page.write_text("<!DOCTYPE html><p>hello</p>")
    server = make_server(page, 0)
    assert server.server_address[0] == "127.0.0.1"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = url_of(server, page)
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert reply.status == 200
            assert reply.headers["Content-Type"].startswith("text/html")
            assert reply.read() == page.read_bytes()
        with urllib.request.urlopen(url.rsplit("/", 1)[0] + "/", timeout=10) as reply:
            assert reply.read() == page.read_bytes()
        with pytest.raises(urllib.error.HTTPError) as missing:
            urllib.request.urlopen(url.rsplit("/", 1)[0] + "/etc/passwd", timeout=10)
        assert missing.value.code == 404
    finally:
        server.shutdown()
        server.server_close()


def test_a_taken_port_is_a_clear_error(tmp_path):
    page = tmp_path / "view.html"
    page.write_text("x")
    first = make_server(page, 0)
    try:
        with pytest.raises(ValueError, match="--port"):
            make_server(page, first.server_address[1])
    finally:
        first.server_close()


# --- a sweep's task -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    from skyflock.sweep import store
    from skyflock.sweep.spec import Sweep, expand, parse_axis

    directory = tmp_path_factory.mktemp("sweep")
    sweep = Sweep("tiny", ("run.duration=3",), (parse_axis("grid", "comms.range=40,100"),))
    tasks = expand(sweep)
    store.create(directory, sweep, tasks)  # nothing run: the viewer runs the task itself
    return directory, sweep, tasks


def test_sweep_view_runs_the_task_again_from_its_seed(sweep_dir):
    directory, sweep, tasks = sweep_dir
    task = tasks[1]
    result = runner.invoke(app, ["sweep", "view", str(directory), task.task_id])
    assert result.exit_code == 0, result.output
    assert "simulated again" in result.output
    run = read_document(directory / f"view-{task.task_id}.html")["runs"][0]
    expected = simulate(load_scenario("tiny", task.overrides(sweep)))
    assert run["comms_range"] == task.params["comms.range"]
    step = np.asarray(run["arrays"]["pos"]["scale"])
    assert np.all(np.abs(payload.unblob(run["arrays"]["pos"]) - expected.pos.values) <= step)


def test_sweep_view_uses_a_kept_trajectory(sweep_dir, tiny_traj):
    directory, _, tasks = sweep_dir
    task = tasks[0]
    save_trajectory(tiny_traj, directory / "trajectories" / f"{task.task_id}.nc")
    result = runner.invoke(app, ["sweep", "view", str(directory), task.task_id])
    assert result.exit_code == 0, result.output
    assert "simulated again" not in result.output
    run = read_document(directory / f"view-{task.task_id}.html")["runs"][0]
    assert run["records"] == tiny_traj.sizes["time"]  # the kept 6 s run, not a new 3 s one


def test_sweep_view_of_an_unknown_task(sweep_dir):
    directory, _, tasks = sweep_dir
    result = runner.invoke(app, ["sweep", "view", str(directory), "nope"])
    assert result.exit_code == 2
    assert "sweep view: got 'nope'" in result.output and tasks[0].task_id in result.output
    result = runner.invoke(app, ["sweep", "view", str(directory)])
    assert result.exit_code == 2 and "a task id" in result.output


def test_json_of_the_page_has_no_nan(doc):
    json.dumps(doc, allow_nan=False)  # null for NaN: the browser's JSON.parse accepts it


def default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_run_view_writes_the_page_and_serves_it(tmp_path):
    """``skyflock run --view``: after the run, view.html is written and served on 127.0.0.1
    until Ctrl-C (no display here, so no browser is opened)."""
    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    cmd = [sys.executable, "-m", "skyflock.cli", "run", "tiny", "--set", "run.duration=2",
           "--out", str(out), "--quiet", "--view"]  # fmt: skip
    # Ctrl-C reaches the child even when pytest itself was started with SIGINT ignored (a
    # background job of a non-interactive shell): the ignore would be inherited
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env | {"PYTHONUNBUFFERED": "1"},
                            preexec_fn=default_sigint)  # fmt: skip
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    try:
        seen = []
        while not seen or not seen[-1].startswith("serving:"):
            seen.append(lines.get(timeout=300))  # a guard against a hang, not a speed limit
        assert f"view: {out / 'view.html'}" in "".join(seen)
        url = seen[-1].split()[1]
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert reply.read() == (out / "view.html").read_bytes()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    assert proc.returncode == 0


def test_write_viewer_reads_a_run_folder(run_dir, tmp_path):
    from skyflock.viewer import write_viewer

    page = write_viewer([run_dir], tmp_path / "api.html")
    assert read_document(page)["runs"][0]["records"] == 7
    with pytest.raises(OSError, match="no such run folder"):
        write_viewer([tmp_path / "missing"])
