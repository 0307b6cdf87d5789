"""Recorded runs: ``recording`` (what the time loop fills, and the layout of its counters),
``trajectory`` (xarray Datasets, saved to and loaded from NetCDF), ``parts`` (a run written
as it goes: parts and checkpoint of a run in progress or killed) and ``atomic`` (files
replaced atomically).

The trajectory functions are imported on first use, so that the simulator can take the
counter layout from ``recording`` without loading xarray. Nothing here imports the simulator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__all__ = ["Trajectory", "load_trajectory", "save_trajectory", "scenario_of", "to_trajectory"]

if TYPE_CHECKING:
    from skyflock.record.trajectory import (
        Trajectory,
        load_trajectory,
        save_trajectory,
        scenario_of,
        to_trajectory,
    )


def __getattr__(name: str):
    if name in __all__:
        from skyflock.record import trajectory

        return getattr(trajectory, name)
    raise AttributeError(f"module 'skyflock.record' has no attribute {name!r}")
