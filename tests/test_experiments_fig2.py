"""The quick fig2 experiment end to end (the suite's longest test, in its own file so that the
two pytest workers of `make test` share the experiments' tests: ``--dist loadfile`` keeps a
file on one worker)."""

from __future__ import annotations

import pandas as pd
import pytest

from skyflock.experiments import REGISTRY

# one sweep worker, as in test_experiments.py (a cold run spends its time compiling)
WORKERS = 1


@pytest.mark.slow
def test_fig2_counts_only_flocks_and_reads_arrival_as_censored(tmp_path):
    from skyflock.experiments import fig2
    from skyflock.metrics.quality import STATUSES, is_flock

    result = REGISTRY["fig2"].run(tmp_path, quick=True, workers=WORKERS)
    data = pd.read_csv(result.data["runs"])
    assert set(data.status) <= set(STATUSES)
    assert (data.arrived == data.arrival_s.notna()).all()
    flock = data[is_flock(data.status)]
    # no flock arrives faster than its cruise speed beta v0 = c1/c2 = 2 m/s (10 % margin for
    # noise): 500 m to go, arrival counted R + d = 34 m out
    assert (flock.arrival_s.dropna() >= (500.0 - 34.0) / 2.2).all()
    quiet = data[(data.panel == "noise") & (data.outer_noise == 0)]
    ours = quiet[quiet.algorithm == "viragh_ctt"]
    assert is_flock(ours.status).all()
    slow, fast = (ours[ours.delay_s == d].arrival_s.mean() for d in (2.0, 0.0))
    assert slow > fast + 30  # the delay costs time
    radio = data[data.panel.isin(["sinr", "shared"])]
    free = radio[radio.panel == "sinr"]
    shared = radio[(radio.panel == "shared") & (radio.slots < radio.N)]
    assert len(shared) and (free.slots >= free.N).all()
    assert free.link_success.min() > 0.9  # a slot per drone: no interference
    assert shared.link_success.max() < free.link_success.min() - 0.2  # shared slots interfere
    tdma = free[free.algorithm == "viragh_ctt"]
    assert is_flock(tdma.status).all() and (tdma.n_clusters == 1).all()
    csma = data[data.panel == "csma"]  # carrier sense: contention without shared slots
    assert set(csma.mac) == {"csma"} and set(csma.slots) == set(fig2.QUICK["csma"][1])
    crowded, roomy = (csma[csma.slots == k] for k in (csma.slots.min(), csma.slots.max()))
    assert crowded.link_success.max() < roomy.link_success.min()  # fewer slots, more contention
    assert f"CSMA {crowded.slots.iloc[0]:g} slots minus {roomy.slots.iloc[0]:g} slots:" in (
        result.finding)  # fmt: skip
    for text in ("noise x delay interaction", "95 % CI"):
        assert text in result.finding
    again = REGISTRY["fig2"].run(tmp_path, quick=True, workers=WORKERS)  # resumes, runs nothing new
    pd.testing.assert_frame_equal(pd.read_csv(again.data["runs"]), data)
    assert again.finding == result.finding
