"""Read scenarios from TOML files or shipped presets, apply ``--set`` overrides, report errors.

All failures become :class:`skyflock.errors.ConfigError` with a one-line message that
names the field, the value and what is allowed.
"""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, get_args, get_origin

import tomli_w
from pydantic import BaseModel, ValidationError

from skyflock.config.controllers import controller_model
from skyflock.config.rules import bounds
from skyflock.config.schema import Scenario
from skyflock.config.sections import expand_section_presets
from skyflock.errors import ConfigError, FileError

PRESET_PACKAGE = "skyflock.config.presets"


def list_presets() -> dict[str, str]:
    """Map of preset name to its one-line description (the TOML's first comment)."""
    out = {}
    for entry in sorted(resources.files(PRESET_PACKAGE).iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            lines = entry.read_text().splitlines()
            out[entry.name[:-5]] = lines[0].lstrip("# ").strip() if lines else ""
    return out


def read_source(source: str | Path) -> dict[str, Any]:
    """Raw dict of a preset name or a TOML file path."""
    path = Path(source)
    presets = list_presets()
    is_path = path.suffix == ".toml" or len(path.parts) > 1 or str(source) not in presets
    if is_path and (path.exists() or path.suffix == ".toml"):
        if not path.is_file():
            raise ConfigError("scenario", str(source), "an existing TOML file or a preset name")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ConfigError("scenario", str(source), "a UTF-8 TOML file") from None
        except OSError as exc:
            raise FileError(path, f"cannot read the scenario ({os.strerror(exc.errno)})") from exc
    else:
        name = str(source)
        if name not in presets:
            raise ConfigError("scenario", name, f"a TOML file or one of: {', '.join(presets)}")
        text = resources.files(PRESET_PACKAGE).joinpath(f"{name}.toml").read_text()
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("scenario", str(source), f"a valid TOML file ({exc})") from None


def parse_override(item: str) -> tuple[list[str], Any]:
    """Split ``section.key=value``; the value is read as a TOML literal, else as a string.

    ``section={key = value, ...}`` (a TOML inline table) replaces a whole section, e.g.
    ``controller={name = "olfati_saber", c1 = 1.0}`` to swap the controller of a preset
    without inheriting the old controller's keys.
    """
    if "=" not in item:
        raise ConfigError("--set", item, "section.key=value or section={inline table}")
    path, raw = item.split("=", 1)
    keys = path.strip().split(".")
    value = parse_value(raw)
    whole = len(keys) == 1 and keys[0] and isinstance(value, dict)
    if not whole and (len(keys) < 2 or not all(keys)):
        raise ConfigError("--set", item, "section.key=value or section={inline table}")
    return keys, value


def parse_value(raw: str) -> Any:
    """A value read as a TOML literal (number, boolean, "string", array), else a string."""
    try:
        return tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return raw.strip()


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Return a copy of ``data`` with each ``section.key=value`` set."""
    out = _deep_copy(data)
    for item in overrides:
        keys, value = parse_override(item)
        node = out
        for key in keys[:-1]:
            child = node.setdefault(key, {})
            if not isinstance(child, dict):
                raise ConfigError(".".join(keys), value, f"{key} is a value, not a section")
            node = child
        node[keys[-1]] = value
    return out


def load_scenario(source: str | Path = "default", overrides: list[str] | None = None) -> Scenario:
    """Load a preset or TOML file, apply overrides, validate."""
    return validate(apply_overrides(read_source(source), overrides or []))


def validate(data: dict[str, Any], code: bool = True,
             recorded: dict[str, Any] | None = None) -> Scenario:  # fmt: skip
    """Validate a raw dict into a :class:`Scenario`, raising :class:`ConfigError`.

    ``code=False`` reads a recorded scenario without importing its controller's code: an
    outside controller becomes a ``RecordedController`` with the capabilities of
    ``recorded`` (what the run stored: ``sim.controllers.registry.provenance``).
    """
    context = {"code": code, "recorded": recorded}
    try:
        return Scenario.model_validate(expand_section_presets(data), context=context)
    except ValidationError as exc:
        original = (exc.errors()[0].get("ctx") or {}).get("error")
        # the cause of a plugin's error (its import) stays, for --debug's traceback
        raise _to_config_error(exc, data) from getattr(original, "__cause__", None)


def dump_toml(scenario: Scenario) -> str:
    """The scenario as TOML text (round-trips through :func:`validate`)."""
    return tomli_w.dumps(scenario.model_dump(mode="json", exclude_none=True))


def _deep_copy(data: dict[str, Any]) -> dict[str, Any]:
    return {k: _deep_copy(v) if isinstance(v, dict) else v for k, v in data.items()}


def _to_config_error(exc: ValidationError, data: dict[str, Any]) -> ConfigError:
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"] if not isinstance(p, int)]
    ctx = err.get("ctx") or {}
    original = ctx.get("error")
    if hasattr(original, "field"):
        return ConfigError(original.field, original.value, original.allowed)
    field = ".".join(loc) or "scenario"
    value = err.get("input")
    if err["type"] == "extra_forbidden":
        return ConfigError(field, value, f"known keys: {', '.join(_known_keys(loc[:-1], data))}")
    if original is not None:
        return ConfigError(field, value, str(original))
    return ConfigError(field, value, _allowed_text(loc, data, err["msg"]))


def _model_at(loc: list[str], data: dict[str, Any]) -> type[BaseModel] | None:
    model: type[BaseModel] = Scenario
    node: Any = data
    for part in loc:
        if part == "controller":
            node = node.get("controller", {}) if isinstance(node, dict) else {}
            try:  # the section's own model: a plugin's Params lists a plugin's keys
                model = controller_model(node if isinstance(node, dict) else {})
            except ConfigError:
                return None
            continue
        info = model.model_fields.get(part)
        inner = _section_type(info.annotation) if info is not None else None
        if inner is None:
            return None
        model = inner
        node = node.get(part, {}) if isinstance(node, dict) else {}
    return model


def _section_type(annotation: Any) -> type[BaseModel] | None:
    """The model of a section field, or of the items of a tuple of sections (obstacles)."""
    if get_origin(annotation) is tuple and get_args(annotation):
        annotation = get_args(annotation)[0]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def _known_keys(loc: list[str], data: dict[str, Any]) -> list[str]:
    model = _model_at(loc, data)
    return list(model.model_fields) if model else []


def _allowed_text(loc: list[str], data: dict[str, Any], msg: str) -> str:
    """Describe a field's allowed range from its annotation and constraints."""
    model = _model_at(loc[:-1], data)
    info = model.model_fields.get(loc[-1]) if model and loc else None
    if info is None:
        return msg
    parts = [f"{sym} {limit}" for sym, limit in bounds(info)]
    kind = getattr(info.annotation, "__name__", str(info.annotation))
    rng = " and ".join(parts)
    text = f"{kind} {rng}".strip() if rng else kind
    if "finite" in msg:
        text = f"a finite {text}"
    elif not rng:
        text = msg
    return f"{text} ({info.description})" if info.description else text
