"""A run written as it goes: the folder ``RUN/trajectory.parts/`` of a run in progress or killed.

    run.json          the scenario (TOML), the skyflock version and the records of the whole run
    NNNNNN.npz        one part: records NNNNNN, NNNNNN + 1, ... (times, pos, vel, active,
                      counters, and target, battery, estimate when recorded) and off_time,
                      off_cause at its last record
    checkpoint.npz    the time loop's state at the last record of a part (``sim.run.Checkpoint``)

Every file is written to a temporary name and renamed (``record.atomic``), a part before the
checkpoint that follows it, so the folder always holds whole parts, contiguous from record 0,
and a checkpoint no later than the last of them. Reading it gives the records of the parts
with ``complete = 0``; a finished run replaces the folder with ``trajectory.nc``.
Nothing here imports the simulator: a checkpoint is a flat dict of arrays.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import NamedTuple

import numpy as np

from skyflock import __version__
from skyflock.config import Scenario, dump_toml, validate
from skyflock.errors import FileError
from skyflock.record import links
from skyflock.record.atomic import atomic_path, write_atomic
from skyflock.record.code import fingerprint
from skyflock.record.recording import Recording

PARTS = "trajectory.parts"  # the folder's name inside a run folder
MANIFEST = "run.json"
CHECKPOINT = "checkpoint.npz"
# per-record arrays of a part: the Recording's fields (None ones are not written)
RECORD_FIELDS = ("times", "pos", "vel", "active", "counters", "target", "battery", "estimate",
                 "links_heard")  # fmt: skip


class Final(NamedTuple):
    """What ``to_trajectory`` reads from the state at the last record: (N,) arrays."""

    off_time: np.ndarray  # s, NaN: still flying
    off_cause: np.ndarray  # 0 flying, 1 battery, 2 crash


def start(folder: Path, sc: Scenario, records: int, controller: dict | None = None) -> None:
    """Begin the parts folder of a new run (an earlier one there is removed); ``controller``:
    an outside controller's provenance (``registry.provenance``)."""
    remove(folder)
    folder.mkdir(parents=True)
    body = {"scenario": dump_toml(sc), "skyflock_version": __version__, "code": fingerprint(),
            "records": records}  # fmt: skip
    if controller:
        body["controller"] = controller
    write_atomic(folder / MANIFEST, json.dumps(body, indent=1))


def manifest(folder: Path) -> dict:
    """run.json of a parts folder (FileError if there is none)."""
    path = Path(folder) / MANIFEST
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise FileError(folder, f"not the parts folder of a skyflock run ({MANIFEST}: "
                        f"{exc.__class__.__name__})") from exc  # fmt: skip


def mark_stopped(folder: Path, why: str) -> None:
    """Say in run.json why the run stopped early (a non-finite state, a controller that
    raised): its parts are then an incomplete run that is not resumed."""
    body = manifest(folder) | {"stopped": why}
    write_atomic(folder / MANIFEST, json.dumps(body, indent=1))


def scenario(folder: Path, code: bool = False) -> Scenario:
    """The scenario of the run a parts folder belongs to; an outside controller is read as
    recorded, without its code, unless ``code`` (a resume runs it)."""
    import tomllib

    body = manifest(folder)
    return validate(tomllib.loads(body["scenario"]), code=code, recorded=body.get("controller"))


def _write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)
    return path


def part_name(first: int) -> str:
    return f"{first:06d}.npz"


def write_part(folder: Path, first: int, rec: Recording, rows: int) -> dict[str, np.ndarray]:
    """Write records first .. first + rows - 1, held in rows 0 .. rows - 1 of ``rec`` (a
    buffer), with ``rec.final``'s off_time and off_cause. Returns the part's per-record
    arrays (views of the buffer's rows)."""
    arrays = {name: getattr(rec, name)[:rows] for name in RECORD_FIELDS
              if getattr(rec, name) is not None}  # fmt: skip
    stored = arrays | {"off_time": rec.final.off_time, "off_cause": rec.final.off_cause}
    if rec.links_from is not None:  # the records' senders, flat (links_heard splits them)
        arrays["links_from"] = np.concatenate(rec.links_from[:rows]).astype(np.int32)
        stored["links_from"] = arrays["links_from"]
    _write_npz(folder / part_name(first), stored)
    return arrays


