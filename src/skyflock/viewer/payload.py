"""A recorded run as the viewer's data: plain JSON with the big arrays quantised, deflated
and base64.

The format is documented in ``docs/viewer.md`` (version ``FORMAT_VERSION``) so that other
tools can write it. Positions are int16 per axis relative to the run's bounding box
(error at most a 65535th of the box's side, per axis), stored as second differences along
time; velocities 12-bit steps of the largest component; status and battery small integers
per drone and record. The per-time series come from ``skyflock.metrics``; the browser
computes only what depends on the record shown (links within range, clusters, neighbour
counts).
"""

from __future__ import annotations

import base64
import math
import tomllib
import zlib

import numpy as np

from skyflock.errors import ConfigError
from skyflock.metrics import add_time_series
from skyflock.metrics.graph import cluster_labels as graph_cluster_labels
from skyflock.record import Trajectory, links, scenario_of
from skyflock.record.recording import BATTERY, CRASH

FORMAT = "skyflock-viewer"
FORMAT_VERSION = 2
INT16_MAX = 32767
VEL_LEVELS = 2047  # velocity steps per side: the largest component / 2047 (12 bits)
NO_CLUSTER = 65535  # label of an inactive drone
# status codes per drone and record: flying, landed (battery), crashed, inactive otherwise
FLYING, LANDED, CRASHED, OFF = 0, 1, 2, 3
# (variable, label, units, range) of the time series drawn beside the view; range (lo, hi)
# is fixed for bounded quantities ("agents": 0 to N; None: from the data)
SERIES = (
    ("phi_corr", "velocity correlation", "", (None, 1.0)),
    ("phi_vel", "mean speed", "m/s", (0.0, None)),
    ("min_distance", "minimum distance", "m", (0.0, None)),
    ("n_active", "active drones", "", (0.0, "agents")),
    ("n_clusters", "clusters", "", (0.0, None)),
    ("link_success", "link success", "", (0.0, 1.0)),
)
# series whose value at a record is over the interval that ends there (kernel counters)
INTERVAL_SERIES = ("link_success",)
INTEGER_SERIES = ("n_active", "n_clusters")
MAX_BYTES = 400e6  # refuse pages larger than this (raw arrays, before deflate): use --every
AUTO_BYTES = 120e6  # --every auto keeps every k-th record so that the raw arrays stay below
DEFLATE_LEVEL = 1  # zlib's fastest: 5x faster than 6 for 3 % more bytes on positions


def _shuffle(raw: bytes, itemsize: int) -> bytes:
    """The bytes regrouped by significance: every item's first byte, then every second..."""
    if itemsize == 1:
        return raw
    return np.frombuffer(raw, np.uint8).reshape(-1, itemsize).T.tobytes()


def _unshuffle(raw: bytes, itemsize: int) -> bytes:
    if itemsize == 1:
        return raw
    return np.frombuffer(raw, np.uint8).reshape(itemsize, -1).T.tobytes()


def _delta(arr: np.ndarray) -> np.ndarray:
    """First difference along axis 0 in the dtype's wrapping arithmetic (row 0 kept)."""
    out = arr.copy()
    if arr.shape[0] > 1:
        np.subtract(arr[1:], arr[:-1], out=out[1:], casting="unsafe")
    return out


def _undelta(arr: np.ndarray) -> np.ndarray:
    return np.cumsum(arr, axis=0, dtype=arr.dtype)


def blob(values: np.ndarray, dtype: str, offset=None, scale=None, encoding=("deflate",)) -> dict:
    """One array as {dtype, shape, data[, offset, scale][, encoding]}: ``data`` is the base64
    of the C-order little-endian bytes after the ``encoding`` steps in order ("delta": first
    difference along axis 0, wrapping, for integer dtypes; "shuffle": bytes regrouped by
    significance; "deflate": zlib stream); a reader undoes them in reverse and then gets
    ``offset + scale * stored`` per last axis when offset and scale are given."""
    arr = np.ascontiguousarray(values, dtype=np.dtype(dtype).newbyteorder("<"))
    if "delta" in encoding and arr.dtype.kind == "f":
        raise ValueError("the delta encoding is for integer dtypes (exact wrapping arithmetic)")
    data = arr
    for step in encoding:
        if step == "delta":
            data = _delta(data)
    raw = data.tobytes()
    for step in encoding:
        if step == "shuffle":
            raw = _shuffle(raw, arr.itemsize)
        elif step == "deflate":
            raw = zlib.compress(raw, DEFLATE_LEVEL)
        elif step != "delta":
            raise ValueError(f"unknown blob encoding {step!r}")
    out = {"dtype": dtype, "shape": list(arr.shape), "data": base64.b64encode(raw).decode("ascii")}
    if encoding:
        out["encoding"] = list(encoding)
    if offset is not None:
        out["offset"] = [float(v) for v in offset]
        out["scale"] = [float(v) for v in scale]
    return out


