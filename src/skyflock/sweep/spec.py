"""A sweep: a base scenario, axes over config paths, replicates -> a list of tasks.

Axes:
- ``grid``: values of one path; grid axes combine as a Cartesian product;
- ``list``: explicit values; all list axes are zipped (same length), one point per index;
- ``random`` / ``lhs``: ``samples`` points uniform in [low, high] per path (independent
  uniform draws, or a Latin hypercube), from the sweep's root seed.

Grid points x (list or sampled points) x replicates are the tasks. A task's seed comes
from the root seed and the task's identity (its values and replicate index), never from
the order of execution, so results are the same on 1 worker or 50.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from skyflock import rng
from skyflock.config import load_scenario
from skyflock.config.loader import parse_value
from skyflock.errors import ConfigError

KINDS = ("grid", "list", "random", "lhs")


@dataclass(frozen=True)
class Axis:
    """One swept config path."""

    path: str
    kind: str  # one of KINDS
    values: tuple = ()  # grid / list
    low: float = 0.0  # random / lhs
    high: float = 0.0


@dataclass(frozen=True)
class Sweep:
    """Base scenario (preset or TOML path), fixed overrides, axes, replicates, root seed."""

    base: str
    overrides: tuple[str, ...] = ()
    axes: tuple[Axis, ...] = ()
    replicates: int = 1
    seed: int = 0
    samples: int = 0  # points of the random / lhs axes
    trajectories: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {"base": self.base, "overrides": list(self.overrides),
                "axes": [a.__dict__ | {"values": list(a.values)} for a in self.axes],
                "replicates": self.replicates, "seed": self.seed, "samples": self.samples,
                "trajectories": self.trajectories}  # fmt: skip

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Sweep:
        axes = tuple(Axis(**(a | {"values": tuple(a["values"])})) for a in d["axes"])
        return cls(d["base"], tuple(d["overrides"]), axes, d["replicates"], d["seed"],
                   d["samples"], d.get("trajectories", False))  # fmt: skip


@dataclass(frozen=True)
class Task:
    """One simulate() call of a sweep."""

    params: dict[str, Any] = field(hash=False)  # config path -> value
    replicate: int
    seed: int
    task_id: str

    def overrides(self, sweep: Sweep) -> list[str]:
        """The task's --set list: the sweep's overrides, its axis values, its seed."""
        axis = [f"{path}={_toml(value)}" for path, value in self.params.items()]
        return [*sweep.overrides, *axis, f"run.seed={self.seed}"]


def _toml(value: Any) -> str:
    return json.dumps(value)  # numbers, strings and booleans read back the same as TOML


def parse_axis(kind: str, text: str) -> Axis:
    """``path=v1,v2,...`` (grid, list) or ``path=low:high`` (random, lhs)."""
    if "=" not in text:
        raise ConfigError(f"--{kind}", text, "path=values, e.g. comms.delay=0,0.5,1")
    path, _, spec = text.partition("=")
    path = path.strip()
    if kind in ("grid", "list"):
        values = tuple(parse_value(v.strip()) for v in spec.split(",") if v.strip())
        if not values:
            raise ConfigError(f"--{kind} {path}", spec, "at least one value")
        return Axis(path, kind, values)
    try:
        low, high = (float(v) for v in spec.split(":"))
    except ValueError:
        raise ConfigError(f"--{kind} {path}", spec, "numeric bounds low:high, e.g. 0:2") from None
    if not low < high:
        raise ConfigError(f"--{kind} {path}", spec, "low < high")
    return Axis(path, kind, low=low, high=high)


def from_toml(path: str, extra_axes: tuple[Axis, ...] = (), **cli: Any) -> Sweep:
    """A sweep declared in a TOML file's ``[sweep]`` table (command-line axes are added)::

    [sweep]
    base = "default"                 # preset or scenario file
    set = ["run.duration=300"]       # fixed overrides
    replicates = 10
    seed = 0
    samples = 0                      # points of the random / lhs axes
    [sweep.grid]
    "comms.delay" = [0, 0.5, 1]
    [sweep.lhs]
    "swarm.speed" = [0.5, 3.0]       # [low, high]
    """
    import tomllib

    try:
        table = tomllib.loads(Path(path).read_text())["sweep"]
    except (OSError, tomllib.TOMLDecodeError, KeyError) as exc:
        raise ConfigError("sweep file", path, f"a TOML file with a [sweep] table ({exc})") from None
    known = {"base", "set", "replicates", "seed", "samples", "trajectories", *KINDS}
    for key in table:
        if key not in known:
            raise ConfigError(f"sweep.{key}", table[key], f"known keys: {', '.join(sorted(known))}")
    axes = []
    for kind in KINDS:
        for axis_path, spec in table.get(kind, {}).items():
            if kind in ("grid", "list"):
                text = ",".join(json.dumps(v) for v in spec)
            elif isinstance(spec, list) and len(spec) == 2:
                text = f"{spec[0]}:{spec[1]}"
            else:
                raise ConfigError(f"sweep.{kind}.{axis_path}", spec, "[low, high]")
            axes.append(parse_axis(kind, f"{axis_path}={text}"))
    return Sweep(str(table.get("base", "default")), (*table.get("set", []), *cli.get("sets", ())),
                 (*axes, *extra_axes), int(cli.get("replicates") or table.get("replicates", 1)),
                 int(table.get("seed", 0) if cli.get("seed") is None else cli["seed"]),
                 int(cli.get("samples") or table.get("samples", 0)),
                 bool(cli.get("trajectories") or table.get("trajectories", False)))  # fmt: skip


def task_seed(root: int, key: str) -> int:
    """The run seed of a task: from the root seed and the task's identity only."""
    seq = rng.seed_sequence(root, "sweep", zlib.crc32(key.encode()))
    return int(seq.generate_state(1, np.uint32)[0])