def write_checkpoint(folder: Path, arrays: dict[str, np.ndarray]) -> Path:
    """Replace the checkpoint (after the part it follows was written)."""
    return _write_npz(folder / CHECKPOINT, arrays)


def read_checkpoint(folder: Path) -> dict[str, np.ndarray] | None:
    """The checkpoint's arrays; None when the run was killed before its first part."""
    path = folder / CHECKPOINT
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def _parts(folder: Path) -> list[tuple[int, Path]]:
    found = [(int(p.stem), p) for p in folder.glob("[0-9]*.npz") if p.stem.isdigit()]
    return sorted(found)


def drop_from(folder: Path, first: int) -> None:
    """Remove the parts that begin at record ``first`` or later (before a resume)."""
    for start_at, path in _parts(folder):
        if start_at >= first:
            path.unlink()


def blocks(folder: Path) -> list[tuple[int, Path]]:
    """(first record, path) of the parts that hold the records contiguous from record 0
    (a gap ends them: what follows it is not part of this run's history)."""
    out, filled = [], 0
    for first, path in _parts(Path(folder)):
        if first != filled:
            break
        with np.load(path, allow_pickle=False) as data:
            filled += data["times"].shape[0]
        out.append((first, path))
    return out


def read_part(path: Path) -> dict[str, np.ndarray]:
    """Every array of one part (RECORD_FIELDS that it holds, off_time and off_cause)."""
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def read_recording(folder: Path) -> Recording:
    """The records of a parts folder, contiguous from record 0, as a Recording.

    ``recorded`` counts them; ``complete`` is True only if they are all the run's records.
    ``model`` is None and ``final`` holds the last part's off_time and off_cause.
    """
    folder = Path(folder)
    sc = scenario(folder)
    body = manifest(folder)
    total = int(body["records"])
    out: dict[str, np.ndarray] = {}
    who: list[np.ndarray] | None = None
    final, filled = None, 0
    for first, path in blocks(folder):
        data = read_part(path)
        rows = data["times"].shape[0]
        for name in RECORD_FIELDS:
            if name in data:
                block = data[name]
                if name not in out:  # room for every record of the run (pages on use)
                    out[name] = np.empty((total, *block.shape[1:]), block.dtype)
                out[name][first : first + rows] = block
        final = Final(data["off_time"], data["off_cause"])
        if "links_from" in data:
            who = (who or []) + links.split(data["links_heard"], data["links_from"])
        filled += rows
    if final is None:
        raise FileError(folder, "the run was stopped before its first records were written")
    times = np.arange(total) * round(sc.run.record_interval / sc.run.dt) * sc.run.dt
    return Recording(scenario=sc, times=times, pos=out["pos"], vel=out["vel"],
                     active=out["active"], counters=out["counters"], model=None, final=final,
                     target=out.get("target"), battery=out.get("battery"),
                     estimate=out.get("estimate"), recorded=filled,
                     links_heard=out.get("links_heard"),
                     links_from=None if who is None else who + [None] * (total - filled),
                     stopped=body.get("stopped", ""),
                     controller=body.get("controller"))  # fmt: skip


def remove(folder: Path) -> None:
    """Delete a parts folder (its run's trajectory.nc is written, or a new run starts):
    renamed first, so a kill while deleting never leaves half a parts folder."""
    if folder.is_dir():
        doomed = folder.with_name(f".{folder.name}.removed{os.getpid()}")
        os.replace(folder, doomed)
        shutil.rmtree(doomed, ignore_errors=True)
