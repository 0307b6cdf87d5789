"""Hypothesis strategies of raw scenario tables drawn from the schema itself.

The strategies walk the pydantic models (``Scenario`` and its sections, every built-in
controller's parameter model) through ``model_fields``, so a field added later is drawn
without a change here; an annotation of a new kind fails loudly in :func:`values`. Numbers are
drawn near their default, inside their ``ge``/``gt``/``le``/``lt`` bounds, on the bounds and
just outside them; ``Literal`` fields from their choices; tuples, nested sections and
obstacles recursively. A few draws are deliberately broken (an unknown key, a value of the
wrong type) so that both valid and invalid scenarios come out. :func:`capped` bounds the
cost of a valid scenario (swarm size, steps) before it is run.

Needs hypothesis (the ``dev`` extra); only the tests and ``benchmarks/fuzz_schema.py``
import this module. ``controller.module`` (an outside controller, imported only with
``--plugin``) is never drawn.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Any, Literal

from hypothesis import strategies as st
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from skyflock.config.controllers import CONTROLLERS
from skyflock.config.rules import bounds
from skyflock.config.schema import Scenario
from skyflock.config.units import POWER_UNITS

SKIPPED = {"module"}  # outside controllers are imported code, not data to draw
MAX_FIELDS = 3  # fields drawn per section: more makes almost every scenario break a rule
# How a number is drawn, by weight. Hypothesis favours the ends of a range, so the ends are
# the common kind and the rare kinds sit inside; rare() is true about once in 40 draws.
KINDS = ["default"] * 8 + ["inside"] * 6 + ["edge", "outside"] + ["default"] * 4
UNIT_STRINGS = [f"{v} {u}" for v in (-95, -20, 0, 10, 20, 100) for u in ("dBm", "dB")]
UNIT_STRINGS += [f"{v} {u}" for v in (0.1, 1, 10) for u in (*POWER_UNITS, "x")]
UNIT_STRINGS += ["20", "dBm", "ten dB", "-5 W", "nan dB", "0 x", "4000 dBm", "-4000 dB"]

# Cost bounds of capped(): drones, steps of comms.delay and sensing.refresh_period, TDMA slots
MAX_AGENTS = 12
MAX_DELAY_STEPS = 300
MAX_REFRESH_STEPS = 100
MAX_WINDOW_STEPS = 200
MAX_SLOTS = 64
RECORDS = 4  # records after t = 0


def _bounded(info: FieldInfo) -> tuple[float, bool, float, bool]:
    """(low, low is open, high, high is open) of a numeric field; +-inf when unbounded."""
    lo, lo_open, hi, hi_open = -math.inf, False, math.inf, False
    for sym, limit in bounds(info):
        if sym.startswith(">"):
            lo, lo_open = float(limit), sym == ">"
        else:
            hi, hi_open = float(limit), sym == "<"
    return lo, lo_open, hi, hi_open


@st.composite
def numbers(draw, info: FieldInfo, integer: bool):
    """A number for a bounded field: mostly near the default or inside the bounds, some on
    the bounds and some just outside them (which the schema must reject)."""
    lo, lo_open, hi, hi_open = _bounded(info)
    default = info.default if isinstance(info.default, int | float) else None
    scale = max(abs(default or 0.0), abs(lo) if math.isfinite(lo) else 0.0, 1.0)
    top = hi if math.isfinite(hi) else max(lo, 0.0) + 10 * scale
    bottom = lo if math.isfinite(lo) else -10 * scale
    kind = KINDS[draw(st.integers(0, len(KINDS) - 1))]
    if kind == "default" and default is not None:
        value = default * draw(st.sampled_from([1, 1, 2, 0.5, 3, 0.1, 10]))
    elif kind in ("inside", "default"):
        if integer:
            value = draw(st.integers(math.ceil(bottom), math.floor(top)))
        else:
            value = draw(st.floats(bottom, top, exclude_min=lo_open, exclude_max=hi_open))
    elif kind == "edge":
        value = draw(st.sampled_from([v for v in (lo, hi) if math.isfinite(v)] or [0.0]))
    else:
        value = draw(st.sampled_from([bottom - scale, top + scale, -1.0, math.nan, math.inf]))
    if integer:
        return int(value) if math.isfinite(value) else value
    return float(value)


def _unwrap(annotation: Any) -> tuple[Any, bool]:
    """(the annotation without ``| None``, whether None is allowed)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return annotation, False


