"""The paper's experiments and the theory checks, as library functions (see base.py)."""

from skyflock.experiments import centroid, delay, lyapunov, paper, poisson, vicsek  # noqa: F401
from skyflock.experiments.base import REGISTRY, Result, experiment

__all__ = ["REGISTRY", "Result", "experiment"]
