"""Medium access (tdma, csma, aloha) and the neighbour table of lossy links (issue 11).

The kernels of one refresh are called directly on drones placed by hand (``Radio``), and
checked against closed forms and a plain-Python reference of the medium access.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skyflock.api import simulate
from skyflock.config import load_scenario
from skyflock.errors import ConfigError
from skyflock.geometry.neighbors import build_grid, candidates
from skyflock.geometry.rngkernel import hash_uniform
from skyflock.metrics import summary
from skyflock.sim import comms, loop
from skyflock.sim.comms import (
    ALOHA,
    CSMA,
    SILENT,
    fading_gain,
    mean_power,
    new_link_state,
    receive,
    schedule_frame,
    scratch,
)
from skyflock.sim.init import initial_state
from skyflock.sim.step import build_model

SINR = ['comms.link="sinr"']


def transmits_reference(m, q, i):
    return m.tx_probability >= 1.0 or hash_uniform(m.tx_key, q, i, 0) < m.tx_probability


def schedule_reference(model, pos, active, q):
    """Plain-Python medium access of frame q (docs/model.md section 4): slot per drone or -1."""
    m, period = model.links, model.core.period
    md = m.medium
    n = len(pos)
    sched = np.full(n, SILENT)
    for i in range(n):
        if active[i] and transmits_reference(m, q, i):
            sched[i] = 0 if md.mac == ALOHA else i % md.slots
    if md.mac != CSMA:
        return sched
    contenders = [i for i in range(n) if sched[i] != SILENT]
    start = {i: min(int(hash_uniform(md.mac_key, q, i, 0) * md.slots), md.slots - 1)
             for i in contenders}  # fmt: skip
    backoff = {i: hash_uniform(md.mac_key, q, i, 1) for i in contenders}
    sched[:] = SILENT
    waiting: list[int] = []
    for s in range(md.slots):
        queue = sorted(waiting + [i for i in contenders if start[i] == s], key=lambda i: backoff[i])
        senders: list[int] = []
        waiting = []
        for i in queue:
            if any(mean_power(m, distance(pos, i, j, period)) >= md.carrier_sense_w
                   for j in senders):  # fmt: skip
                waiting.append(i)  # an earlier transmitter of this slot is heard: defer
            else:
                senders.append(i)
                sched[i] = s
    return sched


def distance(pos, i, j, period=0.0):
    d = np.asarray(pos[i], float) - np.asarray(pos[j], float)
    if period > 0:
        d[:2] -= period * np.floor(d[:2] / period + 0.5)
    return float(np.sqrt(np.sum(d * d)))


def heard_reference(model, pos, sched, q, i, j):
    """Plain-Python SINR reception: j's message reaches i at refresh q (no weather loss)."""
    m, period = model.links, model.core.period
    r = distance(pos, i, j, period)
    if r > model.core.comm_range:
        return False
    s = sched[j]
    if s == SILENT or (m.medium.mac != ALOHA and sched[i] == s):
        return False
    slot = sum(mean_power(m, distance(pos, i, k, period)) for k in range(len(pos))
               if k != i and sched[k] == s
               and distance(pos, i, k, period) <= m.interference_range)  # fmt: skip
    own = mean_power(m, r)
    rest = m.noise_w + (slot - own)
    return own * fading_gain(m, q, i, j) >= m.threshold * rest


