"""Pin the public API: a change here is a change users will notice."""

from __future__ import annotations

import inspect

import skyflock
import skyflock.config
import skyflock.metrics
import skyflock.record


def test_top_level_names():
    assert sorted(skyflock.__all__) == [
        "ConfigError", "Scenario", "__version__", "load_scenario", "simulate",
    ]  # fmt: skip
    for name in skyflock.__all__:
        assert getattr(skyflock, name) is not None


def test_simulate_signature():
    params = list(inspect.signature(skyflock.simulate).parameters)
    assert params == ["config", "overrides", "progress", "metrics", "threads", "keep_partial"]


def test_submodule_exports():
    assert set(skyflock.config.__all__) == {
        "CONTROLLERS", "SCHEMA_VERSION", "Scenario", "apply_overrides", "dump_toml",
        "list_presets", "load_scenario", "validate",
    }  # fmt: skip
    assert set(skyflock.record.__all__) == {
        "Trajectory", "load_trajectory", "save_trajectory", "scenario_of", "to_trajectory",
    }  # fmt: skip
    assert {"summary", "fitness", "add_time_series", "phi_corr", "phi_vel", "phi_wall",
            "phi_coll", "graph_metrics"} <= set(skyflock.metrics.__all__)  # fmt: skip


def test_trajectory_layout():
    traj = skyflock.simulate("tiny", ["run.duration=2"])
    assert traj.pos.dims == ("time", "agent", "axis")
    assert traj.active.dims == ("time", "agent")
    for name in ("phi_corr", "phi_vel", "phi_coll", "phi_wall", "n_clusters", "min_distance",
                 "collision_events", "link_success"):  # fmt: skip
        assert traj[name].dims == ("time",)
    assert {"scenario", "seed", "skyflock_version", "complete"} <= set(traj.attrs)
