"""Emergent behaviour of full runs (fixed seeds; thresholds documented in docs/model.md)."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import list_presets, load_scenario
from skyflock.metrics import summary

ORDER_THRESHOLD = 0.7  # phi_corr over the last third of the 600 s default run


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_preset_forms_an_ordered_collision_free_flock(seed):
    s = summary(simulate("default", [f"run.seed={seed}"]))
    assert s["phi_corr"] > ORDER_THRESHOLD
    assert s["collision_events_total"] == 0
    assert s["n_clusters"] == pytest.approx(1.0)
    assert s["phi_wall"] < 1.0  # m


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_alignment_range_below_repulsion_range_gives_no_order(seed):
    """r0_frict < r0_rep: alignment only acts inside the repulsion zone; no order emerges."""
    s = summary(simulate("default", [f"run.seed={seed}", "controller.r0_frict=10"]))
    assert abs(s["phi_corr"]) < 0.1


def test_target_mission_gathers_the_flock_near_the_target():
    sc = load_scenario("tiny", ['mission.kind="target"', "mission.target=[60.0, 40.0]",
                                "mission.radius=15", "mission.slowdown=30", "run.duration=120",
                                'arena.shape="none"'])  # fmt: skip
    traj = simulate(sc)
    centroid = traj.pos.isel(time=-1).mean("agent").values
    assert np.linalg.norm(centroid - np.array([60.0, 40.0])) < 30.0
    assert float(traj.phi_vel.isel(time=slice(-10, None)).mean()) < 1.5  # holding, not passing


def test_3d_run_is_finite_and_flocks():
    """Eq. 9-10 in 3-D: 12 drones placed in a 50 m cube (every pair within c_r = 100 m at
    the start) form one ordered, collision-free flock. Seeds 0-9 gave phi_corr 0.86-0.94 over
    the last third, one cluster of 12, no collision and a minimum distance of 17.6 m or more
    (with the preset's 80 m cube, 2 of 8 seeds lost a drone). The arena's walls are vertical
    and z is unbounded, so the flock ends up flying along z."""
    sc = load_scenario("tiny", ["run.dims=3", "mission.target=[0.0, 0.0, 0.0]",
                                "swarm.extent=50", "run.duration=60"])  # fmt: skip
    traj = simulate(sc)
    s = summary(traj)
    assert traj.pos.shape[2] == 3
    assert np.isfinite(traj.pos.values).all()
    assert s["phi_corr"] > 0.8
    assert s["n_clusters"] == pytest.approx(1.0) and s["min_cluster_size"] == sc.swarm.count
    assert s["collision_events_total"] == 0
    assert s["min_distance"] > 5 * sc.vehicle.collision_distance
    assert traj.pos.values[-1, :, 2].std() > 5.0  # a 3-D cloud, not a plane


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_every_preset_runs_at_tiny_size(name):
    sc = load_scenario(name, ["run.duration=3", "run.record_interval=1"])
    traj = simulate(sc)
    assert traj.sizes["time"] == round(3 / sc.run.record_interval) + 1
    assert np.isfinite(traj.phi_corr.values[1:]).all()


@pytest.mark.slow
def test_free_preset_migrates_as_one_flock():
    traj = simulate("free")
    s = summary(traj)
    assert s["phi_corr"] > 0.9
    assert s["n_clusters"] == pytest.approx(1.0)
    assert s["collision_events_total"] == 0
    travelled = float(
        traj.pos.isel(time=-1).mean("agent")[0] - traj.pos.isel(time=0).mean("agent")[0]
    )
    assert travelled > 0.8 * 600 * 4.0 * 0.8  # most of v_flock * T towards +x
