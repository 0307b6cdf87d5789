"""Run a scenario and write its results folder as it goes; resume a killed run (used by the
CLI and the tests).

A run folder while the run goes (``record.parts``)::

    scenario.toml                 the scenario
    trajectory.parts/             run.json, the parts NNNNNN.npz and checkpoint.npz

and when it ends: ``trajectory.nc`` (the parts assembled, ``complete = 1``), ``metrics.json``
and ``overview.png``; the parts folder is removed. Every file is replaced atomically.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from skyflock.config import Scenario, dump_toml
from skyflock.errors import FileError, RunError

CHECKPOINT_EVERY = 10.0  # s of wall-clock time between two parts (and checkpoints)
CHECKPOINT_SHARE = 0.05  # checkpoints take at most this share of the wall-clock time
PART_BYTES = 256 * 2**20  # at most this many bytes of records are held before a part is written
OUTPUTS = ("trajectory.nc", "metrics.json", "overview.png")


def run_and_save(
    sc: Scenario,
    out: Path,
    progress: bool = True,
    threads: int | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY,
):
    """Simulate ``sc``; write trajectory.nc, metrics.json, scenario.toml and overview.png.

    The records are written as they are made: a part every ``checkpoint_every`` seconds of
    wall-clock time (0: at every record), with a checkpoint to resume from at most as often
    (``checkpoint_gap``), so a run killed at any moment keeps all but the records since its
    last part (``load_trajectory(out)`` reads them, marked incomplete) and ``resume_run``
    continues it from its last checkpoint.
    Ctrl-C stops the simulation early; what was recorded until then is written as a part
    too, ``metrics.json`` says ``"complete": false`` and the run can be resumed.
    Returns ({label: path}, steady-state summary).
    """
    from skyflock.record import parts
    from skyflock.record.atomic import write_atomic
    from skyflock.sim.controllers.registry import provenance
    from skyflock.sim.run import check_memory, records

    check_memory(sc)
    out.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:  # an earlier run's results would be taken for this run's
        (out / name).unlink(missing_ok=True)
    write_atomic(out / "scenario.toml", dump_toml(sc))
    controller = provenance(sc)
    if controller:
        keep_source(out, controller)
    parts.start(out / parts.PARTS, sc, records(sc), controller)
    return _go(sc, out, None, progress, threads, checkpoint_every)


def keep_source(out: Path, controller: dict) -> None:
    """An outside controller's provenance in the run folder: ``controller.json`` (name,
    module, sha256 of its source, parameters, capabilities) and a copy of the source file,
    ``controller/<file name>``. Reading the run needs neither (the trajectory holds the
    same record); they say what made it, and which code a resume must find again."""
    from skyflock.record.atomic import write_atomic

    source = Path(controller["file"])
    copy = out / "controller" / source.name
    copy.parent.mkdir(exist_ok=True)
    write_atomic(copy, source.read_text(encoding="utf-8"))
    record = controller | {"copy": str(copy.relative_to(out))}
    write_atomic(out / "controller.json", json.dumps(record, indent=1))


def resume_run(
    out: Path,
    progress: bool = True,
    threads: int | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY,
):
    """Continue the run of folder ``out`` (killed or stopped) from its last checkpoint, and
    write its results as :func:`run_and_save` does; the result is bit-identical to the run
    never stopped. FileError if ``out`` is not an unfinished run of this skyflock version
    with its scenario unchanged. Returns ({label: path}, steady-state summary).
    """
    from skyflock import __version__
    from skyflock.record import parts
    from skyflock.sim.run import check_memory, checkpoint_from

    out = Path(out)
    folder = out / parts.PARTS
    if not folder.is_dir():
        if (out / "trajectory.nc").is_file():
            raise FileError(out, "the run is complete: nothing to resume")
        raise FileError(out, "not the folder of an unfinished skyflock run (no trajectory.parts)")
    body = parts.manifest(folder)
    if body.get("stopped"):
        raise FileError(out, f"the run stopped ({body['stopped']}): fix that and rerun it")
    if body.get("skyflock_version") != __version__:
        raise FileError(out, f"the run was made by skyflock {body.get('skyflock_version')}, "
                        f"this is {__version__}: rerun it")  # fmt: skip
    try:
        sc = parts.scenario(folder, code=True)  # a resume runs the controller's code
    except ValueError as exc:
        raise FileError(folder / parts.MANIFEST, f"its scenario is no longer valid: {exc}") from exc
    check_same_controller(out, sc, body.get("controller"))
    toml = out / "scenario.toml"
    saved = toml.read_text() if toml.is_file() else None
    if saved != body["scenario"] or dump_toml(sc) != body["scenario"]:
        raise FileError(toml, "the scenario changed since the run started: rerun it")
    check_memory(sc)
    arrays = parts.read_checkpoint(folder)
    start = None if arrays is None else checkpoint_from(sc, arrays)
    parts.drop_from(folder, 0 if start is None else int(arrays["records"]))
    return _go(sc, out, start, progress, threads, checkpoint_every)


def check_same_controller(out: Path, sc: Scenario, recorded: dict | None) -> None:
    """A resume goes on with the code the run started with: FileError if the outside
    controller's source changed since (its sha256 differs from the recorded one)."""
    from skyflock.sim.controllers.registry import provenance

    now = provenance(sc)
    if recorded and (now is None or now["sha256"] != recorded.get("sha256")):
        where = now["file"] if now else recorded.get("file")
        raise FileError(out, f"the controller's source {where} changed since the run started "
                        f"(sha256 {recorded.get('sha256', '')[:12]}... then, "
                        f"{(now or {}).get('sha256', '')[:12]}... now): rerun it, or "
                        f"restore the file (a copy: {out / 'controller'})")  # fmt: skip


