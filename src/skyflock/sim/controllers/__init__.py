"""Controllers: a registry of compiled kernels sharing one protocol (see ``base``)."""

from skyflock.sim.controllers import olfati_saber, vasarhelyi  # noqa: F401  (register)
from skyflock.sim.controllers.base import REGISTRY, ControllerSpec, get, register

__all__ = ["REGISTRY", "ControllerSpec", "get", "register"]
