"""A recorded run as the viewer's data: plain JSON with the big arrays quantised and base64.

The format is documented in ``docs/viewer.md`` (version ``FORMAT_VERSION``) so that other
tools can write it. Positions are int16 per axis relative to the run's bounding box
(error at most a 65535th of the box's largest side, per axis), velocities int16 relative to
the largest velocity component; status, cluster labels and battery are small integers per
drone and record. The per-time series come from ``skyflock.metrics``; nothing is recomputed
in the browser but the links and neighbour counts of the frame on screen.
"""

from __future__ import annotations

import base64
import math

import numpy as np

from skyflock.errors import ConfigError
from skyflock.metrics import add_time_series
from skyflock.metrics.graph import cluster_labels as graph_cluster_labels
from skyflock.record import Trajectory, scenario_of
from skyflock.record.recording import BATTERY, CRASH

FORMAT = "skyflock-viewer"
FORMAT_VERSION = 1
INT16_MAX = 32767
NO_CLUSTER = 65535  # label of an inactive drone
# status codes per drone and record: flying, landed (battery), crashed, inactive otherwise
FLYING, LANDED, CRASHED, OFF = 0, 1, 2, 3
# (variable, label, units) of the time series drawn under the view
SERIES = (
    ("phi_corr", "velocity correlation", ""),
    ("phi_vel", "mean speed", "m/s"),
    ("min_distance", "minimum distance", "m"),
    ("n_active", "active drones", ""),
    ("link_success", "link success", ""),
)
MAX_BYTES = 400e6  # refuse pages larger than this (before base64): use --every


def blob(values: np.ndarray, dtype: str, offset=None, scale=None) -> dict:
    """One array as {dtype, shape, data (base64 of little-endian bytes)[, offset, scale]};
    a reader gets ``offset + scale * stored`` per last axis when offset and scale are given."""
    arr = np.ascontiguousarray(values, dtype=np.dtype(dtype).newbyteorder("<"))
    out = {"dtype": dtype, "shape": list(arr.shape),
           "data": base64.b64encode(arr.tobytes()).decode("ascii")}  # fmt: skip
    if offset is not None:
        out["offset"] = [float(v) for v in offset]
        out["scale"] = [float(v) for v in scale]
    return out


def unblob(b: dict) -> np.ndarray:
    """The array of a blob (the reverse of :func:`blob`), as float64 when it has a scale."""
    raw = np.frombuffer(base64.b64decode(b["data"]), np.dtype(b["dtype"]).newbyteorder("<"))
    raw = raw.reshape(b["shape"])
    if "offset" not in b:
        return raw
    return np.asarray(b["offset"]) + np.asarray(b["scale"]) * raw


