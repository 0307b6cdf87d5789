"""Cross-field rules of a scenario, checked after the fields themselves (STYLE 7)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import annotated_types
import numpy as np

from skyflock.config.controllers import CONTROLLERS, ImplicitLeaders, OlfatiSaber
from skyflock.config.section import _CrossError

if TYPE_CHECKING:
    from skyflock.config.schema import Mission, Scenario, Sensing


def check_classic(sc: Scenario) -> None:
    """The classic (ideal, discrete-time) mode has no delay, sensor lag or noise sources."""
    if sc.weather.active:
        raise _CrossError("weather", sc.weather.preset, "no weather in run.mode = 'classic'")
    rules = (
        ("comms.delay", sc.comms.delay, sc.comms.delay == 0, "0"),
        ("sensing.refresh_period", sc.sensing.refresh_period,
         math.isclose(sc.sensing.refresh_period, sc.run.dt), f"run.dt = {sc.run.dt} s"),
        ("sensing.gps_noise", sc.sensing.gps_noise, sc.sensing.gps_noise == 0, "0"),
        ("noise.outer", sc.noise.outer, sc.noise.outer == 0, "0"),
        ("comms.link", sc.comms.link, sc.comms.link == "disk", "'disk'"),
    )  # fmt: skip
    for field, value, ok, allowed in rules:
        if not ok:
            raise _CrossError(field, value, f"{allowed} in run.mode = 'classic'")


def check_periodic(sc: Scenario) -> None:
    """Minimum-image distances need ranges below half the box; a torus has no target."""
    half = 0.5 * sc.arena.size
    if sc.comms.range >= half:
        raise _CrossError(
            "comms.range", sc.comms.range, f"< arena.size / 2 = {half} m in a periodic arena"
        )
    if sc.mission.has_target:
        raise _CrossError("mission.kind", sc.mission.kind, "'none' in a periodic arena")


def check_faults(sc: Scenario) -> None:
    """Faulty drones exist, the fault has the run's dimensions, the window whole steps."""
    f = sc.faults
    for agent in f.agents:
        if not 0 <= agent < sc.swarm.count:
            raise _CrossError("faults.agents", agent, f"0 .. {sc.swarm.count - 1} (swarm.count)")
    if f.additive and len(f.additive) != sc.run.dims:
        raise _CrossError("faults.additive", f.additive, f"{sc.run.dims} components (run.dims)")
    if f.compensate and f.estimator == "none":
        raise _CrossError("faults.compensate", True, "false, or an estimator ('batch', 'rls')")
    if f.estimator == "batch":
        check_whole_steps("faults.window", f.window, sc.run.dt)
        if round(f.window / sc.run.dt) < 2:
            raise _CrossError("faults.window", f.window, f">= 2 steps of run.dt = {sc.run.dt} s")


def check_energy(sc: Scenario) -> None:
    """H(t) is the Olfati-Saber lattice energy, for one static target or none."""
    if not isinstance(sc.controller, OlfatiSaber):
        raise _CrossError(
            "run.record_energy", True, f"false with controller {sc.controller.name!r} (H is "
            "defined for the Olfati-Saber family: olfati_saber, implicit_leaders)",
        )  # fmt: skip
    if sc.mission.kind not in ("none", "target"):
        raise _CrossError("run.record_energy", True, "false with a moving target")
    if isinstance(sc.controller, ImplicitLeaders) and sc.controller.leader_targets:
        raise _CrossError("run.record_energy", True, "false with controller.leader_targets")


def check_record_links(sc: Scenario) -> None:
    """Delivered links are read from the neighbour table, which lossy links keep when a
    message is held for at least one refresh (sim.comms)."""
    if sc.comms.link == "disk" and sc.weather.link_loss == 0.0:
        raise _CrossError("run.record_links", sc.run.record_links, "'none' with disk links "
                          "(every link within range is delivered: the viewer's 'within range' "
                          "links are the delivered ones)")  # fmt: skip
    if sc.comms.max_age < sc.sensing.refresh_period - 1e-9:
        raise _CrossError("run.record_links", sc.run.record_links, "'none' with comms.max_age < "
                          f"sensing.refresh_period = {sc.sensing.refresh_period} s (no "
                          "neighbour table to read them from)")  # fmt: skip


def check_obstacles(sc: Scenario) -> None:
    """Obstacles need a controller that avoids them, and centres in the run's dimensions."""
    if not sc.controller.avoids_obstacles:
        avoiders = [name for name, m in CONTROLLERS.items() if m.avoids_obstacles]
        raise _CrossError(
            "arena.obstacles",
            f"{len(sc.arena.obstacles)} obstacle(s)",
            f"none with controller {sc.controller.name!r} (obstacles are avoided by: "
            f"{', '.join(avoiders)})",
        )
    if sc.arena.shape == "periodic":
        raise _CrossError("arena.obstacles", "obstacles", "none in a periodic arena")
    for k, ob in enumerate(sc.arena.obstacles):
        want = 2 if ob.shape == "cylinder" else sc.run.dims
        if len(ob.centre) != want:
            raise _CrossError(
                f"arena.obstacles[{k}].centre", ob.centre, f"{want} coordinates for a {ob.shape}"
            )