def unblob(b: dict) -> np.ndarray:
    """The array of a blob (the reverse of :func:`blob`), as float64 when it has a scale."""
    dtype = np.dtype(b["dtype"]).newbyteorder("<")
    raw = base64.b64decode(b["data"])
    steps = list(b.get("encoding", []))
    for step in reversed(steps):
        if step == "deflate":
            raw = zlib.decompress(raw)
        elif step == "shuffle":
            raw = _unshuffle(raw, dtype.itemsize)
    arr = np.frombuffer(raw, dtype).reshape(b["shape"])
    for step in reversed(steps):
        if step == "delta":
            arr = _undelta(arr)
    if "offset" not in b:
        return arr
    return np.asarray(b["offset"]) + np.asarray(b["scale"]) * arr


def quantise(x: np.ndarray, centre: np.ndarray, half: np.ndarray, levels: int = INT16_MAX):
    """int16 of ``(x - centre) / half * levels`` per last axis (NaN -> 0); ``half`` > 0."""
    q = np.subtract(x, centre, dtype=np.float64)
    q *= levels / np.asarray(half, dtype=np.float64)
    np.nan_to_num(q, copy=False)
    np.rint(q, out=q)
    np.clip(q, -levels, levels, out=q)
    return q.astype(np.int16)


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


def _series_range(key: str, values: np.ndarray, agents: int) -> list:
    """The fixed [lo, hi] of a series (None: from the data): correlation in [0, 1], or
    [-1, 1] when it goes negative; counts from 0 (to N for the active drones)."""
    lo, hi = next(r for k, _, _, r in SERIES if k == key)
    if key == "phi_corr":
        finite = values[np.isfinite(values)]
        lo = -1.0 if finite.size and finite.min() < 0 else 0.0
    return [lo, float(agents) if hi == "agents" else hi]


def series(traj: Trajectory) -> list[dict]:
    """The time series of SERIES as [{key, label, units, values, range, interval, integer}]
    (values: T floats or None; see docs/viewer.md)."""
    full = traj if "phi_corr" in traj else add_time_series(traj)
    n = traj.sizes["agent"]
    return [{"key": key, "label": label, "units": units,
             "values": _finite_list(full[key].values),
             "range": _series_range(key, full[key].values.astype(float), n),
             "interval": key in INTERVAL_SERIES, "integer": key in INTEGER_SERIES}
            for key, label, units, _ in SERIES if key in full]  # fmt: skip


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


def raw_bytes(n_times: int, n_agents: int, dims: int) -> int:
    """Bytes of a page's arrays before deflate: positions and velocities (2 bytes per axis
    each), status and battery (1 byte each) per drone and record."""
    return n_times * n_agents * (4 * dims + 2)


def check_size(n_times: int, n_agents: int, dims: int) -> None:
    """Refuse a page whose arrays would pass MAX_BYTES before deflate."""
    size = raw_bytes(n_times, n_agents, dims)
    if size > MAX_BYTES:
        raise ConfigError("view", f"{n_agents} drones x {n_times} records",
                          f"at most {MAX_BYTES / 1e6:.0f} MB of arrays (now {size / 1e6:.0f} "
                          "MB): keep every k-th record with --every k")  # fmt: skip


def auto_every(n_times: int, n_agents: int, dims: int) -> int:
    """The smallest k for which every k-th record (and the last) stays below AUTO_BYTES."""
    k = 1
    while k < n_times - 1 and raw_bytes(len(kept_records(n_times, k)), n_agents, dims) > AUTO_BYTES:
        k += 1
    return k


def kept_records(n_times: int, every: int) -> np.ndarray:
    """Indices of every ``every``-th record, and the last one (the run's end is shown)."""
    idx = np.arange(0, n_times, every)
    return idx if idx[-1] == n_times - 1 else np.append(idx, n_times - 1)


