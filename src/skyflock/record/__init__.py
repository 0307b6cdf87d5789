"""Trajectories: recorded runs as xarray Datasets, saved to and loaded from NetCDF."""

from skyflock.record.trajectory import (
    Trajectory,
    load_trajectory,
    save_trajectory,
    scenario_of,
    to_trajectory,
)

__all__ = ["Trajectory", "load_trajectory", "save_trajectory", "scenario_of", "to_trajectory"]
