"""skyflock: decentralized multi-UAV flocking under realistic conditions.

Heavy parts (numba kernels, xarray) are imported on first use, so ``import skyflock``
and ``skyflock --help`` stay fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["ConfigError", "Scenario", "__version__", "load_scenario", "simulate"]

if TYPE_CHECKING:
    from skyflock.api import simulate
    from skyflock.config import Scenario, load_scenario
    from skyflock.errors import ConfigError


def __getattr__(name: str):
    if name == "simulate":
        from skyflock.api import simulate

        return simulate
    if name in ("Scenario", "load_scenario"):
        from skyflock import config

        return getattr(config, name)
    if name == "ConfigError":
        from skyflock.errors import ConfigError

        return ConfigError
    raise AttributeError(name)
