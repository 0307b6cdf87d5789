"""Run a scenario and write its results folder as it goes; resume a killed run (used by the
CLI and the tests).

A run folder while the run goes (``record.parts``)::

    scenario.toml                 the scenario
    trajectory.parts/             run.json, the parts NNNNNN.npz and checkpoint.npz

and when it ends: ``trajectory.nc`` (the parts assembled, ``complete = 1``), ``metrics.json``
and ``overview.png``; the parts folder is removed. Every file is replaced atomically.

The parts and checkpoints are written by a thread while the time loop goes on
(:class:`_Writer`), and the metrics of each part on another once it is written
(``metrics.summary.RunMetrics``); at the end the parts are read once for the figure's data,
which a second process draws (``viz.drawer``) while this one writes trajectory.nc with
h5netcdf part by part (``record.netcdf``): the command loads neither xarray nor matplotlib,
and never holds the whole trajectory.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from skyflock.config import Scenario, dump_toml
from skyflock.errors import FileError, RunError

CHECKPOINT_EVERY = 10.0  # s of wall-clock time between two parts (and checkpoints)
CHECKPOINT_SHARE = 0.05  # checkpoints take at most this share of the wall-clock time
PART_BYTES = 256 * 2**20  # at most this many bytes of records are held before a part is written
COPY_SHARE = 0.25  # a checkpoint is copied (and written beside the loop) up to this share of RAM
OUTPUTS = ("trajectory.nc", "metrics.json", "overview.png")


Report = Callable[[dict[str, Path], dict[str, float]], None]


def run_and_save(
    sc: Scenario,
    out: Path,
    progress: bool = True,
    threads: int | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY,
    report: Report | None = None,
):
    """Simulate ``sc``; write trajectory.nc, metrics.json, scenario.toml and overview.png.

    The records are written as they are made: a part every ``checkpoint_every`` seconds of
    wall-clock time (0: at every record), with a checkpoint to resume from at most as often
    (``checkpoint_gap``), so a run killed at any moment keeps all but the records since its
    last part (``load_trajectory(out)`` reads them, marked incomplete) and ``resume_run``
    continues it from its last checkpoint.
    Ctrl-C stops the simulation early; what was recorded until then is written as a part
    too, ``metrics.json`` says ``"complete": false`` and the run can be resumed.
    ``report(paths, summary)`` is called as soon as they are known, before the figure is
    finished. Returns ({label: path}, steady-state summary) once every file is written.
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
    return _go(sc, out, None, progress, threads, checkpoint_every, report)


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
    report: Report | None = None,
):
    """Continue the run of folder ``out`` (killed or stopped) from its last checkpoint, and
    write its results as :func:`run_and_save` does; the result is bit-identical to the run
    never stopped. FileError if ``out`` is not an unfinished run of this skyflock version
    with its scenario unchanged. Returns ({label: path}, steady-state summary).
    """
    from skyflock import __version__
    from skyflock.record import parts
    from skyflock.record.code import fingerprint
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
    if body.get("code", fingerprint()) != fingerprint():  # runs from before kept no code
        raise FileError(out, f"the run was started by other code ({body['code']}; this is "
                        f"{fingerprint()}): its rest would not continue the same run, rerun "
                        "it")  # fmt: skip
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
    return _go(sc, out, start, progress, threads, checkpoint_every, report)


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


def _go(sc: Scenario, out: Path, start, progress: bool, threads, checkpoint_every: float,
        report: Report | None):  # fmt: skip
    """Simulate from ``start`` (a ``sim.run.Checkpoint``, None: t = 0), writing parts and
    checkpoints, then the results."""
    from skyflock import kernel_cache
    from skyflock.record import parts
    from skyflock.viz import drawer as figure

    folder = out / parts.PARTS
    drawer = figure.take()  # imports matplotlib in a second process while this one simulates
    stopped = None
    try:
        stream = _Stream(sc)
        for _, path in parts.blocks(folder):  # a resumed run: the records made before
            stream.add(parts.read_part(path))
        if progress and not kernel_cache.is_warm():
            print("compiling the simulation kernels (first run only, about 20 s)...",
                  file=sys.stderr)  # fmt: skip
        try:
            if progress:
                _with_progress(
                    sc,
                    start,
                    lambda bar: _write_parts(
                        sc, folder, start, bar, threads, checkpoint_every, stream.add
                    ),
                )
            else:
                _write_parts(sc, folder, start, None, threads, checkpoint_every, stream.add)
        except RunError as exc:  # the records so far stay, as an incomplete run
            stopped = exc
            parts.mark_stopped(folder, str(exc))
        results = _results(sc, out, folder, stream, drawer, None if stopped else report,
                           str(stopped or ""))  # fmt: skip
    finally:
        stream.pool.shutdown(cancel_futures=True)
        drawer.close()
    if stopped is not None:
        raise stopped
    return results