def values(info: FieldInfo, annotation: Any = None):
    """The strategy of one field's value, from its annotation and constraints."""
    annotation, _ = _unwrap(info.annotation if annotation is None else annotation)
    if typing.get_origin(annotation) is typing.Annotated:  # tuple[StrictInt, ...] elements
        annotation = typing.get_args(annotation)[0]
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation is bool:
        out = st.booleans()
    elif origin is Literal:
        out = st.sampled_from(args)
    elif annotation is int:
        out = numbers(info, integer=True)
    elif annotation is float:
        out = numbers(info, integer=False)
    elif annotation is str:
        out = st.sampled_from(UNIT_STRINGS)  # every string field is a quantity with a unit
    elif origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        out = st.lists(values(FieldInfo(annotation=args[0]), args[0]), max_size=4)
    elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
        out = section(annotation)
    else:
        raise TypeError(f"no strategy for the annotation {annotation!r}: extend values()")
    return out  # None (an optional field's default) is left out: TOML has no null


def rare():
    """True about once in 40 draws (a value inside the range: hypothesis favours the ends)."""
    return st.integers(0, 39).map(lambda i: i == 20)


@st.composite
def section(draw, model: type[BaseModel], fixed: dict[str, Any] | None = None):
    """A table for ``model``: its required fields, up to MAX_FIELDS others, rarely a bad key."""
    fields = {k: v for k, v in model.model_fields.items() if k not in SKIPPED and k not in
              (fixed or {})}  # fmt: skip
    required = [k for k, v in fields.items() if v.is_required()]
    optional = sorted(set(fields) - set(required))
    chosen = draw(st.lists(st.sampled_from(optional), max_size=MAX_FIELDS, unique=True)
                  if optional else st.just([]))  # fmt: skip
    out = dict(fixed or {})
    for name in [*required, *chosen]:
        out[name] = draw(values(fields[name]))
    if draw(rare()):
        out["not_a_field"] = 1
    if chosen and draw(rare()):
        out[chosen[0]] = draw(st.sampled_from(["text", [1, 2], {"a": 1}]))
    return out


@st.composite
def controllers(draw):
    """A controller table: any built-in controller, some of its parameters."""
    name = draw(st.sampled_from(sorted(CONTROLLERS)))
    return draw(section(CONTROLLERS[name], {"name": name}))


@st.composite
def scenarios(draw):
    """A raw scenario table (as read from TOML) drawn from the whole schema: some sections,
    each with some of its fields; valid or not."""
    out = {}
    for name, info in Scenario.model_fields.items():
        if draw(st.integers(0, 2)) != 1:  # about one section in three
            continue
        if name == "controller":
            out[name] = draw(controllers())
        elif name == "version":
            out[name] = 2 if draw(rare()) else 1
        else:
            out[name] = draw(values(info))
    if draw(rare()):
        out["not_a_section"] = {}
    return out


def capped(data: dict[str, Any]) -> dict[str, Any]:
    """The table of a valid scenario ``data`` (``Scenario.model_dump(mode="json")``) made
    cheap to run: at most MAX_AGENTS drones, comms.delay, sensing.refresh_period and the
    batch window cut to a few hundred steps, at most MAX_SLOTS slots, and RECORDS records of
    at least one refresh each, long enough to see data arrive after the delay. The result is
    meant to go through ``validate`` again."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    swarm, run, comms, sensing = out["swarm"], out["run"], out["comms"], out["sensing"]
    faults, mission, controller = out["faults"], out["mission"], out["controller"]
    n = swarm["count"] = min(swarm["count"], MAX_AGENTS)
    faults["agents"] = [a for a in faults["agents"] if a < n]
    for table in (mission, controller):
        if table.get("informed_count") is not None:
            table["informed_count"] = min(table["informed_count"], n)
    dt = run["dt"]
    steps = {k: round(v / dt) for k, v in (("delay", comms["delay"]),
                                            ("refresh", sensing["refresh_period"]),
                                            ("window", faults["window"]))}  # fmt: skip
    delay = min(steps["delay"], MAX_DELAY_STEPS)
    refresh = min(steps["refresh"], MAX_REFRESH_STEPS)
    comms["delay"] = delay * dt
    sensing["refresh_period"] = refresh * dt
    faults["window"] = max(2, min(steps["window"], MAX_WINDOW_STEPS)) * dt
    comms["slots"] = min(comms["slots"], MAX_SLOTS)
    per_record = refresh * math.ceil((delay + 2 * refresh) / (RECORDS * refresh))
    run["record_interval"] = per_record * dt
    run["duration"] = RECORDS * per_record * dt
    return out
