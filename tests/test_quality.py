"""Run status (metrics.quality): the labels that decide whether a run counts as a flock."""

from __future__ import annotations

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skyflock.metrics.quality import (
    STATUSES,
    add_status,
    is_flock,
    is_intact,
    run_status,
    tally,
)


@pytest.mark.parametrize(
    "row,status",
    [
        ({"collision_events_total": 0, "n_clusters": 1.0, "link_success": 1.0}, "ok"),
        ({"collision_events_total": 3, "n_clusters": 1.0, "link_success": 1.0}, "collisions"),
        ({"collision_events_total": 100, "n_clusters": 1.0, "link_success": 1.0}, "collapsed"),
        ({"collision_events_total": 0, "n_clusters": 1.6, "link_success": 1.0}, "fragmented"),
        ({"collision_events_total": 0, "n_clusters": 1.0, "link_success": 0.1}, "deaf"),
        ({"collision_events": 150, "n_clusters": 9.0, "link_success": 0.0}, "collapsed"),
        ({"collision_events": 2, "n_clusters": 1.0}, "collisions"),  # no link column: not deaf
        ({"collision_events_total": 10, "n_clusters": 1.0, "link_success": 1.0}, "colliding"),
        ({"collision_events_total": 9, "n_clusters": 1.0, "link_success": 1.0}, "collisions"),
        ({"collision_events_total": 0, "n_clusters": 1.0, "off_target_share": 1.0}, "lost"),
        ({"collision_events_total": 0, "n_clusters": 1.0, "off_target_share": 0.99}, "ok"),
        ({"collision_events_total": 0, "n_clusters": 1.0, "off_target_share": float("nan")}, "ok"),
    ],
)
def test_status_of_a_run(row, status):
    assert run_status(row, 100) == status


def test_a_run_without_its_metrics_is_an_error_not_ok():
    with pytest.raises(KeyError, match="n_clusters"):
        run_status({"collision_events_total": 0}, 100)
    with pytest.raises(KeyError, match="collision_events"):
        run_status(pd.Series({"n_clusters": 1.0}), 100)


@given(st.integers(0, 10_000), st.floats(0, 50), st.floats(0, 1), st.integers(1, 1000),
       st.floats(0, 1))  # fmt: skip
def test_flock_runs_are_exactly_the_unbroken_ones(events, clusters, links, n, off):
    status = run_status({"collision_events_total": events, "n_clusters": clusters,
                         "link_success": links, "off_target_share": off}, n)  # fmt: skip
    assert status in STATUSES
    broken = events >= 0.1 * n or clusters > 1.5
    assert is_intact(pd.Series([status])).item() == (not broken)
    assert is_flock(pd.Series([status])).item() == (not broken and links >= 0.2 and off < 1)


def test_add_status_and_tally():
    table = pd.DataFrame({"collision_events_total": [0, 5, 500], "n_clusters": [1, 1, 1],
                          "N": [100, 100, 100]})  # fmt: skip
    out = add_status(table, table.N)
    assert list(out.status) == ["ok", "collisions", "collapsed"]
    assert tally(out.status) == "1 ok, 1 collisions, 1 collapsed"
