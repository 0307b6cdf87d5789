"""Waypoint routes and targets known only to informed drones."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.config.controllers import OlfatiSaber
from skyflock.errors import ConfigError
from skyflock.metrics import centroid_distance
from skyflock.sim.mission import route

ROUTE = [[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]]


def test_route_visits_the_waypoints_in_order_at_the_target_speed():
    path = route(ROUTE, speed=3.0, pause=4.0)
    # knots: start, wait, first leg (50 s), wait, second leg (50 s); stays at the end
    np.testing.assert_allclose(path.times, [0.0, 4.0, 54.0, 58.0, 108.0])
    want = [[0, 0], [0, 0], [75, 0], [150, 0], [150, 75], [150, 150]]
    np.testing.assert_allclose(path.position([0.0, 2.0, 29.0, 56.0, 83.0, 500.0]), want)
    t = np.linspace(4.0, 54.0, 201)
    speed = np.linalg.norm(np.diff(path.position(t), axis=0), axis=1) / np.diff(t)
    np.testing.assert_allclose(speed, 3.0)


def test_one_waypoint_is_a_static_target():
    path = route([[5.0, 6.0]], speed=1.0, pause=10.0)
    np.testing.assert_allclose(path.position([0.0, 100.0]), [[5.0, 6.0], [5.0, 6.0]])


def test_the_flock_flies_the_route():
    traj = simulate("default", ['mission.kind="waypoints"', f"mission.waypoints={ROUTE}",
                                "mission.target_speed=2", 'arena.shape="none"',
                                "run.duration=300"])  # fmt: skip
    np.testing.assert_allclose(traj.target.values[-1], ROUTE[-1])
    gap = centroid_distance(traj).values
    assert gap[-1] < 5.0
    assert gap.max() < 80.0  # it kept up with the moving target on the way


def _olfati_informed(fraction: float):
    """The implicit_leaders preset as plain Olfati-Saber with the target known to some."""
    sc = load_scenario("implicit_leaders", ["run.duration=40"])
    lattice = sc.controller.model_dump(
        exclude={"name", "informed_fraction", "informed_count", "selection", "leader_targets"}
    )
    mission = sc.mission.model_copy(update={"known_by": "informed",
                                            "informed_fraction": fraction})  # fmt: skip
    return sc.model_copy(update={"controller": OlfatiSaber(**lattice), "mission": mission})


def test_informed_only_target_is_the_implicit_leaders_scheme():
    """Olfati-Saber with the target known to 10 % is, number for number, implicit leaders."""
    ours = simulate(_olfati_informed(0.1), metrics=False)
    theirs = simulate("implicit_leaders", ["run.duration=40"], metrics=False)
    assert np.array_equal(ours.pos.values, theirs.pos.values)
    uninformed = simulate(_olfati_informed(0.0), metrics=False)
    assert not np.array_equal(uninformed.pos.values, ours.pos.values)


def test_everyone_informed_is_the_same_as_known_by_all():
    base = ['mission.kind="target"', "mission.target=[60.0, 40.0]", "run.duration=20"]
    every = simulate("tiny", [*base, 'mission.known_by="informed"', "mission.informed_fraction=1"],
                     metrics=False)  # fmt: skip
    assert np.array_equal(every.pos.values, simulate("tiny", base, metrics=False).pos.values)


def test_nobody_informed_never_heads_for_the_target():
    base = ['mission.kind="target"', "mission.target=[300.0, 0.0]", 'arena.shape="none"',
            'swarm.heading="aligned"', "run.duration=60"]  # fmt: skip
    blind = simulate("tiny", [*base, 'mission.known_by="informed"', "mission.informed_count=0"])
    free = simulate("tiny", [b for b in base if not b.startswith("mission.")])
    assert np.array_equal(blind.pos.values, free.pos.values)


@pytest.mark.parametrize(
    ("preset", "overrides", "field"),
    [("default", ['mission.kind="waypoints"'], "mission.waypoints"),
     ("default", ['mission.kind="waypoints"', "mission.waypoints=[[1.0, 2.0, 3.0]]"],
      "mission.waypoints"),
     ("default", ['mission.known_by="informed"'], "mission.known_by"),
     ("implicit_leaders", ['mission.known_by="informed"'], "mission.known_by"),
     ("olfati2006", ['mission.known_by="informed"', "mission.informed_count=101"],
      "mission.informed_count")],
)  # fmt: skip
def test_bad_missions_are_config_errors(preset, overrides, field):
    with pytest.raises(ConfigError, match=field):
        load_scenario(preset, overrides)