def encode_run(traj: Trajectory, name: str, every: int | None = 1) -> dict:
    """One run as the viewer's JSON object (docs/viewer.md): every ``every``-th record and
    the last (None: the smallest k that keeps the page's arrays below AUTO_BYTES)."""
    if every is not None and every < 1:
        raise ConfigError("--every", every, "an integer >= 1")
    sc = scenario_of(traj)
    total, n, dims = traj.sizes["time"], traj.sizes["agent"], traj.sizes["axis"]
    every = auto_every(total, n, dims) if every is None else every
    kept = kept_records(total, every)
    delivered = delivered_links(traj, sc, kept)
    if every > 1:
        traj = traj.isel(time=kept)
    full = traj if "phi_corr" in traj else add_time_series(traj)
    n_t = full.sizes["time"]
    check_size(n_t, n, dims)
    pos, vel = full.pos.values, full.vel.values
    active = full.active.values.astype(bool)
    off_cause = full.off_cause.values if "off_cause" in full else np.zeros(n, np.int64)
    centre, half = box(pos)
    vmax = max(float(np.nanmax(np.abs(vel))) if vel.size else 0.0, 1e-6)
    speed = np.linalg.norm(np.nan_to_num(vel), axis=-1)
    smooth = ("delta", "delta", "shuffle", "deflate")
    arrays = {
        "pos": blob(quantise(pos, centre, half), "int16", centre, half / INT16_MAX, smooth),
        "vel": blob(quantise(vel, 0.0, vmax, VEL_LEVELS), "int16", [0.0] * dims,
                    [vmax / VEL_LEVELS] * dims, ("delta", "shuffle", "deflate")),
        "status": blob(status_codes(active, off_cause), "uint8"),
    }  # fmt: skip
    if "battery" in full:
        left = np.clip(full.battery.values / sc.vehicle.battery_energy, 0.0, 1.0)
        arrays["battery"] = blob(np.round(255 * np.nan_to_num(left)), "uint8", [0.0],
                                 [1 / 255], ("delta", "deflate"))  # fmt: skip
    out = {
        "name": name,
        "dims": int(dims),
        "agents": int(n),
        "records": int(n_t),
        "every": int(every),
        "records_total": int(total),
        "time": [float(t) for t in full.time.values],
        "complete": bool(traj.attrs.get("complete", 1)),
        "seed": int(sc.run.seed),
        "controller": sc.controller.name,
        "speed_max": float(speed.max()) if speed.size else 0.0,
        "scenario": traj.attrs["scenario"],
        "target": full["target"].values.tolist() if "target" in full else None,
        "series": series(full),
        "arrays": arrays,
    }
    if delivered is not None:
        out["links"] = delivered
    out.update(environment(sc))
    return out


def delivered_links(traj: Trajectory, sc, kept: np.ndarray) -> dict | None:
    """The recorded delivered links (``run.record_links``) of the kept records, as the
    page's ``links`` object (docs/viewer.md); None when the run did not record them."""
    if "links_heard" not in traj:
        return None
    counts = traj.links_heard.values
    out = {"model": sc.comms.link if sc.comms.link != "disk" else "disk with weather loss",
           "lag": sc.sensing.refresh_period,
           "counts": blob(np.clip(counts[kept], 0, 65535), "uint16")}  # fmt: skip
    if "links_from" in traj:
        per_record = links.split(counts, traj.links_from.values)
        out["senders"] = blob(np.concatenate([per_record[k] for k in kept]), "int32")
    return out


def _flat(table: dict, prefix: str = "") -> dict:
    """A nested TOML table as {dotted key: value}."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out |= _flat(value, f"{prefix}{key}.")
        else:
            out[prefix + key] = value
    return out


def differences(scenarios: list[str]) -> list[dict]:
    """The keys whose values differ between two scenarios (TOML texts), as
    [{key, values: [a, b]}] in key order (None: not set in that scenario)."""
    a, b = (_flat(tomllib.loads(text)) for text in scenarios)
    return [{"key": k, "values": [a.get(k), b.get(k)]}
            for k in sorted(a.keys() | b.keys()) if a.get(k) != b.get(k)]  # fmt: skip


def document(runs: list[dict]) -> dict:
    """The viewer's top-level object: format, version, one or two runs, and for two runs the
    scenario keys that differ."""
    doc = {"format": FORMAT, "version": FORMAT_VERSION, "runs": runs}
    if len(runs) == 2:
        doc["differences"] = differences([r["scenario"] for r in runs])
    return doc