def _points(sweep: Sweep) -> list[dict[str, Any]]:
    grid = [a for a in sweep.axes if a.kind == "grid"]
    listed = [a for a in sweep.axes if a.kind == "list"]
    sampled = [a for a in sweep.axes if a.kind in ("random", "lhs")]
    if listed and len({len(a.values) for a in listed}) > 1:
        raise ConfigError("--list", [a.path for a in listed], "value lists of the same length")
    if sampled and sweep.samples < 1:
        raise ConfigError("--samples", sweep.samples, ">= 1 with --random or --lhs axes")
    points = [dict(zip([a.path for a in grid], combo, strict=True))
              for combo in itertools.product(*[a.values for a in grid])]  # fmt: skip
    extra: list[dict[str, Any]] = [{}]
    if listed:
        extra = [{a.path: a.values[i] for a in listed} for i in range(len(listed[0].values))]
    if sampled:
        gen = rng.stream(sweep.seed, "sweep_samples")
        draws = np.empty((sweep.samples, len(sampled)))
        for c, a in enumerate(sampled):
            if a.kind == "lhs":  # one draw in each of `samples` strata, strata shuffled
                u = (gen.permutation(sweep.samples) + gen.random(sweep.samples)) / sweep.samples
            else:
                u = gen.random(sweep.samples)
            draws[:, c] = a.low + u * (a.high - a.low)
        extra = [e | {a.path: float(draws[s, c]) for c, a in enumerate(sampled)}
                 for s in range(sweep.samples) for e in extra]  # fmt: skip
    return [p | e for p in points for e in extra]


def expand(sweep: Sweep) -> list[Task]:
    """Every task of the sweep, each scenario validated now (bad paths fail here)."""
    if sweep.replicates < 1:
        raise ConfigError("--replicates", sweep.replicates, ">= 1")
    tasks = []
    for params in _points(sweep):
        for rep in range(sweep.replicates):
            key = json.dumps({"params": params, "replicate": rep}, sort_keys=True)
            seed = task_seed(sweep.seed, key)
            task_id = hashlib.sha1(key.encode()).hexdigest()[:16]
            tasks.append(Task(params, rep, seed, task_id))
    if not tasks:
        raise ConfigError("sweep", "no tasks", "at least one value on every axis")
    for task in {t.task_id: t for t in tasks if t.replicate == 0}.values():
        load_scenario(sweep.base, task.overrides(sweep))  # raises ConfigError on a bad path
    return tasks
