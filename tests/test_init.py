"""Initial state: placement, headings, history buffer."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.config import load_scenario
from skyflock.errors import ConfigError
from skyflock.geometry.neighbors import pairs_within_brute
from skyflock.sim.init import initial_state, placement
from skyflock.sim.step import build_model


@pytest.mark.parametrize("shape", ["square", "disc", "grid"])
@pytest.mark.parametrize("dims", [2, 3])
def test_placement_respects_region_and_min_separation(shape, dims):
    target = "[0.0, 0.0]" if dims == 2 else "[0.0, 0.0, 0.0]"
    sc = load_scenario("default", [f'swarm.placement="{shape}"', f"run.dims={dims}",
                                   f"mission.target={target}", "swarm.count=200"])  # fmt: skip
    pos = placement(sc)
    assert pos.shape == (200, dims)
    half = sc.swarm.extent / 2
    if shape == "disc":
        assert np.linalg.norm(pos, axis=1).max() <= half
    else:
        assert np.abs(pos).max() <= half
    _, _, r = pairs_within_brute(pos, np.ones(200, bool), sc.swarm.min_separation)
    assert (r < sc.swarm.min_separation).sum() == 0


def test_placement_is_uniform():
    """Quadrant counts of 4000 uniform points agree with 1000 each (chi-square, 3 dof)."""
    sc = load_scenario("default", ["swarm.count=4000", "swarm.min_separation=0",
                                   'arena.shape="none"'])  # fmt: skip
    pos = placement(sc)
    counts = np.histogram2d(pos[:, 0], pos[:, 1], bins=2)[0].ravel()
    chi2 = ((counts - 1000) ** 2 / 1000).sum()
    assert chi2 < 16.3  # p = 0.001


def test_too_dense_placement_is_a_config_error():
    sc = load_scenario("default", ["swarm.count=500", "swarm.extent=100",
                                   "swarm.min_separation=10", 'arena.shape="none"'])  # fmt: skip
    with pytest.raises(ConfigError) as info:
        placement(sc)
    assert info.value.field == "swarm.min_separation"


def test_history_ring_starts_with_the_initial_broadcast():
    sc = load_scenario("tiny", ["comms.delay=1.0", "sensing.refresh_period=0.2"])
    m = build_model(sc)
    st = initial_state(sc, m)
    assert st.hist_pos.shape[0] == 100 // 20 + 1  # delay and refresh in steps
    np.testing.assert_allclose(st.hist_pos[0], st.pos + st.sent_err)
    speeds = np.linalg.norm(st.vel, axis=1)
    np.testing.assert_allclose(speeds, sc.swarm.speed)


def test_default_preset_placement_respects_min_separation_over_many_seeds():
    """Regression: cells smaller than min_separation once let close pairs through (seed 41)."""
    worst = np.inf
    for seed in range(80):
        pos = placement(load_scenario("default", [f"run.seed={seed}"]))
        _, _, r = pairs_within_brute(pos, np.ones(len(pos), bool), 10.0)
        worst = min(worst, r.min() if len(r) else np.inf)
    assert worst >= 10.0


def test_a_run_that_cannot_fit_in_memory_is_a_config_error():
    from skyflock.sim.run import check_memory, memory_needed

    sc = load_scenario("default", ["swarm.count=10000000", "arena.size=150000",
                                   "swarm.extent=140000", "run.record_interval=0.01"])  # fmt: skip
    assert memory_needed(sc) > 1e13  # about 20 TB
    with pytest.raises(ConfigError) as info:
        check_memory(sc)
    assert info.value.field == "run.record_interval"
    assert "GiB" in str(info.value)
    check_memory(load_scenario("default"))  # the default run fits


def test_the_memory_estimate_counts_the_recorded_links():
    """run.record_links adds 4 bytes per drone and record (counts), and for lists the senders
    at the neighbour table's initial capacity (an estimate: the real size is the links'
    count)."""
    from skyflock.sim.comms.table import INITIAL_CAPACITY
    from skyflock.sim.run import memory_needed, records

    lossy = ['comms.link="lossy"', "comms.max_age=0.6"]
    sc = {kind: load_scenario("default", [*lossy, f'run.record_links="{kind}"'])
          for kind in ("none", "counts", "lists")}  # fmt: skip
    n, rows = sc["none"].swarm.count, records(sc["none"])
    assert memory_needed(sc["counts"]) - memory_needed(sc["none"]) == 4 * n * rows
    assert (memory_needed(sc["lists"]) - memory_needed(sc["counts"])
            == 4 * INITIAL_CAPACITY * n * rows)  # fmt: skip
