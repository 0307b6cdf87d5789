"""The paper's experiments and the theory checks, as library functions (see framework.py)."""

from skyflock.experiments import (  # noqa: F401
    centroid,
    delay,
    fault_estimation,
    fig2,
    fig3,
    fig4,
    friction,
    lyapunov,
    poisson,
    table1,
    vicsek_transition,
    weights,
)
from skyflock.experiments.framework import REGISTRY, Result, experiment

__all__ = ["REGISTRY", "Result", "experiment"]