def _go(sc: Scenario, out: Path, start, progress: bool, threads, checkpoint_every: float):
    """Simulate from ``start`` (a ``sim.run.Checkpoint``, None: t = 0), writing parts and
    checkpoints, then the results."""
    from skyflock import kernel_cache
    from skyflock.record import parts, to_trajectory

    folder = out / parts.PARTS
    if progress and not kernel_cache.is_warm():
        print("compiling the simulation kernels (first run only, about 20 s)...", file=sys.stderr)
    stopped = None
    try:
        if progress:
            _with_progress(sc, start, lambda bar: _write_parts(sc, folder, start, bar, threads,
                                                               checkpoint_every))  # fmt: skip
        else:
            _write_parts(sc, folder, start, None, threads, checkpoint_every)
    except RunError as exc:  # the records so far stay, as an incomplete run
        stopped = exc
        parts.mark_stopped(folder, str(exc))
    rec = parts.read_recording(folder)
    if stopped is None and not rec.complete:
        print(f"interrupted at t = {rec.times[rec.recorded - 1]:g} s: the records so far are "
              f"in {folder}; go on with: skyflock run --resume {out}",
              file=sys.stderr)  # fmt: skip
    results = _results(to_trajectory(rec), out, folder)
    if stopped is not None:
        raise stopped
    return results


def _write_parts(sc: Scenario, folder: Path, start, progress, threads, checkpoint_every):
    """Run the time loop, writing the records held as a part every ``checkpoint_every`` s of
    wall-clock time (and when PART_BYTES of them are held, and at the end) and, with a part,
    a checkpoint when :func:`checkpoint_gap` has passed since the last one. Ctrl-C writes
    the records made so far as a part."""
    from skyflock.record import parts
    from skyflock.sim.run import (
        build_model,
        checkpoint_arrays,
        new_recording,
        record_bytes,
        record_into,
        records,
        snapshots,
    )

    model = build_model(sc)
    n_rec = records(sc)
    first = 0 if start is None else start.step // round(sc.run.record_interval / sc.run.dt) + 1
    size = max(1, PART_BYTES // record_bytes(sc, model))  # records held at most
    buf = new_recording(sc, model, first, max(0, min(size, n_rec - first)))
    rows, last_part = 0, time.perf_counter()
    last_checkpoint, gap = last_part, checkpoint_every
    try:
        for snap in snapshots(sc, model, progress, threads, start):
            record_into(buf, rows, snap)
            buf.final, rows = snap.checkpoint.state, rows + 1
            if rows < buf.times.shape[0] and time.perf_counter() - last_part < checkpoint_every:
                continue
            parts.write_part(folder, first, buf, rows)
            first, rows, last_part = snap.record + 1, 0, time.perf_counter()
            if last_part - last_checkpoint >= gap and snap.record < n_rec - 1:
                cp = checkpoint_arrays(snap.checkpoint) | {"records": snap.record + 1}
                parts.write_checkpoint(folder, cp)
                last_checkpoint = time.perf_counter()
                gap = checkpoint_gap(checkpoint_every, last_checkpoint - last_part)
            buf = new_recording(sc, model, first, max(0, min(size, n_rec - first)))
    except (KeyboardInterrupt, RunError) as exc:
        if rows:
            parts.write_part(folder, first, buf, rows)
        if isinstance(exc, RunError):
            raise


def checkpoint_gap(checkpoint_every: float, cost: float) -> float:
    """Wall-clock s from one checkpoint to the next: ``checkpoint_every``, or longer when
    writing one took ``cost`` s, so that checkpoints take at most CHECKPOINT_SHARE of the
    time (a large swarm's state is ~580 bytes per drone); 0: a checkpoint with every part."""
    return 0.0 if checkpoint_every == 0 else max(checkpoint_every, cost / CHECKPOINT_SHARE)


def _results(traj, out: Path, folder: Path):
    """Metrics, trajectory.nc (when complete), metrics.json and overview.png of a run."""
    from skyflock.metrics import add_time_series, summary
    from skyflock.metrics.summary import fitness_note
    from skyflock.record import parts, save_trajectory, scenario_of
    from skyflock.record.atomic import atomic_path, write_atomic
    from skyflock.viz.overview import overview

    complete = bool(traj.attrs["complete"])
    traj = add_time_series(traj)
    summ = summary(traj)
    paths = {"trajectory": folder}
    if complete:
        paths["trajectory"] = save_trajectory(traj, out / "trajectory.nc")
        parts.remove(folder)
    record = {"summary": summ, "seed": int(traj.attrs["seed"]), "complete": complete}
    notes = {"stopped": traj.attrs.get("stopped"), "fitness_note": fitness_note(scenario_of(traj))}
    record |= {key: text for key, text in notes.items() if text}
    paths["metrics"] = write_atomic(out / "metrics.json", json.dumps(record, indent=2))
    paths["plot"] = out / "overview.png"
    with atomic_path(paths["plot"], keep_suffix=True) as tmp:
        overview(traj, tmp)
    return paths, summ


def _with_progress(sc: Scenario, start, work):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn("[bold]simulating"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s simulated"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, transient=True) as bar:
        done = 0.0 if start is None else start.step * sc.run.dt
        task = bar.add_task("run", total=sc.run.duration, completed=done)
        return work(lambda k, n: bar.update(task, completed=k * sc.run.dt))
