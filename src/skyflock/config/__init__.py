"""Typed, versioned scenario configuration: schema, TOML loading, presets."""

from skyflock.config.controllers import CONTROLLERS
from skyflock.config.loader import (
    apply_overrides,
    dump_toml,
    list_presets,
    load_scenario,
    validate,
)
from skyflock.config.schema import SCHEMA_VERSION, Scenario

__all__ = [
    "CONTROLLERS",
    "SCHEMA_VERSION",
    "Scenario",
    "apply_overrides",
    "dump_toml",
    "list_presets",
    "load_scenario",
    "validate",
]
