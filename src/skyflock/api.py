"""The library's front door: ``simulate(config) -> Trajectory``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from skyflock.config import Scenario, load_scenario
from skyflock.record import Trajectory, to_trajectory


def simulate(
    config: Scenario | str | Path = "default",
    overrides: list[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    metrics: bool = True,
    threads: int | None = None,
    keep_partial: bool = False,
) -> Trajectory:
    """Run a scenario (object, preset name or TOML path) and return its trajectory.

    With ``metrics`` the per-time order parameters (``skyflock.metrics``) are added, and the
    lattice energy ``energy`` when ``run.record_energy`` is set.
    ``threads`` (default: $SKYFLOCK_THREADS or the usable cores) only changes speed.
    With ``keep_partial``, Ctrl-C returns the part recorded so far (``attrs["complete"]``
    is then 0) instead of raising.
    """
    from skyflock.sim.run import run

    sc = config if isinstance(config, Scenario) else load_scenario(config, overrides)
    if isinstance(config, Scenario) and overrides:
        from skyflock.config import apply_overrides, validate

        sc = validate(apply_overrides(config.model_dump(mode="json"), overrides))
    traj = to_trajectory(run(sc, progress, threads, keep_partial))
    if metrics:
        from skyflock.metrics import add_time_series

        traj = add_time_series(traj)
    return traj
