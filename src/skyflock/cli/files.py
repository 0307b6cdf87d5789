"""The CLI's paths: which failures on them are the user's to fix, and the checks of the
folders and files a command is given (one line naming the path and the cause, exit code 2)."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import Any

from skyflock.errors import ConfigError, FileError, UserError

# A full disk or quota is never a bug, whatever path it is met on.
FULL = {errno.ENOSPC, errno.EDQUOT}

# Errors that readers raise on a damaged or foreign file (h5netcdf raises AttributeError on a
# truncated HDF5 file); anything else from reading a trajectory is a bug and keeps its traceback.
UNREADABLE = (OSError, ValueError, KeyError, AttributeError, TypeError)

TRAJECTORY_VARIABLES = ("pos", "vel", "active")


def user_paths(values: dict[str, Any]) -> list[Path]:
    """The absolute paths among a command's arguments (Path values and strings)."""
    return [Path(os.path.abspath(v)) for v in values.values()
            if isinstance(v, Path) or (isinstance(v, str) and v)]  # fmt: skip


def os_error_of_user(exc: OSError, paths: list[Path]) -> FileError | None:
    """``exc`` as a FileError when it is the user's to fix, else None (a bug).

    It is the user's when the file it names is one of ``paths``, inside one, or a folder that
    holds one (a file in the way of ``--out a/b``), or when the disk or quota is full.
    """
    cause = one_line(exc)
    named = [Path(os.path.abspath(f)) for f in (exc.filename, exc.filename2)
             if isinstance(f, str | os.PathLike) and str(f)]  # fmt: skip
    for f in named:
        if any(f == p or p in f.parents or f in p.parents for p in paths):
            return FileError(f, cause)
    if exc.errno in FULL:  # h5py and PIL do not say which file: name the folder written
        folders = [p for p in paths if p.is_dir()]
        return FileError((named or folders or [Path.cwd()])[0], cause)
    return None


def output_dir(path: Path) -> Path:
    """Create the output folder ``path`` (and its parents) and check that files can be
    written in it; a FileError names the path and the cause. Returns ``path``."""
    if path.exists() and not path.is_dir():
        raise FileError(path, "is a file, not a folder (give a new or existing folder)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FileError(path, f"cannot create the folder ({one_line(exc)})") from exc
    probe = path / f".skyflock-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise FileError(path, f"cannot write in the folder ({one_line(exc)})") from exc
    return path


def run_folder(run_dir: Path) -> Path:
    """What to load of a folder written by ``skyflock run``: its trajectory.nc, or the folder
    itself for a run killed or still going (its ``trajectory.parts``); FileError if neither."""
    from skyflock.record.parts import PARTS
    from skyflock.record.trajectory import TRAJECTORY

    if not run_dir.exists():
        raise FileError(run_dir, "no such folder (give a folder written by `skyflock run`)")
    if not run_dir.is_dir():
        raise FileError(run_dir, "is a file, not a folder written by `skyflock run`")
    if (run_dir / TRAJECTORY).is_file():
        return run_dir / TRAJECTORY
    if (run_dir / PARTS).is_dir():
        return run_dir
    raise FileError(run_dir, f"holds no {TRAJECTORY} nor {PARTS} (not a folder written by "
                    "`skyflock run`)")  # fmt: skip


def read_run(run_dir: Path):
    """The trajectory of a run folder, checked: it must be a skyflock trajectory whose
    scenario is valid. A file that is not one is a FileError naming it and the cause."""
    from skyflock.record import load_trajectory, scenario_of

    path = run_folder(run_dir)
    try:
        traj = load_trajectory(path)
    except UserError:  # a parts folder that is not one says so itself
        raise
    except UNREADABLE as exc:
        raise FileError(path, f"not a skyflock trajectory ({one_line(exc)})") from exc
    missing = [v for v in TRAJECTORY_VARIABLES if v not in traj]
    if missing or "scenario" not in traj.attrs:
        lacks = ", ".join([*missing, *(["the scenario attribute"] if "scenario" not in
                                        traj.attrs else [])])  # fmt: skip
        raise FileError(path, f"not a skyflock trajectory (it lacks {lacks})")
    try:
        scenario_of(traj)
    except ConfigError as exc:
        raise FileError(path, f"its scenario is not valid here ({exc})") from exc
    except (ValueError, TypeError) as exc:  # the attribute is not TOML
        raise FileError(path, f"its scenario attribute is not TOML ({one_line(exc)})") from exc
    return traj


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object skyflock wrote (an empty dict if the file is missing)."""
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}


def read_manifest(directory: Path, name: str, what: str, parse=None) -> dict[str, Any]:
    """The JSON object ``directory/name`` that marks a folder as ``what`` ("a sweep") folder.

    ``parse(body)``, when given, reads it as the library does; its KeyError, TypeError or
    ValueError (other than a ConfigError) means the manifest is not one.
    """
    path = directory / name
    if not directory.is_dir():
        raise FileError(directory, f"no such folder (give {what} folder)")
    if not path.is_file():
        raise FileError(directory, f"holds no {name} (not {what} folder)")
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(body, dict):
            raise TypeError("not a JSON object")
        if parse is not None:
            parse(body)
    except ConfigError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise FileError(path, f"not {what} manifest ({one_line(exc)})") from exc
    return body


def one_line(exc: BaseException) -> str:
    """One line: the OS's words for an errno, else the first line of the message."""
    if isinstance(exc, OSError) and exc.errno:
        return os.strerror(exc.errno)
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
