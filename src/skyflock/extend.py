"""Everything an outside controller imports (docs/controllers.md).

    from skyflock.extend import ControllerConfig, Field, compiled, smooth_cutoff

A controller module defines ``Params`` (a subclass of ``ControllerConfig`` with a ``name``
literal and its parameters, each with its unit in the description) and ``kernel``, a
function decorated with ``@compiled`` (skyflock's numba options) with the signature of
``skyflock.sim.controllers.base``; optionally ``pack(params) -> ndarray`` and
``pack_agents(scenario) -> (N, P) ndarray`` (``default_pack`` is the row skyflock builds
without them). Importing this module loads numba.
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from skyflock.config.controllers import ControllerConfig
from skyflock.config.schema import Scenario
from skyflock.geometry.jit import kernel as compiled
from skyflock.geometry.rngkernel import hash_uniform
from skyflock.geometry.shapes import braking_curve, cap_speed, self_propulsion, smooth_cutoff
from skyflock.sim.controllers.base import (
    CIRCLE,
    CTX_AGENT,
    CTX_KEY,
    CTX_REFRESH,
    PERIODIC,
    SQUARE,
    TARGET,
)
from skyflock.sim.controllers.registry import default_pack

__all__ = ["CIRCLE", "CTX_AGENT", "CTX_KEY", "CTX_REFRESH", "PERIODIC", "SQUARE", "TARGET",
           "ClassVar", "ControllerConfig", "Field", "Literal", "Scenario", "braking_curve",
           "cap_speed", "compiled", "default_pack", "hash_uniform", "self_propulsion",
           "smooth_cutoff"]  # fmt: skip
