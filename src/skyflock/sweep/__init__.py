"""Sweeps and Monte Carlo over config paths, on one machine or a Dask cluster."""

from skyflock.sweep.launch import resume, run_sweep
from skyflock.sweep.spec import Axis, Sweep, Task, expand, parse_axis

__all__ = ["Axis", "Sweep", "Task", "expand", "parse_axis", "resume", "run_sweep"]
