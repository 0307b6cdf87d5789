"""The paper's experiments and the theory checks, as library functions (see base.py)."""

from skyflock.experiments import delay, poisson, vicsek  # noqa: F401 - they register
from skyflock.experiments.base import REGISTRY, Result, experiment

__all__ = ["REGISTRY", "Result", "experiment"]
