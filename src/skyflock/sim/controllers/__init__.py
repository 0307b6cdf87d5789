"""Controllers: kernels sharing one protocol (``base``), compiled into the loop by ``registry``."""

from skyflock.sim.controllers.registry import (
    BY_IDENT,
    REGISTRY,
    Controller,
    agent_params,
    for_scenario,
    get,
    register,
    register_builtins,
)

register_builtins()

__all__ = ["BY_IDENT", "REGISTRY", "Controller", "agent_params", "for_scenario", "get",
           "register", "register_builtins"]  # fmt: skip
