"""The variables of a trajectory, in order: names, dimensions, units and descriptions.

One list serves both the xarray Dataset (``trajectory.to_trajectory``) and the NetCDF file
that ``skyflock run`` writes without xarray (``record.netcdf``), so the two hold the same
variables in the same order. numpy only.

A per-record array may be given as a :class:`Blank` (shape and dtype, no data): the file
writer then creates it empty and fills it block by block.
"""

from __future__ import annotations

import json
from typing import NamedTuple

import numpy as np

from skyflock import __version__
from skyflock.config import Scenario, dump_toml
from skyflock.record.netcdf import Variable
from skyflock.record.recording import (
    ACC_COLL_EVENTS,
    ACC_COLL_STEPS,
    ACC_LINKS_OK,
    ACC_PAIRS_IN_RANGE,
    ACC_REFRESHES,
    ACC_VIEW_AGE_STEPS,
    ACC_VIEW_SIZE,
)

AXES = ("x", "y", "z")
BOOL_ATTR = "skyflock_bool"  # booleans are stored as int8 with this attribute set to 1


class Blank(NamedTuple):
    """A per-record array not in memory: its shape and dtype."""

    shape: tuple[int, ...]
    dtype: np.dtype


def _var(name: str, dims: tuple[str, ...], data, attrs: dict | None = None) -> Variable:
    if isinstance(data, Blank):
        return Variable(name, dims, None, attrs or {}, np.dtype(data.dtype), tuple(data.shape))
    return Variable(name, dims, data, attrs or {})


COUNTER_SERIES = ("collision_steps", "collision_events", "neighbors_in_range", "neighbors_heard",
                  "link_success", "neighbors_used", "link_age")  # fmt: skip


