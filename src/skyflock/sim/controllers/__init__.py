"""Controllers: a registry of compiled kernels sharing one protocol (see ``base``)."""

from skyflock.sim.controllers import (  # noqa: F401  (each module registers itself)
    implicit_leaders,
    olfati_saber,
    reynolds,
    vasarhelyi,
    vicsek,
    viragh2014,
    viragh_ctt,
)
from skyflock.sim.controllers.base import REGISTRY, ControllerSpec, agent_params, get, register

__all__ = ["REGISTRY", "ControllerSpec", "agent_params", "get", "register"]
