"""A Trajectory is an ``xarray.Dataset`` with dims (time, agent, axis).

Variables: ``pos`` (m), ``vel`` (m/s), ``active`` (bool), the kernel counters per record
interval, ``off_time`` (s) and ``off_cause`` per agent, ``battery`` (J) with a power model,
``target`` (m) with a mission, and per-time metrics added by ``skyflock.metrics``.
Attributes hold the full scenario as TOML, the root seed and the skyflock version, so a
file says how it was made.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import xarray as xr

from skyflock import __version__
from skyflock.config import Scenario, dump_toml, validate
from skyflock.errors import FileError
from skyflock.record import parts
from skyflock.record.atomic import atomic_path
from skyflock.record.recording import (
    ACC_COLL_EVENTS,
    ACC_COLL_STEPS,
    ACC_LINKS_OK,
    ACC_PAIRS_IN_RANGE,
    ACC_REFRESHES,
    ACC_VIEW_AGE_STEPS,
    ACC_VIEW_SIZE,
    Recording,
)

Trajectory = xr.Dataset

AXES = ("x", "y", "z")


def to_trajectory(rec: Recording) -> Trajectory:
    """Wrap a :class:`Recording` into a Dataset (arrays are not copied).

    An interrupted recording keeps only its records and has ``attrs["complete"] = 0``.
    """
    complete = rec.complete
    rec = rec.filled()
    sc = rec.scenario
    dim = rec.pos.shape[2]
    c = rec.counters
    refreshes = c[:, ACC_REFRESHES]
    agents = np.maximum(rec.active.sum(axis=1), 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        in_range = c[:, ACC_PAIRS_IN_RANGE] / (refreshes * agents)
        heard = c[:, ACC_LINKS_OK] / (refreshes * agents)
        success = c[:, ACC_LINKS_OK] / c[:, ACC_PAIRS_IN_RANGE]
        used = c[:, ACC_VIEW_SIZE] / (refreshes * agents)
        age = sc.run.dt * c[:, ACC_VIEW_AGE_STEPS] / c[:, ACC_VIEW_SIZE]
    # counters: summed (or averaged) over the record interval that ends at ``time``
    ds = xr.Dataset(
        {
            "pos": (("time", "agent", "axis"), rec.pos, {"units": "m"}),
            "vel": (("time", "agent", "axis"), rec.vel, {"units": "m/s"}),
            "active": (("time", "agent"), rec.active),
            "collision_steps": (
                "time",
                c[:, ACC_COLL_STEPS],
                {"long_name": "colliding pairs summed over the steps of the interval"},
            ),
            "collision_events": (
                "time",
                c[:, ACC_COLL_EVENTS],
                {"long_name": "pairs that came closer than r_coll during the interval"},
            ),
            "neighbors_in_range": (
                "time",
                in_range,
                {"long_name": "mean agents within comm range per agent and refresh"},
            ),
            "neighbors_heard": (
                "time",
                heard,
                {"long_name": "mean neighbours whose message arrived, per agent and refresh"},
            ),
            "link_success": (
                "time",
                success,
                {"long_name": "fraction of in-range links that delivered"},
            ),
            "neighbors_used": (
                "time",
                used,
                {"long_name": "mean neighbours in the view (heard now or held), per agent"},
            ),
            "link_age": (
                "time",
                age,
                {"units": "s", "long_name": "mean age of the neighbours' data in the views"},
            ),
        },
        coords={
            "time": ("time", rec.times, {"units": "s"}),
            "agent": np.arange(rec.pos.shape[1]),
            "axis": list(AXES[:dim]),
        },
        attrs={
            "scenario": dump_toml(sc),
            "seed": sc.run.seed,
            "skyflock_version": __version__,
            "steps_per_record": round(sc.run.record_interval / sc.run.dt),
            "complete": int(complete),
        },
    )
    if rec.target is not None:
        ds["target"] = (("time", "axis"), rec.target, {"units": "m", "long_name": "target"})
    if rec.battery is not None:
        ds["battery"] = (("time", "agent"), rec.battery,
                         {"units": "J", "long_name": "battery energy left"})  # fmt: skip
    if rec.estimate is not None:
        ds["fault_estimate"] = (("time", "agent", "param"), rec.estimate,
                                {"long_name": "estimated additive fault alpha (m/s^2) per axis, "
                                 "then multiplicative beta; NaN: not identifiable"})  # fmt: skip
        ds = ds.assign_coords(param=[f"alpha_{a}" for a in AXES[:dim]] + ["beta"])
    if rec.links_heard is not None:
        ds["links_heard"] = (("time", "agent"), rec.links_heard,
                             {"long_name": "senders heard at the last refresh before the record "
                              "(run.record_links)"})  # fmt: skip
    if rec.links_from is not None:
        who = np.concatenate(rec.links_from).astype(np.int32)
        ds["links_from"] = ("link", who, {"long_name": "who was heard (links_heard per record "
                            "and receiver splits it: record after record, receiver after "
                            "receiver)"})  # fmt: skip
    seen = rec.final.off_time <= rec.times[-1]  # leaving after the last record is not seen
    ds["off_time"] = (
        "agent",
        np.where(seen, rec.final.off_time, np.nan),
        {"units": "s", "long_name": "time the drone left the flock (NaN: never)"},
    )
    ds["off_cause"] = (
        "agent",
        np.where(seen, rec.final.off_cause, 0),
        {"long_name": "why it left: 0 still flying, 1 battery, 2 crash"},
    )
    return ds


def scenario_of(traj: Trajectory) -> Scenario:
    """The scenario a trajectory was made from (from its attributes)."""
    import tomllib

    return validate(tomllib.loads(traj.attrs["scenario"]))


def save_trajectory(traj: Trajectory, path: str | Path) -> Path:
    """Write to NetCDF (h5netcdf engine), atomically (a temporary name, then renamed);
    booleans are stored as int8."""
    path = Path(path)
    out = traj.copy()
    for name, var in out.data_vars.items():
        if var.dtype == bool:
            out[name] = var.astype(np.int8)
            out[name].attrs["skyflock_bool"] = 1
    check_space(path.parent, out.nbytes)
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine="h5netcdf")
    return path


def check_space(folder: Path, nbytes: int) -> None:
    """Raise a FileError when ``folder``'s file system has less than ``nbytes`` (plus 5 %
    and 1 MiB for the NetCDF headers) free.

    Checked before writing, because HDF5 cannot clean up a file whose write failed on a full
    disk: h5py then crashes the interpreter at exit instead of raising.
    """
    need = int(1.05 * nbytes) + 2**20
    free = shutil.disk_usage(folder).free
    if free < need:
        cause = f"no space left for the trajectory: it needs {need / 2**20:.1f} MiB"
        raise FileError(folder, f"{cause}, {free / 2**20:.1f} MiB are free")


TRAJECTORY = "trajectory.nc"  # its name in a run folder


def load_trajectory(path: str | Path) -> Trajectory:
    """Read a trajectory written by :func:`save_trajectory`, or a run folder.

    A run folder gives its ``trajectory.nc``; that of a run still going or killed (no
    trajectory.nc, a ``trajectory.parts`` folder: ``record.parts``) gives the records
    written so far with ``attrs["complete"] = 0``. So does ``RUN/trajectory.nc`` of such a
    run, and the parts folder itself.
    """
    path = Path(path)
    if path.is_dir() and (path / TRAJECTORY).is_file():
        path = path / TRAJECTORY
    elif path.is_dir() and (path / parts.PARTS).is_dir():
        return to_trajectory(parts.read_recording(path / parts.PARTS))
    elif path.is_dir() and (path / parts.MANIFEST).is_file():
        return to_trajectory(parts.read_recording(path))
    elif not path.exists() and path.name == TRAJECTORY and (path.parent / parts.PARTS).is_dir():
        return to_trajectory(parts.read_recording(path.parent / parts.PARTS))
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        traj = ds.load()
    for name, var in traj.data_vars.items():
        if var.attrs.get("skyflock_bool"):
            traj[name] = var.astype(bool)
            del traj[name].attrs["skyflock_bool"]
    return traj
