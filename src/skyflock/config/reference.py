"""The configuration reference in Markdown, generated from the scenario schema.

Run ``python -m skyflock.config.reference > docs/configuration.md`` (or ``make docs``).
"""

from __future__ import annotations

import json
from typing import Any, Literal, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from skyflock import plugins
from skyflock.config.controllers import CONTROLLERS, ControllerConfig, outside_model
from skyflock.config.rules import bounds
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError

HEADER = (
    "# Configuration reference\n\n"
    "*Generated from the schema (`skyflock.config.schema`) by "
    "`python -m skyflock.config.reference > docs/configuration.md` (`make docs`); "
    "do not edit by hand.*\n\n"
    "A scenario is a TOML file with the sections below. Units are SI; each description "
    "gives its unit. Unknown keys are errors, every float must be finite, and a value out "
    "of range is reported with its dotted key, the value and the allowed range.\n"
)

CROSS_RULES = (
    "`sensing.refresh_period`, `run.record_interval` and `run.duration` must each be a whole "
    "multiple of `run.dt` (to within 1e-6 of a step), at least one step; `comms.delay` a whole "
    "multiple of `run.dt`, possibly 0.",
    "`run.duration` must be a whole multiple of `run.record_interval`, so the end is recorded.",
    "`comms.delay` <= `run.duration`, and `run.dt` <= `vehicle.tau` (realistic mode).",
    '`run.mode` = "classic" needs `comms.delay` = 0, `sensing.refresh_period` = `run.dt`, '
    '`sensing.gps_noise` = 0, `noise.outer` = 0 and `comms.link` = "disk".',
    '`arena.shape` = "periodic" needs `comms.range` < `arena.size` / 2, `swarm.extent` <= '
    '`arena.size` and `mission.kind` = "none".',
    "Olfati-Saber and implicit leaders: `controller.b` >= `controller.a`, `controller.r` > "
    "`controller.d` and `controller.r` <= `comms.range`. Implicit leaders: at least one target "
    "(`controller.leader_targets` or a mission target), each with `run.dims` coordinates, and "
    "`controller.informed_count` <= `swarm.count`.",
    "The GPS error process must be stable at `sensing.refresh_period` (roughly "
    "`gps_damping` * `refresh_period` < 2).",
    'With `mission.kind` = "target", `mission.target` must have `run.dims` coordinates; with '
    '"random_waypoint", the waypoint box must too, with low < high and speed_min <= speed_max; '
    'with "waypoints", at least one point in `mission.waypoints`, each with `run.dims` '
    "coordinates.",
    '`mission.known_by` = "informed" needs a mission with a target, a controller other than '
    "implicit_leaders, and `mission.informed_count` <= `swarm.count`.",
    "`arena.obstacles` need the olfati_saber or implicit_leaders controller, no periodic box, "
    "and centres with `run.dims` coordinates (a cylinder: 2); when the run starts, no drone may "
    "start inside one.",
    "The arena must contain the initial placement (horizontally; in 3-D the walls are "
    "vertical). Square arena: `swarm.extent` <= `arena.size`. Circle arena: `arena.size` >= "
    "`swarm.extent` for the `disc` placement and >= sqrt(2) `swarm.extent` for `square` and "
    "`grid`.",
    "`controller.name` selects the controller and with it the keys allowed in `[controller]`.",
    "`vehicle.preset` and `weather.preset` fill the fields of their section that the scenario "
    "does not give (the values are listed by `skyflock presets` and in docs/model.md section "
    "14); `vehicle.battery_reserve` < `vehicle.battery_energy`; no weather in classic mode.",
    "`comms.tx_power` and `comms.noise_floor` are strings with a unit (dBm, W, mW, uW); "
    '`comms.sinr_threshold` a string in dB or a linear ratio marked x (`"10 dB"`, '
    '`"10 x"`).',
    "`faults.agents` must be indices below `swarm.count`; `faults.additive` empty or with "
    "`run.dims` components; `faults.compensate` needs an estimator; the batch window a whole "
    "number of steps, at least 2.",
    "When the run starts (not at validation): `swarm.min_separation` must be small enough "
    "to place `swarm.count` drones in the placement, and at most the spacing of a `grid`; "
    "the recording (pos, vel, active at every record) and the delay ring must fit in 80 % "
    "of the machine's memory.",
)

