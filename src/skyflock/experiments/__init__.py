"""The paper's experiments and the theory checks, as library functions (see base.py)."""

from skyflock.experiments import (  # noqa: F401
    centroid,
    delay,
    faults,
    fig2,
    fig3,
    fig4,
    friction,
    lyapunov,
    poisson,
    table1,
    vicsek,
    weights,
)
from skyflock.experiments.base import REGISTRY, Result, experiment

__all__ = ["REGISTRY", "Result", "experiment"]