def counter_series(counters: np.ndarray, n_active: np.ndarray, dt: float) -> list[Variable]:
    """The per-time variables of the kernel counters (T, ACC_SIZE) summed over each record
    interval: collisions, neighbours in range and heard, link success, views and their age
    (s); ``n_active`` (T,): the active drones at each record; ``dt`` (s): the time step."""
    c = counters
    refreshes = c[:, ACC_REFRESHES]
    agents = np.maximum(n_active, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        in_range = c[:, ACC_PAIRS_IN_RANGE] / (refreshes * agents)
        heard = c[:, ACC_LINKS_OK] / (refreshes * agents)
        success = c[:, ACC_LINKS_OK] / c[:, ACC_PAIRS_IN_RANGE]
        used = c[:, ACC_VIEW_SIZE] / (refreshes * agents)
        age = dt * c[:, ACC_VIEW_AGE_STEPS] / c[:, ACC_VIEW_SIZE]
    t = ("time",)
    return [
        _var("collision_steps", t, c[:, ACC_COLL_STEPS],
             {"long_name": "colliding pairs summed over the steps of the interval"}),
        _var("collision_events", t, c[:, ACC_COLL_EVENTS],
             {"long_name": "pairs that came closer than r_coll during the interval"}),
        _var("neighbors_in_range", t, in_range,
             {"long_name": "mean agents within comm range per agent and refresh"}),
        _var("neighbors_heard", t, heard,
             {"long_name": "mean neighbours whose message arrived, per agent and refresh"}),
        _var("link_success", t, success,
             {"long_name": "fraction of in-range links that delivered"}),
        _var("neighbors_used", t, used,
             {"long_name": "mean neighbours in the view (heard now or held), per agent"}),
        _var("link_age", t, age,
             {"units": "s", "long_name": "mean age of the neighbours' data in the views"}),
    ]  # fmt: skip


def record_variables(
    sc: Scenario,
    times: np.ndarray,
    counters: np.ndarray,
    n_active: np.ndarray,
    pos,
    vel,
    active,
    off_time: np.ndarray,
    off_cause: np.ndarray,
    target: np.ndarray | None = None,
    battery=None,
    estimate=None,
    links_heard=None,
    links_from=None,
) -> list[Variable]:
    """The recorded variables of a trajectory of T records, N drones, D axes, in order.

    pos, vel (T, N, D) in m and m/s, active (T, N), battery (T, N) in J, estimate
    (T, N, D + 1): arrays or :class:`Blank`; times (T,) s; counters (T, ACC_SIZE); n_active
    (T,); off_time (N,) s (NaN: still flying at the last record), off_cause (N,); target
    (T, D) m; links_heard (T, N) int32 and links_from (M,) int32 (``run.record_links``:
    the senders heard, record after record, receiver after receiver; an array or
    :class:`Blank`). Those of them that are None are left out.
    """
    n, dim = pos.shape[1], pos.shape[2]
    rec = ("time", "agent")
    out = [
        _var("pos", (*rec, "axis"), pos, {"units": "m"}),
        _var("vel", (*rec, "axis"), vel, {"units": "m/s"}),
        _var("active", rec, active),
        *counter_series(counters, n_active, sc.run.dt),
        _var("time", ("time",), times, {"units": "s"}),
        _var("agent", ("agent",), np.arange(n)),
        _var("axis", ("axis",), np.array(AXES[:dim])),
    ]
    if target is not None:
        out.append(_var("target", ("time", "axis"), target, {"units": "m", "long_name": "target"}))
    if battery is not None:
        out.append(_var("battery", rec, battery,
                        {"units": "J", "long_name": "battery energy left"}))  # fmt: skip
    if estimate is not None:
        out.append(_var("fault_estimate", (*rec, "param"), estimate,
                        {"long_name": "estimated additive fault alpha (m/s^2) per axis, then "
                         "multiplicative beta; NaN: not identifiable"}))  # fmt: skip
        out.append(_var("param", ("param",),
                        np.array([f"alpha_{a}" for a in AXES[:dim]] + ["beta"])))  # fmt: skip
    if links_heard is not None:
        out.append(_var("links_heard", rec, links_heard,
                        {"long_name": "senders heard at the last refresh before the record "
                         "(run.record_links)"}))  # fmt: skip
    if links_from is not None:
        if not isinstance(links_from, Blank):
            links_from = np.asarray(links_from).astype(np.int32)
        out.append(_var("links_from", ("link",), links_from,
                        {"long_name": "who was heard (links_heard per record and receiver "
                         "splits it: record after record, receiver after receiver)"}))  # fmt: skip
    out.append(
        _var(
            "off_time",
            ("agent",),
            off_time,
            {"units": "s", "long_name": "time the drone left the flock (NaN: never)"},
        )
    )
    out.append(
        _var(
            "off_cause",
            ("agent",),
            off_cause,
            {"long_name": "why it left: 0 still flying, 1 battery, 2 crash"},
        )
    )
    return out


def final_state(times: np.ndarray, off_time: np.ndarray, off_cause: np.ndarray):
    """(off_time, off_cause) (N,) as a trajectory holds them: leaving after the last record
    (``times[-1]``) is not seen, so those drones read NaN and 0."""
    seen = off_time <= times[-1]
    return np.where(seen, off_time, np.nan), np.where(seen, off_cause, 0)


def global_attrs(sc: Scenario, complete: bool, stopped: str = "",
                 controller: dict | None = None) -> dict:  # fmt: skip
    """A trajectory's attributes: the full scenario as TOML, the root seed, the skyflock
    version, the steps per record and whether every record was made; why the run stopped
    early (``errors.RunError``) if it did, and an outside controller's provenance (JSON:
    what reading the run needs without its code, ``registry.provenance``)."""
    out = {
        "scenario": dump_toml(sc),
        "seed": sc.run.seed,
        "skyflock_version": __version__,
        "steps_per_record": round(sc.run.record_interval / sc.run.dt),
        "complete": int(complete),
    }
    if stopped:
        out["stopped"] = stopped
    if controller:
        out["controller"] = json.dumps(controller)
    return out


def for_file(variables: list[Variable]) -> list[Variable]:
    """The variables as a file stores them: booleans as int8 with BOOL_ATTR = 1."""
    out = []
    for v in variables:
        dtype = np.asarray(v.data).dtype if v.data is not None else np.dtype(v.dtype)
        if dtype == np.bool_:
            data = None if v.data is None else np.asarray(v.data).astype(np.int8)
            v = Variable(v.name, v.dims, data, {**v.attrs, BOOL_ATTR: 1}, np.dtype(np.int8),
                         v.shape)  # fmt: skip
        out.append(v)
    return out