def check_route(mission: Mission, dims: int) -> None:
    """A waypoint route needs at least one point, each in the run's dimensions."""
    if not mission.waypoints:
        raise _CrossError("mission.waypoints", mission.waypoints, "at least one point")
    for point in mission.waypoints:
        if len(point) != dims:
            raise _CrossError("mission.waypoints", point, f"{dims} coordinates (run.dims)")


def check_informed(sc: Scenario) -> None:
    """Informed-only targets need a target, a count that fits, and not implicit_leaders."""
    m = sc.mission
    if not m.has_target:
        raise _CrossError("mission.known_by", m.known_by, "'all' when mission.kind = 'none'")
    if isinstance(sc.controller, ImplicitLeaders):
        raise _CrossError(
            "mission.known_by",
            m.known_by,
            "'all' with implicit_leaders (its informed agents are set by controller.informed_*)",
        )
    if m.informed_count is not None and m.informed_count > sc.swarm.count:
        raise _CrossError(
            "mission.informed_count", m.informed_count, f"<= swarm.count = {sc.swarm.count}"
        )


def check_waypoint_box(mission: Mission, dims: int) -> None:
    """The random waypoint box and speed range must make sense."""
    for name in ("region_low", "region_high"):
        if len(getattr(mission, name)) != dims:
            raise _CrossError(f"mission.{name}", getattr(mission, name), f"{dims} coordinates")
    if any(lo >= hi for lo, hi in zip(mission.region_low, mission.region_high, strict=True)):
        raise _CrossError("mission.region_high", mission.region_high, "> mission.region_low")
    if mission.speed_min > mission.speed_max:
        raise _CrossError(
            "mission.speed_min", mission.speed_min, f"<= mission.speed_max = {mission.speed_max}"
        )
    if mission.start and len(mission.start) != dims:
        raise _CrossError("mission.start", mission.start, f"{dims} coordinates or empty")


def placement_half_diagonal(placement: str, extent: float) -> float:
    """Largest horizontal distance from the centre to a placed drone, in m."""
    return extent / 2 if placement == "disc" else extent * math.sqrt(2) / 2


def bounds(info) -> list[tuple[str, float]]:
    """The (symbol, limit) pairs of a field's gt/ge/lt/le constraints, e.g. [(">", 0)]."""
    kinds = ((annotated_types.Gt, "gt", ">"), (annotated_types.Ge, "ge", ">="),
             (annotated_types.Lt, "lt", "<"), (annotated_types.Le, "le", "<="))  # fmt: skip
    return [(sym, getattr(m, attr)) for kind, attr, sym in kinds for m in info.metadata
            if isinstance(m, kind)]  # fmt: skip


def gps_transition(h: float, damping: float, spring: float) -> np.ndarray:
    """A of one GPS error step [err, rate] <- A [err, rate] + b xi (DESIGN section 2 step 4)."""
    return np.array(
        [[1.0 - spring * h * h, h * (1.0 - damping * h)], [-spring * h, 1.0 - damping * h]]
    )


def check_gps_stable(sensing: Sensing) -> None:
    """Raise unless the discrete GPS error process (stepped every t_s) is stable."""
    h, lam, k = sensing.refresh_period, sensing.gps_damping, sensing.gps_spring
    if np.abs(np.linalg.eigvals(gps_transition(h, lam, k))).max() >= 1.0:
        raise _CrossError(
            "sensing.gps_damping",
            lam,
            f"a value for which the GPS error process is stable at refresh_period = {h} s "
            f"(roughly gps_damping * refresh_period < 2 and gps_spring * refresh_period^2 "
            f"small)",
        )


def check_whole_steps(
    field: str, value: float, dt: float, unit: str = "run.dt", minimum: int = 1
) -> None:
    """Raise unless ``value`` is a whole number (>= ``minimum``) of steps of length ``dt``."""
    steps = value / dt
    if not math.isfinite(steps):  # value / dt overflows: no whole number of steps exists
        raise _CrossError(field, value, f"a whole multiple of {unit} = {dt} s (the ratio "
                          "overflows)")  # fmt: skip
    if abs(steps - round(steps)) > 1e-6 or round(steps) < minimum:
        least = ", at least one" if minimum else ""
        raise _CrossError(field, value, f"a whole multiple of {unit} = {dt} s{least}")