def quantise(x: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    """int16 of ``(x - centre) / half * 32767`` per last axis (NaN -> 0); ``half`` > 0."""
    q = np.round((np.nan_to_num(x - centre)) / half * INT16_MAX)
    return np.clip(q, -INT16_MAX, INT16_MAX).astype(np.int16)


def box(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half-side (> 0) per last axis of the finite values of ``x`` (..., D)."""
    flat = x.reshape(-1, x.shape[-1])
    lo, hi = np.nanmin(flat, axis=0), np.nanmax(flat, axis=0)
    lo, hi = np.nan_to_num(lo), np.nan_to_num(hi)
    return (lo + hi) / 2, np.maximum((hi - lo) / 2, 1e-3)


def status_codes(active: np.ndarray, off_cause: np.ndarray) -> np.ndarray:
    """uint8 (T, N): FLYING where active, else the drone's off_cause (LANDED, CRASHED) or OFF."""
    cause = np.where(off_cause == BATTERY, LANDED, np.where(off_cause == CRASH, CRASHED, OFF))
    return np.where(active, FLYING, cause[None, :]).astype(np.uint8)


def cluster_labels(pos: np.ndarray, active: np.ndarray, radius: float, period: float):
    """uint16 (T, N) cluster label per drone and record (``metrics.graph.cluster_labels``:
    numbered 0.. by the lowest drone index, so a cluster keeps its colour while its lowest
    member does); NO_CLUSTER for inactive drones. Labels above 65534 wrap."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    labels = graph_cluster_labels(pos, np.ascontiguousarray(active), float(radius), float(period))
    return np.where(labels < 0, NO_CLUSTER, labels % NO_CLUSTER).astype(np.uint16)


def _finite_list(values: np.ndarray) -> list:
    """Floats with NaN and infinities as None (JSON null)."""
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, float)]


def series(traj: Trajectory) -> list[dict]:
    """The time series of SERIES as [{key, label, units, values}] (values: T floats or None)."""
    full = traj if "phi_corr" in traj else add_time_series(traj)
    return [{"key": key, "label": label, "units": units, "values": _finite_list(full[key].values)}
            for key, label, units in SERIES if key in full]  # fmt: skip


def environment(sc) -> dict:
    """Arena, obstacles, mission, comms range and faults of a scenario, in SI units."""
    m = sc.mission
    obstacles = [{"shape": ob.shape, "centre": list(ob.centre), "radius": ob.radius}
                 for ob in sc.arena.obstacles]  # fmt: skip
    return {
        "arena": {"shape": sc.arena.shape, "size": sc.arena.size},
        "period": sc.arena.period,
        "obstacles": obstacles,
        "mission": {
            "kind": m.kind,
            "target": list(m.target),
            "radius": m.radius,
            "waypoints": [list(w) for w in m.waypoints],
        },
        "comms_range": sc.comms.range,
        "faults": {"agents": list(sc.faults.agents), "start": sc.faults.start},
    }


def check_size(n_times: int, n_agents: int, dims: int) -> None:
    """Refuse a page whose arrays would pass MAX_BYTES (about 4 D + 4 bytes per drone-record)."""
    size = n_times * n_agents * (4 * dims + 4)
    if size > MAX_BYTES:
        raise ConfigError("view", f"{n_agents} drones x {n_times} records",
                          f"at most {MAX_BYTES / 1e6:.0f} MB of arrays (now {size / 1e6:.0f} "
                          "MB): keep every k-th record with --every k")  # fmt: skip


def encode_run(traj: Trajectory, name: str, every: int = 1) -> dict:
    """One run as the viewer's JSON object (docs/viewer.md), every ``every``-th record kept."""
    if every < 1:
        raise ConfigError("--every", every, "an integer >= 1")
    sc = scenario_of(traj)
    if every > 1:
        traj = traj.isel(time=slice(None, None, every))
    n_t, n, dims = traj.sizes["time"], traj.sizes["agent"], traj.sizes["axis"]
    check_size(n_t, n, dims)
    pos, vel = traj.pos.values, traj.vel.values
    active = traj.active.values.astype(bool)
    off_cause = traj.off_cause.values if "off_cause" in traj else np.zeros(n, np.int64)
    centre, half = box(pos)
    vmax = max(float(np.nanmax(np.abs(vel))) if vel.size else 0.0, 1e-6)
    speed = np.linalg.norm(np.nan_to_num(vel), axis=-1)
    arrays = {
        "pos": blob(quantise(pos, centre, half), "int16", centre, half / INT16_MAX),
        "vel": blob(quantise(vel, 0.0, vmax), "int16", [0.0] * dims, [vmax / INT16_MAX] * dims),
        "status": blob(status_codes(active, off_cause), "uint8"),
        "cluster": blob(cluster_labels(pos, active, sc.comms.range, sc.arena.period), "uint16"),
    }
    if "battery" in traj:
        left = np.clip(traj.battery.values / sc.vehicle.battery_energy, 0.0, 1.0)
        arrays["battery"] = blob(np.round(255 * np.nan_to_num(left)), "uint8", [0.0], [1 / 255])
    out = {
        "name": name,
        "dims": int(dims),
        "agents": int(n),
        "records": int(n_t),
        "time": [float(t) for t in traj.time.values],
        "complete": bool(traj.attrs.get("complete", 1)),
        "seed": int(sc.run.seed),
        "controller": sc.controller.name,
        "speed_max": float(speed.max()) if speed.size else 0.0,
        "scenario": traj.attrs["scenario"],
        "target": traj["target"].values.tolist() if "target" in traj else None,
        "series": series(traj),
        "arrays": arrays,
    }
    out.update(environment(sc))
    return out


def document(runs: list[dict]) -> dict:
    """The viewer's top-level object: format, version and one or two runs."""
    return {"format": FORMAT, "version": FORMAT_VERSION, "runs": runs}