class _Stream:
    """The summary's metrics (``metrics.summary.RunMetrics``) and the figure's bounds
    (``viz.figure_data.xy_bounds``) of every record, computed in record order on a thread
    as the parts are written."""

    def __init__(self, sc: Scenario):
        from skyflock.metrics.summary import RunMetrics
        from skyflock.sim.run import records

        self.metrics = RunMetrics(sc, records(sc))
        self.bounds = np.empty((records(sc), 4))
        self.pool = ThreadPoolExecutor(max_workers=1)
        self.jobs = []
        self.links = 0  # senders recorded so far (run.record_links = "lists")

    def add(self, part: dict[str, np.ndarray]) -> None:
        """A part's records (``record.parts.write_part``'s arrays), after the earlier ones."""
        if "links_from" in part:
            self.links += part["links_from"].shape[0]
        self.jobs.append(self.pool.submit(self._add, part))

    def _add(self, part: dict[str, np.ndarray]) -> None:
        from skyflock.viz.figure_data import xy_bounds

        first = self.metrics.recorded
        self.bounds[first : first + part["pos"].shape[0]] = xy_bounds(part["pos"])
        self.metrics.add(part["pos"], part["vel"], part["active"], part["counters"],
                         part.get("battery"), part.get("target"))  # fmt: skip

    def result(self, recorded: int):
        """(RunMetrics, bounds) of the first ``recorded`` records, once computed."""
        for job in self.jobs:
            job.result()
        if self.metrics.recorded != recorded:
            raise RuntimeError(f"metrics of {self.metrics.recorded} records for {recorded}")
        return self.metrics, self.bounds[:recorded]


def _write_parts(sc: Scenario, folder: Path, start, progress, threads, checkpoint_every,
                 on_part: Callable[[dict], None]):  # fmt: skip
    """Run the time loop, writing the records held as a part every ``checkpoint_every`` s of
    wall-clock time (and when PART_BYTES of them are held, and at the end) and, with a part,
    a checkpoint when :func:`checkpoint_gap` has passed since the last one; ``on_part``
    gets each part's arrays once it is written. Ctrl-C writes the records made so far as a
    part. The files are written by a :class:`_Writer` thread while the loop goes on."""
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
    writer = _Writer(folder, on_part)
    try:
        for snap in snapshots(sc, model, progress, threads, start):
            record_into(buf, rows, snap)
            buf.final, rows = snap.checkpoint.state, rows + 1
            if rows < buf.times.shape[0] and time.perf_counter() - last_part < checkpoint_every:
                continue
            writer.part(first, buf, rows)
            first, rows, last_part = snap.record + 1, 0, time.perf_counter()
            if last_part - last_checkpoint >= gap and snap.record < n_rec - 1:
                cost = writer.checkpoint_done()  # s the last one took to write (0: none yet)
                gap = checkpoint_gap(checkpoint_every, cost) if cost else gap
                if last_part - last_checkpoint >= gap:
                    cp = checkpoint_arrays(snap.checkpoint) | {"records": snap.record + 1}
                    writer.checkpoint(cp)
                    last_checkpoint = time.perf_counter()
            buf = new_recording(sc, model, first, max(0, min(size, n_rec - first)))
    except (KeyboardInterrupt, RunError) as exc:
        if rows:
            writer.part(first, buf, rows)
        writer.finish()
        if isinstance(exc, RunError):
            raise
    finally:
        writer.finish()