class Radio:
    """N drones at fixed positions (m); the link layer's kernels, one refresh at a time.

    ``m``: the link parameters (``comms.Links``), ``core``: ``step.Core``.
    """

    def __init__(self, positions, overrides=(), capacity=None):
        positions = np.asarray(positions, float)
        n = len(positions)
        self.sc = load_scenario("default", [f"swarm.count={n}", 'arena.shape="none"',
                                            "swarm.extent=1", "swarm.min_separation=0",
                                            *overrides])  # fmt: skip
        self.model = build_model(self.sc)
        self.m, self.core = self.model.links, self.model.core
        self.st = initial_state(self.sc, self.model)
        self.st.pos[:] = positions
        self.link_state = new_link_state(self.m, n, capacity)

    def schedule(self, q):
        schedule_frame(self.core, self.m, self.link_state, self.st, q)
        return self.link_state.schedule.copy()

    def receive(self, q, i):
        """Receiver i at refresh q: (counts, senders heard now, view positions, view velocities).

        counts: (in range, heard, view size, summed age in steps, capacity needed).
        """
        m, core, st = self.m, self.core, self.st
        n, dim = st.pos.shape
        grid = build_grid(st.pos, st.active, core.search_range, 4 * n + 64, core.period)
        cand = np.empty(n, np.int64)
        c = candidates(st.pos[i], i, grid, cand)
        work = scratch(m, n)
        ring = st.hist_pos.shape[0]
        nb_pos, nb_vel, nb_age = np.empty((n, dim)), np.empty((n, dim)), np.empty(n)
        got = receive(core, m, self.link_state, st, st.hist_pos[q % ring], st.hist_vel[q % ring],
                      i, cand, c, q, st.pos[i].copy(), nb_pos, nb_vel, nb_age, work)  # fmt: skip
        # each entry's age (s), as the kernel gets it, sums to the counted age (steps)
        assert nb_age[: got[2]].sum() == pytest.approx(got[3] * core.dt, abs=1e-9)
        return got, set(work[4][: got[1]].tolist()), nb_pos[: got[2]], nb_vel[: got[2]]


def scatter(n, side, seed):
    return np.random.default_rng(seed).uniform(-side / 2, side / 2, (n, 2))


# --- slots against closed forms ----------------------------------------------------------------


def test_tdma_with_a_slot_per_drone_gives_sinr_equal_to_snr_exactly():
    """Slots >= N: nobody shares a slot, so a link works iff Pbar |h|^2 >= theta N0."""
    radio = Radio(scatter(8, 300, 1), [*SINR, 'comms.mac="tdma"', "comms.slots=8",
                                       "comms.range=400"])  # fmt: skip
    m, pos = radio.m, radio.st.pos
    heard_any = lost_any = 0
    for q in range(40):
        assert sorted(radio.schedule(q)) == list(range(8))
        for i in range(8):
            _, heard, _, _ = radio.receive(q, i)
            snr_ok = {j for j in range(8) if j != i and distance(pos, i, j) <= 400 and
                      mean_power(m, distance(pos, i, j)) * fading_gain(m, q, i, j)
                      >= m.threshold * m.noise_w}  # fmt: skip
            assert heard == snr_ok
            heard_any += len(heard)
            lost_any += 7 - len(heard)
    assert heard_any > 0 and lost_any > 0  # both outcomes occur (Rayleigh fading)


def test_tdma_counts_interference_from_the_senders_slot_only_and_is_half_duplex():
    """4 drones, 2 slots: 0 and 2 share slot 0, 1 and 3 slot 1. Receiver 0 never hears 2
    (it sends in that slot itself); 1 is heard iff P01 |h|^2 >= theta (N0 + P03), with no
    term from drone 2."""
    pos = [[0.0, 0.0], [120.0, 0.0], [0.0, 30.0], [-450.0, 40.0]]
    radio = Radio(pos, [*SINR, 'comms.mac="tdma"', "comms.slots=2", "comms.range=500"])
    m = radio.m
    p = [mean_power(m, distance(pos, 0, j)) for j in range(4)]
    heard_1 = jammed = 0
    for q in range(300):
        assert list(radio.schedule(q)) == [0, 1, 0, 1]
        _, heard, _, _ = radio.receive(q, 0)
        assert 2 not in heard
        gain = {j: p[j] * fading_gain(m, q, 0, j) for j in (1, 3)}
        want = {j for j, other in ((1, 3), (3, 1))
                if gain[j] >= m.threshold * (m.noise_w + p[other])}  # fmt: skip
        assert heard == want
        heard_1 += 1 in heard
        jammed += 1 not in heard and gain[1] >= m.threshold * m.noise_w  # lost to drone 3
    assert heard_1 > 30 and jammed > 30  # the co-slot interferer does decide links


def test_with_one_slot_a_half_duplex_drone_hears_nobody():
    radio = Radio(scatter(5, 100, 2), [*SINR, 'comms.mac="tdma"', "comms.slots=1"])
    for q in range(5):
        assert (radio.schedule(q) == 0).all()
        for i in range(5):
            got, heard, _, _ = radio.receive(q, i)
            assert got[0] == 4 and heard == set()


def _success_rate(radio, refreshes):
    ok = 0
    for q in range(refreshes):
        radio.schedule(q)
        ok += 1 in radio.receive(q, 0)[1]
    return ok / refreshes


