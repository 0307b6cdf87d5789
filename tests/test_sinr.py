"""The SINR link model: link budget, fading statistics, interference and its cut-off."""

from __future__ import annotations

import numpy as np
import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.errors import ConfigError
from skyflock.sim import comms, step
from skyflock.sim.comms import fading_gain, link_budget, link_ok, mean_power

SINR = ['comms.link="sinr"']


@pytest.mark.parametrize("path_loss", ["free_space", "log_distance"])
def test_an_isolated_pair_links_up_to_the_budget_distance_and_not_beyond(path_loss):
    sc = load_scenario("default", [*SINR, f'comms.path_loss="{path_loss}"', 'comms.fading="none"',
                                   "comms.range=5000"])  # fmt: skip
    m = comms.params(sc)
    d = link_budget(sc)["budget_range"]
    # by hand: 20 dBm = 0.1 W, -95 dBm = 3.162e-13 W, 10 dB = 10, (c / 4 pi f)^2 = 9.87e-5
    want = 1768.0 if path_loss == "free_space" else 255.0
    assert d == pytest.approx(want, rel=0.01)
    for r, works in ((d * (1 - 1e-9), True), (d * (1 + 1e-6), False)):
        alone = mean_power(m, r)  # the sender's slot holds only the sender
        assert link_ok(m, r, 3, 0, 1, alone) == works


def test_rayleigh_fading_gives_the_closed_form_success_probability():
    """P(success) = P(|h|^2 >= theta N0 / Pbar) = exp(-theta N0 / Pbar(r))."""
    sc = load_scenario("default", [*SINR, "comms.range=5000"])
    m = comms.params(sc)
    r = 200.0
    alone = mean_power(m, r)
    ok = np.array([link_ok(m, r, k, 0, 1, alone) for k in range(20000)])
    p = np.exp(-m.threshold * m.noise_w / mean_power(m, r))
    assert ok.mean() == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / ok.size))


@pytest.mark.parametrize("k_factor", [0.0, 5.0, 200.0])
def test_rician_gain_has_unit_mean_and_shrinking_spread(k_factor):
    m = comms.params(load_scenario("default", [*SINR, 'comms.fading="rician"',
                                               f"comms.rician_k={k_factor}"]))  # fmt: skip
    g = np.array([fading_gain(m, k, 2, 7) for k in range(40000)])
    assert g.mean() == pytest.approx(1.0, abs=0.02)
    # Var |h|^2 = (2K + 1) / (K + 1)^2 for a unit-mean Rician gain
    assert g.var() == pytest.approx((2 * k_factor + 1) / (k_factor + 1) ** 2, rel=0.06)


def _success(extent, *extra):
    """ALOHA (every drone in one slot): the interference-limited case."""
    traj = simulate("default", [*SINR, 'comms.mac="aloha"', "comms.range=100",
                                f"swarm.extent={extent}", "arena.size=4000", "run.duration=4",
                                *extra])  # fmt: skip
    return float(traj.link_success.values[1:].mean()), float(traj.neighbors_in_range[1:].mean())


def test_a_dense_swarm_loses_more_links_than_a_sparse_one():
    dense, n_dense = _success(200)
    sparse, n_sparse = _success(2000)
    assert n_dense > n_sparse > 0.5  # both have pairs within range
    assert dense < 0.25 * sparse  # measured: 0.0012 against 0.091
    quieter, _ = _success(200, "comms.tx_probability=0.1")
    assert quieter / 0.1 > 1.5 * dense  # per message sent: fewer transmitters interfere


def test_the_interference_cutoff_changes_the_success_ratio_very_little():
    """Documented bound: leaving out interferers below 10 % of the noise floor (1.4 km away
    here) moves the link success ratio of a 2 km swarm by less than 5 % (relative) against
    a cut-off of 0.1 % (7 km, everybody); measured 1.1 %."""
    extra = "comms.tx_probability=0.3"
    tight, _ = _success(2000, "comms.interference_cutoff=0.001", extra)
    loose, _ = _success(2000, extra)
    assert tight != loose  # the cut-off does leave interferers out
    assert abs(tight - loose) < 0.05 * tight
    core = step.params(load_scenario("default", SINR))
    assert core.search_range == pytest.approx(link_budget(load_scenario("default", SINR))
                                           ["interference_range"])  # fmt: skip


@pytest.mark.parametrize(
    ("override", "field"),
    [("comms.sinr_threshold=10", "comms.sinr_threshold"),
     ('comms.tx_power="20"', "comms.tx_power"),
     ('comms.noise_floor="-95 dB"', "comms.noise_floor"),
     ("comms.rician_k=-1", "comms.rician_k"),
     ("comms.tx_probability=0", "comms.tx_probability"),
     ("comms.path_loss_exponent=9", "comms.path_loss_exponent")],
)  # fmt: skip
def test_bad_radio_input_is_a_config_error(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_scenario("default", [*SINR, override])