class _Writer:
    """Writes a run's parts and checkpoints on a thread, in the order they are handed over,
    so the time loop does not wait for the disk (a checkpoint of 10^6 drones is ~580 MB, 2-4 s
    of writing and fsync). A part is written from its buffer (the loop takes a new one); a
    checkpoint from a copy of the state (the loop goes on changing it), one at a time into
    the same arrays, so one copy is held (a state above COPY_SHARE of the RAM is written
    from the state itself, the loop waiting). An error of the thread (a full disk) is raised
    in the loop at the next hand-over, or by :meth:`finish`."""

    def __init__(self, folder: Path, on_part: Callable[[dict], None]):
        self.folder, self.on_part = folder, on_part
        self.pool = ThreadPoolExecutor(max_workers=1)
        self.parts: list = []
        self.last_checkpoint = None  # its future: the seconds it took to write
        self.copy: dict[str, np.ndarray] = {}  # the checkpoint's arrays as handed over

    def part(self, first: int, buf, rows: int) -> None:
        """Write records first .. first + rows - 1, rows 0 .. rows - 1 of ``buf`` (whose
        ``final`` is the state at the last of them), then hand them to ``on_part``."""
        from skyflock.record import parts

        st = buf.final  # off_time and off_cause go into the part: copied, the loop goes on
        buf.final = parts.Final(st.off_time.copy(), st.off_cause.copy())
        self.parts.append(self.pool.submit(self._part, first, buf, rows))
        while len(self.parts) > 2 or (self.parts and self.parts[0].done()):
            self.parts.pop(0).result()  # at most two buffers held; errors raised here

    def _part(self, first: int, buf, rows: int) -> None:
        from skyflock.record import parts

        self.on_part(parts.write_part(self.folder, first, buf, rows))

    def checkpoint_done(self) -> float:
        """Wait for the last checkpoint to be written; the seconds it took (0: none yet)."""
        done, self.last_checkpoint = self.last_checkpoint, None
        return 0.0 if done is None else done.result()

    def checkpoint(self, arrays: dict[str, np.ndarray]) -> None:
        """Write a checkpoint (``sim.run.checkpoint_arrays``) after the parts handed over."""
        from skyflock.sim.run import physical_memory

        self.checkpoint_done()  # so the last copy is free: it is reused when it fits
        if not self.copy and sum(np.asarray(v).nbytes for v in arrays.values()) > (
                COPY_SHARE * physical_memory()):  # fmt: skip
            # too large to hold twice: written from the state, the loop waits for it
            self.last_checkpoint = self.pool.submit(self._checkpoint, arrays)
            self.last_checkpoint.result()
            return
        for name, value in arrays.items():
            value, kept = np.asarray(value), self.copy.get(name)
            if kept is None or kept.shape != value.shape or kept.dtype != value.dtype:
                self.copy[name] = np.array(value)  # a first copy page-faults: ~1 CPU s at 10^6
            else:
                np.copyto(kept, value)
        self.last_checkpoint = self.pool.submit(self._checkpoint, dict(self.copy))

    def _checkpoint(self, arrays: dict[str, np.ndarray]) -> float:
        from skyflock.record import parts

        t0 = time.perf_counter()
        parts.write_checkpoint(self.folder, arrays)
        return time.perf_counter() - t0

    def finish(self) -> None:
        """Wait for every file handed over (raises the thread's error, if any)."""
        self.pool.shutdown(wait=True)
        jobs = [*self.parts, *filter(None, [self.last_checkpoint])]
        self.parts, self.last_checkpoint = [], None
        for job in jobs:
            job.result()


def checkpoint_gap(checkpoint_every: float, cost: float) -> float:
    """Wall-clock s from one checkpoint to the next: ``checkpoint_every``, or longer when
    writing one took ``cost`` s, so that checkpoints take at most CHECKPOINT_SHARE of the
    time (a large swarm's state is ~580 bytes per drone); 0: a checkpoint with every part."""
    return 0.0 if checkpoint_every == 0 else max(checkpoint_every, cost / CHECKPOINT_SHARE)


