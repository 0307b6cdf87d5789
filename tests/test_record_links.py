"""run.record_links: the links the link model delivered at the last refresh before each
record, read from the neighbour table (record.links), through the run folder's parts and
trajectory.nc to the viewer's data."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.errors import ConfigError
from skyflock.geometry.neighbors import pairs_within
from skyflock.record import links, load_trajectory
from skyflock.viewer import payload

# one refresh per record interval: the last refresh before record k is made on the
# positions of record k - 1
ONE_REFRESH = ["run.duration=3", "sensing.refresh_period=0.5", "run.record_interval=0.5",
               'comms.link="lossy"', 'run.record_links="lists"']  # fmt: skip


def delivered(traj, k):
    """The (receiver, sender) pairs recorded at record k."""
    counts = traj.links_heard.values
    who = links.split(counts, traj.links_from.values)[k]
    receivers = np.repeat(np.arange(counts.shape[1]), counts[k])
    return set(zip(receivers.tolist(), who.tolist(), strict=True))


def test_without_losses_the_delivered_links_are_every_pair_within_range():
    traj = simulate(load_scenario("tiny", [*ONE_REFRESH, "comms.loss_probability=0"]))
    sc_range = 100.0
    assert traj.links_heard.values[0].sum() == 0  # no refresh before t = 0
    for k in range(1, traj.sizes["time"]):
        pos, active = traj.pos.values[k - 1], traj.active.values[k - 1]
        ii, jj, _ = pairs_within(np.ascontiguousarray(pos), active, sc_range, 0.0)
        expected = set(zip(ii.tolist(), jj.tolist(), strict=True))
        expected |= {(j, i) for i, j in expected}
        assert delivered(traj, k) == expected
    assert traj.links_heard.values[1:].sum() > 0


def test_lossy_links_deliver_fewer_and_the_counts_are_the_links_heard():
    traj = simulate(load_scenario("tiny", [*ONE_REFRESH, "comms.loss_probability=0.8",
                                           "comms.loss_range=50"]))  # fmt: skip
    counts = traj.links_heard.values
    active = traj.active.values.sum(axis=1)
    # one refresh per interval: the kernels' count of links heard is the recorded one
    np.testing.assert_allclose(counts[1:].sum(axis=1), traj.neighbors_heard.values[1:] * active[1:])
    in_range = traj.neighbors_in_range.values[1:] * active[1:]
    assert np.all(counts[1:].sum(axis=1) < in_range)  # some failed: the check can fail
    for k in range(1, traj.sizes["time"]):
        pos = traj.pos.values[k - 1]
        for i, j in delivered(traj, k):
            assert i != j and np.linalg.norm(pos[i] - pos[j]) <= 100.0


def test_counts_only_and_the_run_folder_keeps_them(tmp_path):
    from skyflock.runner import run_and_save

    sc = load_scenario("tiny", ["run.duration=3", 'comms.link="sinr"', 'run.record_links="counts"'])
    paths, _ = run_and_save(sc, tmp_path / "run", progress=False, checkpoint_every=0)
    traj = load_trajectory(paths["trajectory"])
    assert "links_from" not in traj and traj.links_heard.shape == (4, 12)
    np.testing.assert_array_equal(traj.links_heard.values, simulate(sc).links_heard.values)
    run = payload.encode_run(traj, "sinr")
    assert run["links"]["model"] == "sinr" and "senders" not in run["links"]
    np.testing.assert_array_equal(payload.unblob(run["links"]["counts"]), traj.links_heard.values)


def test_lists_survive_the_parts_and_the_page_keeps_the_kept_records(tmp_path):
    from skyflock.record import parts

    sc = load_scenario("tiny", ONE_REFRESH)
    expected = simulate(sc)
    from skyflock.runner import run_and_save

    paths, _ = run_and_save(sc, tmp_path / "run", progress=False, checkpoint_every=0)
    traj = load_trajectory(paths["trajectory"])
    np.testing.assert_array_equal(traj.links_from.values, expected.links_from.values)
    assert parts.PARTS  # (the parts folder is replaced by trajectory.nc when the run ends)
    run = payload.encode_run(traj, "lists", every=2)
    kept = payload.kept_records(traj.sizes["time"], 2)
    per_record = links.split(traj.links_heard.values, traj.links_from.values)
    np.testing.assert_array_equal(payload.unblob(run["links"]["senders"]),
                                  np.concatenate([per_record[k] for k in kept]))  # fmt: skip


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (['run.record_links="counts"'], "'none' with disk links"),
        (['run.record_links="lists"', 'comms.link="lossy"', "comms.max_age=0"],
         "comms.max_age < sensing.refresh_period"),
    ],
)  # fmt: skip
def test_record_links_needs_a_neighbour_table(sets, message):
    with pytest.raises(ConfigError, match=r"run\.record_links") as err:
        load_scenario("tiny", sets)
    assert message in str(err.value)