EXIT_CODES = (
    "| exit code | what happened | what is printed |",
    "|---|---|---|",
    "| 0 | success | the command's output |",
    "| 2 | a user error: something in the command line, the scenario or the files given that "
    "you can fix | one line on stderr, `error: <field or path>: <cause>`; `skyflock --debug "
    "COMMAND ...` prints the traceback before it |",
    "| 1 | a bug in skyflock; also `skyflock sweep` when some of its tasks failed (listed "
    "by `skyflock sweep status`) | Python's traceback |",
)

ERRORS = (
    "\n## Errors and exit codes\n\n"
    + "\n".join(EXIT_CODES)
    + """

User errors (exit code 2, one line):

- a scenario value: an unknown key, a wrong type, a value out of range, a cross-field rule
  above (the message names the dotted key, the value and what is allowed), and the rules
  checked when the run starts; a scenario file that does not exist, cannot be read, is not
  UTF-8 or not TOML; an unknown preset; a `--set`, `--grid` or other option of the wrong
  form;
- an output folder (`run --out`, the default under `runs/`, `experiment run --out`,
  `sweep --out`, `optimize --out`) that cannot be created or written: no permission, a
  read-only file system, a file in its way, a virtual file system such as `/proc`.
  `skyflock run` checks its folder before it simulates;
- a full disk or quota (ENOSPC, EDQUOT) while results are written; the message names the
  file, or the output folder when the library that failed does not say which file;
- any other operating-system error on a path the command was given, on a file inside it or
  on a folder above it;
- a run folder (`plot`, `animate`) that does not exist, is a file or holds no trajectory,
  and a `trajectory.nc` that is not a skyflock trajectory: not NetCDF, truncated, another
  program's NetCDF (no `pos`, `vel`, `active` or scenario), or a scenario this version
  does not accept;
- a sweep or optimisation folder (`sweep status|table|plot DIR`, `sweep --resume DIR`,
  `optimize --resume DIR`) without a readable manifest (`sweep.json`, `optimize.json`);
- a `--plugin` file or module that does not exist or does not define a controller, and
  every check of an outside controller when it is loaded (docs/controllers.md);
- a run that stopped: a drone's command or state turned non-finite (NaN or infinite), or an
  outside controller's code raised an exception. The line names the controller and its
  file, the drone and the simulated time (or the exception); what was recorded until then
  stays in the run folder as an incomplete run that `plot`, `view` and `summary` read.

Everything else is a bug and keeps its traceback (exit code 1): an exception inside the
simulator, the metrics or the figures, and an operating-system error on a file that skyflock
chose itself (not a path given, nor a full disk). Hiding those would hide bugs. Two
approximations: which operating-system error is the user's is decided by the path it names;
and any error that the NetCDF readers raise on a `trajectory.nc` (OSError, ValueError,
KeyError, AttributeError, TypeError) is reported as "not a skyflock trajectory", with the
reader's own message in parentheses (`--debug` shows where it came from).
"""
)

# keys whose schema field has no description
FALLBACK = {"controller.name": "Selects the controller (see the cross-field rules)."}


def _cell(text: str) -> str:
    """Escape text for a Markdown table cell."""
    return text.replace("|", "\\|").replace("*", "\\*")


def _literal(value: Any) -> str:
    """A value written as in TOML, in backticks."""
    if isinstance(value, tuple):
        return "`[" + ", ".join(json.dumps(v) for v in value) + "]`"
    return f"`{json.dumps(value)}`"


def type_text(info: FieldInfo) -> str:
    """Human-readable type; Literal choices are listed, strict types say so."""
    annotation = info.annotation
    if any(getattr(meta, "strict", False) for meta in info.metadata):
        return f"{annotation.__name__} (strict: no float)"
    if get_origin(annotation) is Literal:
        return "one of " + ", ".join(_literal(v) for v in get_args(annotation))
    if get_origin(annotation) is tuple:
        return f"list of {get_args(annotation)[0].__name__}"
    return getattr(annotation, "__name__", str(annotation))