def _results(sc: Scenario, out: Path, folder: Path, stream: _Stream, drawer, report,
             stopped: str = ""):  # fmt: skip
    """metrics.json, overview.png and (when complete) trajectory.nc of a run whose records
    are in the parts ``folder``: the parts are read once for the figure (drawn by
    ``drawer``), and once more, one at a time, into trajectory.nc. ``stopped``: why the run
    stopped early (``errors.RunError``), said in metrics.json."""
    from skyflock.metrics.summary import fitness_note
    from skyflock.record import parts
    from skyflock.record.atomic import write_atomic
    from skyflock.record.variables import final_state
    from skyflock.viz.figure_data import OverviewParts

    blocks = parts.blocks(folder)
    if not blocks:
        raise FileError(folder, "the run was stopped before its first records were written")
    cache = {} if len(blocks) > 1 else {blocks[0][1]: parts.read_part(blocks[0][1])}

    def read(path):
        return cache[path] if path in cache else parts.read_part(path)

    last = read(blocks[-1][1])
    recorded = blocks[-1][0] + last["times"].shape[0]
    metrics, bounds = stream.result(recorded)
    complete = recorded == metrics.times.shape[0]
    if not complete and not stopped:
        print(f"interrupted at t = {metrics.times[recorded - 1]:g} s: the records so far are "
              f"in {folder}; go on with: skyflock run --resume {out}",
              file=sys.stderr)  # fmt: skip
    metrics.finish(*final_state(metrics.times[:recorded], last["off_time"], last["off_cause"]))
    series = {k: metrics.column(k) for k in ("phi_corr", "phi_vel", "min_distance", "nn_mean",
                                             "n_active")}  # fmt: skip
    figure = OverviewParts(sc, recorded, series, bounds)
    for _, path in blocks:
        part = read(path)
        figure.add(part["pos"], part["vel"], part["active"], part.get("battery"),
                   part.get("target"))  # fmt: skip
    paths = {"trajectory": folder, "metrics": out / "metrics.json", "plot": out / "overview.png"}
    drawer.draw(figure.data(), paths["plot"])
    summ = metrics.summary()
    if complete:
        provenance = parts.manifest(folder).get("controller")  # an outside controller's
        paths["trajectory"] = _write_netcdf(out / "trajectory.nc", metrics, stream.links, blocks,
                                            read, provenance)  # fmt: skip
        parts.remove(folder)
    record = {"summary": summ, "seed": sc.run.seed, "complete": complete}
    notes = {"stopped": stopped, "fitness_note": fitness_note(sc)}
    record |= {key: text for key, text in notes.items() if text}
    write_atomic(paths["metrics"], json.dumps(record, indent=2))
    if report is not None:
        report(paths, summ)
    drawer.wait()
    return paths, summ


def _write_netcdf(path: Path, metrics, n_links: int, blocks, read,
                  controller: dict | None = None) -> Path:  # fmt: skip
    """trajectory.nc of a complete run, the records copied part by part from the parts
    folder's ``blocks`` (read by ``read``), the series from ``metrics`` and, with
    ``run.record_links = "lists"``, the ``n_links`` senders part by part too; the file
    ``save_trajectory(add_time_series(load_trajectory(folder)))`` would write (with an
    outside controller's provenance ``controller`` among its attributes)."""
    from skyflock.metrics.series import SERIES
    from skyflock.record import netcdf
    from skyflock.record.atomic import atomic_path
    from skyflock.record.variables import Blank, for_file, global_attrs, record_variables

    sc, n_t = metrics.sc, metrics.recorded
    first = read(blocks[0][1])
    blank = {
        name: Blank((n_t, *first[name].shape[1:]), first[name].dtype)
        for name in ("pos", "vel", "active", "battery", "estimate", "links_heard")
        if name in first
    }
    who = Blank((n_links,), np.dtype(np.int32)) if "links_from" in first else None
    variables = record_variables(sc, metrics.times, metrics.counters, metrics.column("n_active"),
                                 blank["pos"], blank["vel"], blank["active"],
                                 metrics.off_time, metrics.off_cause, metrics.target_rows,
                                 blank.get("battery"), blank.get("estimate"),
                                 blank.get("links_heard"), who)  # fmt: skip
    variables += [netcdf.Variable(name, ("time",), metrics.column(name), attrs)
                  for name, attrs in SERIES if name in metrics.cols]  # fmt: skip
    variables = for_file(variables)
    netcdf.check_space(path.parent, netcdf.nbytes(variables))
    names = {"pos": "pos", "vel": "vel", "active": "active", "battery": "battery",
             "estimate": "fault_estimate", "links_heard": "links_heard"}  # fmt: skip
    with (
        atomic_path(path) as tmp,
        netcdf.Writer(tmp, variables, global_attrs(sc, True, controller=controller)) as out,
    ):
        filled = 0
        for start, part_path in blocks:
            part = read(part_path)
            rows = slice(start, start + part["times"].shape[0])
            for name in blank:
                data = part[name]
                out.fill(names[name], rows, data.astype(np.int8) if data.dtype == bool else data)
            if who is not None and part["links_from"].shape[0]:
                size = part["links_from"].shape[0]
                out.fill("links_from", slice(filled, filled + size), part["links_from"])
                filled += size
    return path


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
