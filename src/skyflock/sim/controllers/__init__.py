"""Controllers: a registry of compiled kernels sharing one protocol (see ``base``)."""

from skyflock.sim.controllers import vasarhelyi  # noqa: F401  (registers itself)
from skyflock.sim.controllers.base import REGISTRY, ControllerSpec, get, register

__all__ = ["REGISTRY", "ControllerSpec", "get", "register"]