def test_aloha_isolated_pair_succeeds_with_p_tx_times_the_rayleigh_probability():
    """P = p_tx P(|h|^2 >= theta N0 / Pbar) = p_tx exp(-theta N0 / Pbar(r))."""
    r = 200.0
    radio = Radio([[0.0, 0.0], [r, 0.0]], [*SINR, 'comms.mac="aloha"', "comms.tx_probability=0.3",
                                           "comms.range=1000"])  # fmt: skip
    m = radio.m
    want = 0.3 * math.exp(-m.threshold * m.noise_w / mean_power(m, r))
    n = 20000
    got = _success_rate(radio, n)
    assert got == pytest.approx(want, abs=4 * math.sqrt(want * (1 - want) / n))
    assert 0.1 < want < 0.29  # the fading matters here


def test_aloha_pair_with_interferers_matches_the_closed_form():
    """Sum over which of the two interferers send: P = p sum_T p^|T| (1-p)^(2-|T|)
    exp(-theta (N0 + sum_T Pbar_k) / Pbar_1); the receiver's own sending does not matter."""
    pos = [[0.0, 0.0], [150.0, 0.0], [0.0, 700.0], [-900.0, 0.0]]
    p_tx = 0.5
    radio = Radio(pos, [*SINR, 'comms.mac="aloha"', f"comms.tx_probability={p_tx}",
                        "comms.range=1000"])  # fmt: skip
    m = radio.m
    pw = [mean_power(m, distance(pos, 0, j)) for j in range(4)]
    want = 0.0
    for t2 in (0, 1):
        for t3 in (0, 1):
            weight = p_tx ** (t2 + t3) * (1 - p_tx) ** (2 - t2 - t3)
            want += weight * math.exp(-m.threshold * (m.noise_w + t2 * pw[2] + t3 * pw[3]) / pw[1])
    want *= p_tx
    alone = p_tx * math.exp(-m.threshold * m.noise_w / pw[1])
    n = 20000
    got = _success_rate(radio, n)
    assert got == pytest.approx(want, abs=4 * math.sqrt(want * (1 - want) / n))
    assert alone - want > 8 * math.sqrt(want * (1 - want) / n)  # the interferers do count


# --- carrier sense ---------------------------------------------------------------------------


@pytest.mark.parametrize(("gap", "senses"), [(50.0, True), (1000.0, False)])
def test_csma_drone_defers_when_it_hears_an_earlier_transmitter(gap, senses):
    """Two drones that draw the same start slot: the later backoff defers to the next slot
    if it hears the earlier one above carrier_sense (50 m), not if it cannot (1 km)."""
    slots = 4
    radio = Radio([[0.0, 0.0], [gap, 0.0]], [*SINR, 'comms.mac="csma"', f"comms.slots={slots}"])
    m = radio.m
    assert (mean_power(m, gap) >= m.medium.carrier_sense_w) == senses
    key, same = m.medium.mac_key, 0
    for q in range(400):
        start = [min(int(hash_uniform(key, q, i, 0) * slots), slots - 1) for i in (0, 1)]
        backoff = [hash_uniform(key, q, i, 1) for i in (0, 1)]
        want = list(start)
        if start[0] == start[1] and senses:
            later = int(backoff[1] < backoff[0]) ^ 1
            want[later] = start[later] + 1 if start[later] + 1 < slots else SILENT
            same += 1
        assert list(radio.schedule(q)) == want
    assert same > 20 or not senses


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 25), side=st.floats(50.0, 1500.0), slots=st.integers(1, 6),
       seed=st.integers(0, 10**6), p_tx=st.sampled_from([1.0, 0.6]))  # fmt: skip
def test_csma_schedule_matches_the_python_reference(n, side, slots, seed, p_tx):
    radio = Radio(scatter(n, side, seed), [*SINR, 'comms.mac="csma"', f"comms.slots={slots}",
                                           f"comms.tx_probability={p_tx}"])  # fmt: skip
    radio.st.active[seed % n] = seed % 3 != 0  # now and then an inactive drone
    for q in (0, 7, seed % 1000):
        want = schedule_reference(radio.model, radio.st.pos, radio.st.active, q)
        np.testing.assert_array_equal(radio.schedule(q), want)


@settings(max_examples=15, deadline=None)
@given(n=st.integers(2, 12), side=st.floats(50.0, 800.0), seed=st.integers(0, 10**6),
       mac=st.sampled_from(["tdma", "csma", "aloha"]))  # fmt: skip