def range_text(info: FieldInfo) -> str:
    """Allowed range from the field's gt/ge/lt/le constraints, or an em dash."""
    pretty = {">=": "≥", "<=": "≤"}
    return ", ".join(f"{pretty.get(sym, sym)} {limit}" for sym, limit in bounds(info)) or "—"


def table(prefix: str, model: type[BaseModel]) -> str:
    """Markdown table of a model's scalar fields, keys prefixed with ``prefix``."""
    rows = ["| key | type | default | allowed | description |", "|---|---|---|---|---|"]
    for name, info in model.model_fields.items():
        if isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel):
            continue
        cells = (
            f"`{prefix}{name}`",
            type_text(info),
            _literal(info.default),
            range_text(info),
            _cell(info.description or FALLBACK.get(prefix + name, "")),
        )
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _doc(model: type[BaseModel]) -> str:
    lines = (model.__doc__ or "").strip().splitlines()  # an outside model may have none
    return lines[0] if lines else "(no docstring)"


def markdown() -> str:
    """The whole configuration reference as Markdown text."""
    out = [HEADER, "## Top level\n", table("", Scenario)]
    for section, info in Scenario.model_fields.items():
        model = info.annotation
        if section == "controller":
            for name, ctrl in CONTROLLERS.items():
                out.append(f'\n## [controller] with name = "{name}"\n\n{_doc(ctrl)}\n')
                out.append(table("controller.", ctrl))
        elif isinstance(model, type) and issubclass(model, BaseModel):
            out.append(f"\n## [{section}]\n\n{_doc(model)}\n")
            out.append(table(f"{section}.", model))
    out.append("\n## Cross-field rules\n")
    out.extend(f"- {rule}" for rule in CROSS_RULES)
    out.append(ERRORS)
    return "\n".join(out)


def controller_models() -> dict[str, tuple[str, type[ControllerConfig]]]:
    """name -> (where it comes from, parameter model) of every controller there is: built
    in, installed (entry points; installing was the user's choice) and the outside files or
    modules the user allowed (``--plugin``)."""
    out: dict[str, tuple[str, type[ControllerConfig]]] = {
        name: ("built in", model) for name, model in CONTROLLERS.items()}  # fmt: skip
    for name in plugins.installed_names():
        module = plugins.module_for(name, None)
        out[name] = (f"installed: {module.__name__}", outside_model(module, name))
    for spec in sorted(plugins.allowed()):
        module = plugins.load(spec)
        model = outside_model(module, spec)
        out[model.model_fields["name"].default] = (f"--plugin {spec}", model)
    return out


def controllers_text(name: str | None = None) -> str:
    """The list of controllers, or one controller's parameters (type, default, allowed
    range, description with its unit) and capabilities, as plain text."""
    models = controller_models()
    if name is None:
        lines = [f"  {key:<18} {_doc(model)} [{where}]" for key, (where, model) in models.items()]
        return ("controllers (skyflock controllers NAME: its parameters):\n"
                + "\n".join(lines) + "\n")  # fmt: skip
    if name not in models:
        raise ConfigError("controller", name, f"one of: {', '.join(models)} (an outside file "
                          "or module: skyflock --plugin FILE controllers NAME)")  # fmt: skip
    where, model = models[name]
    default = model()
    speed = default.preferred_speed
    unit = "m/s^2, applied as v_d = v_meas + tau u" if model.output == "acceleration" else "m/s"
    head = [f"{name} ({where}): {_doc(model)}",
            f"  output: {model.output} ({unit}); avoids obstacles: "
            f"{'yes' if model.avoids_obstacles else 'no'}; preferred speed (fitness): "
            f"{'none' if speed is None else f'{speed:g} m/s by default'}"]  # fmt: skip
    rows = [("key", "type", "default", "allowed", "description")]
    for key, info in model.model_fields.items():
        if key in ("name", "module"):
            continue
        rows.append((f"controller.{key}", type_text(info), _literal(info.default).strip("`"),
                     range_text(info), info.description or ""))  # fmt: skip
    widths = [max(len(r[c]) for r in rows) for c in range(4)]
    body = ["  " + "  ".join(r[c].ljust(widths[c]) for c in range(4)) + "  " + r[4]
            for r in rows]  # fmt: skip
    return "\n".join(head + body) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
