"""A Trajectory is an ``xarray.Dataset`` with dims (time, agent, axis).

Variables: ``pos`` (m), ``vel`` (m/s), ``active`` (bool), the kernel counters per record
interval, ``off_time`` (s) and ``off_cause`` per agent, ``battery`` (J) with a power model,
``target`` (m) with a mission, and per-time metrics added by ``skyflock.metrics``.
Attributes hold the full scenario as TOML, the root seed and the skyflock version, so a
file says how it was made.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from skyflock.config import Scenario, validate
from skyflock.record import netcdf, parts
from skyflock.record.atomic import atomic_path
from skyflock.record.netcdf import check_space
from skyflock.record.recording import Recording
from skyflock.record.variables import (
    BOOL_ATTR,
    final_state,
    for_file,
    global_attrs,
    record_variables,
)

Trajectory = xr.Dataset


def to_trajectory(rec: Recording) -> Trajectory:
    """Wrap a :class:`Recording` into a Dataset (arrays are not copied).

    An interrupted recording keeps only its records and has ``attrs["complete"] = 0``.
    The variables are ``record.variables.record_variables``, in that order.
    """
    complete = rec.complete
    rec = rec.filled()
    off_time, off_cause = final_state(rec.times, rec.final.off_time, rec.final.off_cause)
    variables = record_variables(rec.scenario, rec.times, rec.counters,
                                 rec.active.sum(axis=1), rec.pos, rec.vel, rec.active,
                                 off_time, off_cause, rec.target, rec.battery,
                                 rec.estimate, rec.links_heard,
                                 None if rec.links_from is None
                                 else np.concatenate(rec.links_from))  # fmt: skip
    return dataset(variables, global_attrs(rec.scenario, complete, rec.stopped, rec.controller))


def dataset(variables: list[netcdf.Variable], attrs: dict) -> Trajectory:
    """A Dataset of ``variables`` in their order (a variable named after its only dimension
    is a coordinate)."""
    ds = xr.Dataset(attrs=attrs)
    for v in variables:
        item = (v.dims, v.data, v.attrs)
        if v.dims == (v.name,):
            ds = ds.assign_coords({v.name: item})
        else:
            ds[v.name] = item
    return ds


def scenario_of(traj: Trajectory) -> Scenario:
    """The scenario a trajectory was made from (from its attributes), read without importing
    an outside controller's code (``config.validate`` with ``code=False``)."""
    import tomllib

    recorded = json.loads(traj.attrs["controller"]) if "controller" in traj.attrs else None
    return validate(tomllib.loads(traj.attrs["scenario"]), code=False, recorded=recorded)


def save_trajectory(traj: Trajectory, path: str | Path) -> Path:
    """Write to NetCDF-4 atomically (a temporary name, then renamed); booleans are stored
    as int8. Written by ``record.netcdf`` (h5netcdf, no dask): the file xarray's
    ``to_netcdf(engine="h5netcdf")`` writes."""
    path = Path(path)
    variables = for_file([netcdf.Variable(name, v.dims, v.values, dict(v.attrs))
                          for name, v in traj.variables.items()])  # fmt: skip
    check_space(path.parent, netcdf.nbytes(variables))
    with atomic_path(path) as tmp:
        netcdf.write(tmp, variables, dict(traj.attrs))
    return path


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
        if var.attrs.get(BOOL_ATTR):
            traj[name] = var.astype(bool)
            del traj[name].attrs[BOOL_ATTR]
    return traj