def test_sinr_receptions_match_the_python_reference(n, side, seed, mac):
    radio = Radio(scatter(n, side, seed), [*SINR, f'comms.mac="{mac}"', "comms.slots=3",
                                           "comms.tx_probability=0.7",
                                           "comms.range=300"])  # fmt: skip
    model, pos = radio.model, radio.st.pos
    for q in (seed % 50, 3):
        sched = radio.schedule(q)
        for i in range(n):
            _, heard, _, _ = radio.receive(q, i)
            want = {j for j in range(n) if j != i and heard_reference(model, pos, sched, q, i, j)}
            assert heard == want


# --- the neighbour table ---------------------------------------------------------------------


def _table_radio(extra=()):
    """Receiver 0 and sender 1 over lossy links that never drop (loss_probability 0):
    delay 1 s, t_s 0.2 s, max_age 0.6 s (messages held up to 3 refreshes)."""
    radio = Radio([[0.0, 0.0], [50.0, 0.0]], ['comms.link="lossy"', "comms.loss_probability=0",
                                              "comms.max_age=0.6", *extra])  # fmt: skip
    ring = radio.st.hist_pos.shape[0]
    assert ring == 5 + 1 + 3  # t_del / t_s + 1, plus the 3 held refreshes
    for slot in range(ring):  # tell the broadcasts of each refresh apart
        radio.st.hist_pos[slot, 1] = [50.0 + slot, 10.0 * slot]
        radio.st.hist_vel[slot, 1] = [slot, -slot]
    return radio


def test_a_held_message_ages_by_t_s_per_lost_refresh_and_leaves_after_max_age():
    radio = _table_radio()
    core, st = radio.core, radio.st
    ring = st.hist_pos.shape[0]
    for q in range(3):
        got, heard, nb_pos, nb_vel = radio.receive(q, 0)
        assert heard == {1} and got[2] == 1 and got[3] == core.delay_steps  # fresh: age t_del
        np.testing.assert_allclose(nb_pos[0], st.hist_pos[q % ring, 1], atol=1e-12)
    st.pos[1] = [500.0, 0.0]  # out of range: no more messages
    for lost in (1, 2, 3):
        got, heard, nb_pos, nb_vel = radio.receive(2 + lost, 0)
        assert heard == set() and got[2] == 1
        age_s = got[3] * core.dt
        assert age_s == pytest.approx(1.0 + lost * 0.2)  # t_del + m t_s
        np.testing.assert_allclose(nb_pos[0], st.hist_pos[2 % ring, 1], atol=1e-12)
        np.testing.assert_array_equal(nb_vel[0], st.hist_vel[2 % ring, 1])
    got, heard, _, _ = radio.receive(6, 0)  # 0.8 s since heard > max_age
    assert got[2] == 0 and radio.link_state.held_count[0] == 0


def test_a_sender_heard_again_is_fresh_and_an_inactive_one_leaves_at_once():
    radio = _table_radio()
    st = radio.st
    radio.receive(0, 0)
    st.pos[1] = [500.0, 0.0]
    assert radio.receive(1, 0)[0][3] == radio.core.delay_steps + radio.core.refresh_steps
    st.pos[1] = [50.0, 0.0]
    assert radio.receive(2, 0)[0][3] == radio.core.delay_steps
    st.pos[1] = [500.0, 0.0]
    st.active[1] = False  # landed or crashed: no longer anyone's neighbour
    got, _, _, _ = radio.receive(3, 0)
    assert got[2] == 0


def test_held_neighbours_in_a_periodic_box_are_placed_at_their_nearest_image():
    radio = Radio([[-95.0, 0.0], [95.0, 0.0]], ['comms.link="lossy"', "comms.loss_probability=0",
                                                'arena.shape="periodic"', "arena.size=200",
                                                "comms.range=20", "comms.max_age=0.6"])  # fmt: skip
    st = radio.st
    ring = st.hist_pos.shape[0]
    st.hist_pos[:, 1] = [97.0, 0.0]  # 8 m from the receiver across the seam
    assert radio.receive(0, 0)[0][2] == 1
    st.pos[1] = [60.0, 0.0]  # now 45 m away through the seam: out of range
    got, _, nb_pos, _ = radio.receive(1, 0)
    assert got[2] == 1 and ring > 1
    np.testing.assert_allclose(nb_pos[0], [-103.0, 0.0], atol=1e-12)


def test_a_full_table_reports_what_it_needs_and_keeps_its_row():
    pos = [[0.0, 0.0], [20.0, 0.0], [0.0, 20.0], [-20.0, 0.0]]
    radio = Radio(pos, ['comms.link="lossy"', "comms.loss_probability=0"], capacity=2)
    assert radio.link_state.held_id.shape == (4, 2)
    got, heard, _, _ = radio.receive(0, 0)
    assert heard == {1, 2, 3} and got[4] == 3 and radio.link_state.held_count[0] == 0
    radio.link_state = comms.with_capacity(radio.link_state, got[4])
    got, _, _, _ = radio.receive(0, 0)
    assert got[4] == 0 and got[2] == 3 and radio.link_state.held_count[0] == 3


# --- whole runs ------------------------------------------------------------------------------

LOSSY_RUN = ["swarm.count=40", "run.duration=8", "comms.slots=12"]


LINKS = [['comms.link="lossy"'], [*SINR, 'comms.mac="csma"'], [*SINR, 'comms.mac="tdma"'],
         ["weather.link_loss=0.3"]]  # fmt: skip


@pytest.mark.parametrize("link", LINKS)
def test_table_growth_does_not_change_the_numbers(monkeypatch, link):
    """A table that starts with one entry per receiver grows (and redoes refreshes) and
    gives the same run, bit for bit, as one that never has to grow."""
    sc = load_scenario("default", [*LOSSY_RUN, *link])
    monkeypatch.setattr(comms.table, "INITIAL_CAPACITY", 1)
    small = simulate(sc, metrics=False)
    monkeypatch.setattr(comms.table, "INITIAL_CAPACITY", 1000)
    large = simulate(sc, metrics=False)
    np.testing.assert_array_equal(small.pos.values, large.pos.values)
    np.testing.assert_array_equal(small.link_age.values[1:], large.link_age.values[1:])
    assert (small.link_age.values[1:] > sc.comms.delay).all()  # held messages were used
    assert (small.neighbors_used.values[1:] > small.neighbors_heard.values[1:]).all()


@pytest.mark.parametrize("mac", ["tdma", "csma", "aloha"])
def test_thread_count_does_not_change_the_numbers_with_the_mac_and_the_table(monkeypatch, mac):
    sc = load_scenario("default", [*LOSSY_RUN, *SINR, f'comms.mac="{mac}"'])
    monkeypatch.setattr(loop, "PARALLEL_MIN_AGENTS", 10)
    monkeypatch.setattr(comms.table, "INITIAL_CAPACITY", 2)  # growth on threads, too
    a = simulate(sc, metrics=False, threads=1)
    b = simulate(sc, metrics=False, threads=3)
    for name in ("pos", "vel", "neighbors_heard", "link_age", "neighbors_used"):
        np.testing.assert_array_equal(a[name].values[1:], b[name].values[1:])


def test_disk_links_report_the_delay_as_the_age_and_max_age_zero_means_no_table():
    disk = simulate("tiny", ["run.duration=4"])
    assert (disk.link_age.values[1:] == 1.0).all()
    assert summary(disk)["link_age_mean_s"] == 1.0
    fresh = simulate("tiny", ['comms.link="lossy"', "comms.max_age=0", "run.duration=4"])
    assert (fresh.link_age.values[1:] == 1.0).all()
    np.testing.assert_array_equal(fresh.neighbors_used.values, fresh.neighbors_heard.values)
    held = simulate("tiny", ['comms.link="lossy"', "run.duration=4"])
    assert (held.link_age.values[1:] > 1.0).all()


@pytest.mark.parametrize(
    ("override", "field"),
    [('comms.mac="fdma"', "comms.mac"), ("comms.slots=0", "comms.slots"),
     ("comms.slots=2.5", "comms.slots"), ("comms.max_age=-1", "comms.max_age"),
     ('comms.carrier_sense="-82"', "comms.carrier_sense"),
     ("comms.tx_probability=1.5", "comms.tx_probability")],
)  # fmt: skip
def test_bad_mac_input_is_a_config_error(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_scenario("default", [*SINR, override])


@pytest.mark.slow
def test_the_default_mac_keeps_a_100_drone_flock_connected_and_collision_free():
    """The default preset (100 drones) with sinr links and the default MAC (tdma, 400 slots):
    one cluster and no collision over 300 s; the same flock under aloha loses almost every
    link and collides (docs/model.md section 14 has the numbers)."""
    out = summary(simulate("default", [*SINR, "run.duration=300"]))
    assert out["n_clusters"] == 1.0 and out["min_cluster_size"] == 100
    assert out["collision_events_total"] == 0
    assert out["link_success"] > 0.9
    assert 1.0 < out["link_age_mean_s"] < 1.1
    deaf = summary(simulate("default", [*SINR, 'comms.mac="aloha"', "run.duration=300"]))
    assert deaf["link_success"] < 0.05 and deaf["collision_events_total"] > 0


@settings(max_examples=12, deadline=None)
@given(n=st.integers(2, 60), side=st.floats(50.0, 3000.0), seed=st.integers(0, 10**6),
       mac=st.sampled_from(["tdma", "csma", "aloha"]), dims=st.sampled_from([2, 3]),
       cutoff=st.sampled_from([0.1, 1.0]))  # fmt: skip
def test_indexed_receptions_equal_the_full_scan_bit_for_bit(n, side, seed, mac, dims, cutoff):
    """``receive_indexed`` (per-slot transmitter lists, issue 13) gives what ``receive`` gives:
    the same counts, the same senders in the same order and the same views, refresh after
    refresh with the neighbour table."""
    pos = np.random.default_rng(seed).uniform(-side / 2, side / 2, (n, dims))
    extra = [*SINR, f'comms.mac="{mac}"', "comms.slots=4", "comms.tx_probability=0.8",
             'comms.fading="rayleigh"', "comms.max_age=0.6", "comms.range=400",
             f"comms.interference_cutoff={cutoff}", f"run.dims={dims}"]  # fmt: skip
    full, fast = Radio(pos, extra, capacity=n), Radio(pos, extra, capacity=n)
    core, m = full.core, full.m
    ring = full.st.hist_pos.shape[0]
    out = [[np.empty((n, dims)), np.empty((n, dims)), np.empty(n)] for _ in range(2)]
    for q in (seed % 7, seed % 7 + 1, seed % 7 + 3):
        full.schedule(q)
        fast.schedule(q)
        grid = build_grid(pos, full.st.active, core.search_range, 4 * n + 64, 0.0)
        index = comms.sinr_index(core, m, fast.link_state, fast.st, grid, True)
        work_full, work_fast = scratch(m, n), scratch(m, n)
        cand = np.empty(n, np.int64)
        for i in range(n):
            sent = full.st.hist_pos[q % ring], full.st.hist_vel[q % ring]
            c = candidates(pos[i], i, grid, cand)
            got = receive(core, m, full.link_state, full.st, *sent, i, cand, c, q, pos[i].copy(),
                          *out[0], work_full)  # fmt: skip
            again = comms.receive_indexed(core, m, fast.link_state, fast.st, *sent, i, grid,
                                          index, cand, q, pos[i].copy(), *out[1],
                                          work_fast)  # fmt: skip
            assert got == again
            assert np.array_equal(work_full[4][: got[1]], work_fast[4][: got[1]])
            for a, b in zip(out[0], out[1], strict=True):
                assert np.array_equal(a[: got[2]], b[: got[2]])


@pytest.mark.parametrize("mac", [['comms.mac="tdma"', "comms.slots=3"],
                                 ['comms.mac="csma"', "comms.slots=3", 'comms.fading="rayleigh"'],
                                 ['comms.mac="aloha"', "comms.tx_probability=0.7",
                                  'comms.fading="rician"']])  # fmt: skip
def test_the_medium_and_the_receivers_end_on_non_finite_positions(mac):
    """The time loop stops before a refresh with a non-finite state, but the link layer must
    not depend on it: fed NaN and inf positions directly, scheduling and every reception end,
    and the finite drones' counts stay whole numbers within their bounds."""
    pos = scatter(10, 300, 2)
    pos[3] = np.nan
    pos[6, 0] = np.inf
    pos[8, 1] = -np.inf
    radio = Radio(pos, [*SINR, *mac, "comms.range=400"])
    radio.st.hist_pos[:] = radio.st.pos
    for q in range(3):
        radio.schedule(q)
        for i in range(10):
            counts, heard, _, _ = radio.receive(q, i)
            in_range, n_heard = counts[0], counts[1]
            assert 0 <= n_heard <= in_range <= 9 and len(heard) == n_heard
