"""Link models, medium access and the neighbour table (DESIGN section 2, steps 2 and 3).

Whether receiver i hears sender j at one refresh. The link is tested on the current true
distance r <= comms.range, then:

- ``disk``: always kept;
- ``lossy``: kept unless a uniform draw falls below p*(r/r_loss)^2 (capped at 1);
- ``sinr``: kept iff j transmits in this frame (the medium access below), i listens in j's
  slot, and SINR_ij = Pbar_j(r) |h_ij|^2 / (N0 + I_i(s_j) - Pbar_j) >= threshold, with the
  mean received power Pbar(r) = P_t (c / (4 pi f))^2 max(r, 1 m)^(-n) (n = 2 in free
  space), |h|^2 the fading gain (1, Rayleigh: exponential, or Rician with factor K) and
  I_i(s) the sum of the mean powers at i of every drone transmitting in slot s within the
  interference radius, where Pbar falls to ``interference_cutoff`` times the noise floor.

Medium access (``comms.mac``, sinr only; disk and lossy links have no interference): every
refresh period t_s is one frame. ``tdma``: S = ``comms.slots`` slots, drone i owns slot
i mod S; ``csma``: each drone draws a start slot and a backoff and sends in the first slot
from its start in which it senses no carrier of at least ``comms.carrier_sense``, else
skips the frame; ``aloha``: one shared slot. Under every MAC a drone takes part in a frame
with probability ``tx_probability``. With tdma and csma a drone cannot receive in the slot
it sends in (half-duplex); aloha keeps the older full-duplex reading.

Neighbour table (every lossy link model, ``comms.max_age`` >= t_s): a receiver keeps the
last message heard from each sender and uses it, t_del + (refreshes since heard) t_s old,
until it was heard more than max_age ago; entries of inactive drones are dropped at once.
The messages themselves stay in the delay ring (``state.history_slots``), so an entry is
only (sender, refresh heard). Capacity per receiver is fixed, and a refresh that would
overflow it reports the capacity it needs; the caller grows the table and redoes the
refresh (see ``run``), never truncating.

Every draw is counter-based on (stream key, refresh index, receiver or sender, ...): one
per link (or per drone) per refresh, independent of threads. ``weather.link_loss`` drops
any link with a further fixed probability (stream "weather_links").
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.config.units import to_ratio, to_watts
from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import (
    build_grid,
    candidates,
    cell_coord,
    scan_range,
    wrap_delta,
)
from skyflock.geometry.rngkernel import hash_uniform

LINKS = {"disk": 0, "lossy": 1, "sinr": 2}
DISK, LOSSY, SINR = LINKS["disk"], LINKS["lossy"], LINKS["sinr"]
FADINGS = {"none": 0, "rayleigh": 1, "rician": 2}
RAYLEIGH, RICIAN = FADINGS["rayleigh"], FADINGS["rician"]
MACS = {"tdma": 0, "csma": 1, "aloha": 2}
TDMA, CSMA, ALOHA = MACS["tdma"], MACS["csma"], MACS["aloha"]
LIGHT_SPEED = 299_792_458.0  # m/s
INITIAL_CAPACITY = 32  # table entries per receiver before the first growth
SILENT = -1  # schedule entry of a drone that does not transmit in this frame


def link_budget(sc: Scenario) -> dict[str, float]:
    """The SINR model's numbers in SI units, and the radii they imply.

    ``budget_range``: the largest distance (m) at which an isolated pair without fading
    links up (SNR = threshold); ``interference_range``: where the mean received power
    falls to ``interference_cutoff`` times the noise floor; ``carrier_sense_range``: where
    it falls to the carrier-sense threshold.
    """
    c = sc.comms
    tx, noise, threshold = to_watts(c.tx_power), to_watts(c.noise_floor), to_ratio(c.sinr_threshold)
    gain = (LIGHT_SPEED / (4 * math.pi * c.frequency)) ** 2  # free-space gain at 1 m
    n = 2.0 if c.path_loss == "free_space" else c.path_loss_exponent

    def reach(watts: float) -> float:
        return max(1.0, (tx * gain / watts) ** (1.0 / n))

    return {"tx_w": tx, "noise_w": noise, "threshold": threshold, "gain_1m": gain,
            "exponent": n, "budget_range": reach(threshold * noise),
            "interference_range": reach(c.interference_cutoff * noise),
            "carrier_sense_range": reach(to_watts(c.carrier_sense))}  # fmt: skip


class Medium(NamedTuple):
    """Parameters of the medium access and of the neighbour table (SI units)."""

    mac: int  # MACS code
    slots: int  # slots per frame (1 for aloha)
    carrier_sense_w: float  # W, csma: a slot is busy at this mean received power
    carrier_sense_range: float  # m, where the mean received power falls to it
    mac_key: int  # stream key of the csma draws
    hold: int  # refreshes a message is used after it was heard: floor(max_age / t_s)


def medium_params(sc: Scenario) -> Medium:
    """The :class:`Medium` of a scenario."""
    c = sc.comms
    hold = math.floor(c.max_age / sc.sensing.refresh_period + 1e-9)
    return Medium(
        mac=MACS[c.mac],
        slots=1 if c.mac == "aloha" else c.slots,
        carrier_sense_w=to_watts(c.carrier_sense),
        carrier_sense_range=link_budget(sc)["carrier_sense_range"],
        mac_key=rng.stream_key(sc.run.seed, "mac"),
        hold=hold if lossy_links(sc) else 0,
    )


def lossy_links(sc: Scenario) -> bool:
    """True when links can fail (lossy or sinr, or weather loss): the link stages run."""
    return sc.comms.link != "disk" or sc.weather.link_loss > 0.0


class Links(NamedTuple):
    """Parameters of the link layer (lossy or sinr links, or weather loss), SI units.

    The range, delay and refresh timing that every link model shares are in ``step.Core``.
    """

    link: int  # LINKS code
    loss_p: float  # lossy: drop probability at r = loss_range
    loss_range: float  # m
    link_key: int  # stream key of the lossy draws
    tx_w: float  # W, sinr transmit power
    noise_w: float  # W, noise floor
    threshold: float  # linear SINR threshold
    gain_1m: float  # free-space power gain at 1 m
    exponent: float  # path-loss exponent
    interference_range: float  # m, r_I
    fading: int  # FADINGS code
    rician_k: float  # Rician factor K
    tx_probability: float  # a drone takes part in a frame with this probability
    tx_key: int  # stream key of those draws
    fade_key: int  # stream keys of the fading draws
    fade_key2: int
    extra_loss: float  # weather: extra drop probability per link and refresh
    extra_key: int  # stream key of those draws
    medium: Medium  # medium access and neighbour table


def params(sc: Scenario) -> Links | None:
    """The :class:`Links` of a scenario; None (the link stages are left out: every link
    within range works) for disk links without weather loss."""
    if not lossy_links(sc):
        return None
    c, budget = sc.comms, link_budget(sc)
    return Links(
        link=LINKS[c.link],
        loss_p=c.loss_probability,
        loss_range=c.loss_range,
        link_key=rng.stream_key(sc.run.seed, "links"),
        tx_w=budget["tx_w"],
        noise_w=budget["noise_w"],
        threshold=budget["threshold"],
        gain_1m=budget["gain_1m"],
        exponent=budget["exponent"],
        interference_range=budget["interference_range"],
        fading=FADINGS[c.fading],
        rician_k=c.rician_k,
        tx_probability=c.tx_probability,
        tx_key=rng.stream_key(sc.run.seed, "transmit"),
        fade_key=rng.stream_key(sc.run.seed, "fading"),
        fade_key2=rng.stream_key(sc.run.seed, "fading2"),
        extra_loss=sc.weather.link_loss,
        extra_key=rng.stream_key(sc.run.seed, "weather_links"),
        medium=medium_params(sc),
    )


class LinkState(NamedTuple):
    """The link layer's state in a run with lossy links. N agents, K table entries each.

    The table row of receiver i holds ``held_count[i]`` entries (sender, refresh at which
    it was last heard), in the order they were first heard.
    """

    schedule: np.ndarray  # (N,) int64, the slot each drone transmits in this frame, or SILENT
    held_id: np.ndarray  # (N, K) int32, senders in each receiver's table
    held_at: np.ndarray  # (N, K) int32, refresh index at which each was last heard
    held_count: np.ndarray  # (N,) int32, entries in use per receiver
    report: np.ndarray  # (3,) int64: capacity needed (0: it fits), chunk step, GPS draws used


def new_link_state(links: Links | None, n: int, capacity: int | None = None) -> LinkState | None:
    """An empty link state for N agents (K = 0 without a neighbour table); None without
    link stages (``links`` None)."""
    if links is None:
        return None
    k = 0 if links.medium.hold == 0 else min(max(n - 1, 1), capacity or INITIAL_CAPACITY)
    return LinkState(
        schedule=np.full(n, SILENT, np.int64),
        held_id=np.zeros((n, k), np.int32),
        held_at=np.zeros((n, k), np.int32),
        held_count=np.zeros(n, np.int32),
        report=np.zeros(3, np.int64),
    )


def with_capacity(link_state: LinkState, need: int) -> LinkState:
    """The same table with room for at least ``need`` entries per receiver (doubling)."""
    n, k = link_state.held_id.shape
    k_new = min(max(n - 1, 1), max(need, 2 * k))
    held_id = np.zeros((n, k_new), np.int32)
    held_at = np.zeros((n, k_new), np.int32)
    held_id[:, :k] = link_state.held_id
    held_at[:, :k] = link_state.held_at
    link_state.report[0] = 0
    return link_state._replace(held_id=held_id, held_at=held_at)


@kernel(inline="always")
def mean_power(p, r):
    """Mean received power (W) at distance r (m). ``p``: :class:`Links`."""
    return p.tx_w * p.gain_1m * max(r, 1.0) ** (-p.exponent)


@kernel(inline="always")
def transmits(p, refresh, sender):
    """The sender takes part in this frame (probability ``tx_probability``)."""
    return p.tx_probability >= 1.0 or hash_uniform(p.tx_key, refresh, sender, 0) < p.tx_probability


@kernel(inline="always")
def fading_gain(p, refresh, receiver, sender):
    """|h|^2 of one link at one refresh: 1, exponential (Rayleigh) or Rician."""
    if p.fading == RAYLEIGH:
        return -np.log(1.0 - hash_uniform(p.fade_key, refresh, receiver, sender))
    if p.fading == RICIAN:
        u1 = 1.0 - hash_uniform(p.fade_key, refresh, receiver, sender)
        u2 = hash_uniform(p.fade_key2, refresh, receiver, sender)
        radius = np.sqrt(-2.0 * np.log(u1))  # Box-Muller: two standard normals
        x, y = radius * np.cos(2 * np.pi * u2), radius * np.sin(2 * np.pi * u2)
        los = np.sqrt(p.rician_k / (p.rician_k + 1.0))
        spread = np.sqrt(0.5 / (p.rician_k + 1.0))
        return (los + spread * x) ** 2 + (spread * y) ** 2
    return 1.0


@kernel(inline="always")
def link_ok(p, r, refresh, receiver, sender, slot_power):
    """True when a message from ``sender`` reaches ``receiver`` (r: true distance, m).

    The caller has already found r <= comm_range and, for ``sinr``, that the sender
    transmits in a slot the receiver listens to; this adds the link model's losses and
    the weather's extra loss (an independent draw with its own key).
    ``slot_power``: I_receiver(slot of the sender) in W, the summed mean powers of the
    slot's transmitters within r_I, the sender included (``sinr`` only). Its own power is
    taken out before the noise is added, so a sender alone in its slot meets N0 exactly.
    """
    if p.extra_loss > 0.0 and hash_uniform(p.extra_key, refresh, receiver, sender) < p.extra_loss:
        return False
    if p.link == LOSSY and p.loss_p > 0.0:  # (loss_p = 0, r/r_loss = inf: 0*inf = nan)
        drop = min(p.loss_p * (r / p.loss_range) ** 2, 1.0)
        return hash_uniform(p.link_key, refresh, receiver, sender) >= drop
    if p.link == SINR:
        own = mean_power(p, r)
        rest = p.noise_w + (slot_power - own if r <= p.interference_range else slot_power)
        return own * fading_gain(p, refresh, receiver, sender) >= p.threshold * rest
    return True


@kernel
def schedule_frame(core, links, link_state, st, refresh):
    """Stage (sinr, at every refresh): the medium access of one frame,
    ``link_state.schedule[i]`` = the slot drone i sends in, or SILENT.

    A serial pre-pass before the receptions, a pure function of the true positions st.pos
    (N, D) in m, st.active (N,) and the refresh (so independent of threads, and the same when
    a refresh is redone). ``core``: ``step.Core`` (the box); ``links``: :class:`Links`.
    """
    md = links.medium
    pos, schedule = st.pos, link_state.schedule
    for i in range(pos.shape[0]):
        schedule[i] = SILENT
        if st.active[i] and transmits(links, refresh, i):
            schedule[i] = 0 if md.mac == ALOHA else i % md.slots
    if md.mac == CSMA:
        csma_frame(links, pos, refresh, schedule, core.period)


@kernel
def csma_frame(p, pos, refresh, schedule, period):
    """Carrier sense over one frame of S slots (``schedule``: >= 0 for the contenders).

    Each contender i draws a start slot s_i ~ U{0..S-1} and a backoff b_i ~ U[0, 1) (stream
    "mac"). Slot by slot, in backoff order, a contender whose slot is busy (an earlier
    transmitter of this slot reaches it with mean power >= carrier_sense) defers to the next
    slot with the same backoff; else it sends, and every drone it reaches that strongly
    finds the slot busy. Contenders still deferring after the last slot skip the frame.
    """
    md = p.medium
    n, slots, key = pos.shape[0], md.slots, md.mac_key
    contenders = np.empty(n, np.int64)
    order_key = np.empty(n)
    start = np.empty(n, np.int64)
    backoff = np.empty(n)
    count = 0
    for i in range(n):
        if schedule[i] != SILENT:
            start[i] = min(int(hash_uniform(key, refresh, i, 0) * slots), slots - 1)
            backoff[i] = hash_uniform(key, refresh, i, 1)
            contenders[count] = i
            order_key[count] = start[i] + backoff[i]
            count += 1
            schedule[i] = SILENT
    order = contenders[:count][np.argsort(order_key[:count], kind="mergesort")]
    awake = np.zeros(n, np.bool_)
    for t in range(count):
        awake[order[t]] = True
    grid = build_grid(pos, awake, md.carrier_sense_range, 4 * n + 64, period)
    busy = np.full(n, -1, np.int64)  # the last slot in which each drone sensed a carrier
    cand = np.empty(n, np.int64)
    waiting = np.empty(count, np.int64)
    deferred = np.empty(count, np.int64)
    n_wait = 0
    t = 0
    for s in range(slots):
        if n_wait == 0 and t == count:
            break
        a = 0
        n_def = 0
        while a < n_wait or (t < count and start[order[t]] == s):
            late = t < count and start[order[t]] == s
            if a < n_wait and (not late or backoff[waiting[a]] <= backoff[order[t]]):
                i = waiting[a]
                a += 1
            else:
                i = order[t]
                t += 1
            if busy[i] == s:
                deferred[n_def] = i
                n_def += 1
                continue
            schedule[i] = s
            c = candidates(pos[i], i, grid, cand)
            for u in range(c):
                j = cand[u]
                r2 = 0.0
                for ax in range(pos.shape[1]):
                    r2 += wrap_delta(pos[i, ax] - pos[j, ax], ax, period) ** 2
                if mean_power(p, np.sqrt(r2)) >= md.carrier_sense_w:
                    busy[j] = s
        waiting, deferred = deferred, waiting
        n_wait = n_def


@kernel(inline="always")
def slot_interference(p, schedule, i, cand, count, dist2, level, stamp, wanted):
    """Per slot s, I_i(s) = sum of mean powers (W) at i of its transmitters within r_I.

    Only the slots with ``wanted[s] == i`` (an in-range sender that i can hear uses them)
    are summed, in candidate order. dist2[:count]: squared distances (m^2) of the
    candidates. ``level[s]`` is valid for receiver i only where ``stamp[s] == i`` (no O(S)
    reset per receiver).
    """
    reach2 = p.interference_range * p.interference_range
    for t in range(count):
        s = schedule[cand[t]]
        if s == SILENT or wanted[s] != i or dist2[t] > reach2:
            continue
        if stamp[s] != i:
            stamp[s] = i
            level[s] = 0.0
        level[s] += mean_power(p, np.sqrt(dist2[t]))


@kernel(inline="always")
def heard(p, schedule, r, refresh, i, j, level, stamp):
    """The message of in-range sender j reaches receiver i at this refresh (r in m)."""
    if p.link != SINR:
        return link_ok(p, r, refresh, i, j, 0.0)
    s = schedule[j]
    if s == SILENT or (p.medium.mac != ALOHA and schedule[i] == s):  # half-duplex
        return False
    return link_ok(p, r, refresh, i, j, level[s] if stamp[s] == i else 0.0)


@kernel(inline="always")
def hear(p, schedule, ids, dist2, count, range2, refresh, i, level, stamp, fresh):
    """Of the senders ids[:count] at squared distances dist2[:count] (m^2), those within
    comm_range (range2, m^2) that receiver i hears, in order, into fresh; returns (senders
    in range, senders heard)."""
    in_range = 0
    k = 0
    for t in range(count):
        if dist2[t] <= range2:
            in_range += 1
            j = ids[t]
            if heard(p, schedule, np.sqrt(dist2[t]), refresh, i, j, level, stamp):
                fresh[k] = j
                k += 1
    return in_range, k


@kernel(inline="always")
def update_table(link_state, i, fresh, k, refresh, hold, active, mark, new_id, new_at):
    """Receiver i's table after this refresh, into new_id/new_at; returns its length.

    fresh[:k]: the senders heard now. Entries heard more than ``hold`` refreshes ago and
    entries of inactive senders leave; senders heard now get this refresh; new senders are
    appended in the order heard. The row is written only if it fits (the caller grows the
    table otherwise). ``mark`` (N,) int64 is all -1 on entry and on return.
    """
    for t in range(k):
        mark[fresh[t]] = refresh
    n_new = 0
    for e in range(link_state.held_count[i]):
        j = link_state.held_id[i, e]
        q = link_state.held_at[i, e]
        if mark[j] == refresh:
            q = refresh
            mark[j] = -2  # already in the table
        elif not active[j] or refresh - q > hold:
            continue
        new_id[n_new] = j
        new_at[n_new] = q
        n_new += 1
    for t in range(k):
        j = fresh[t]
        if mark[j] == refresh:
            new_id[n_new] = j
            new_at[n_new] = refresh
            n_new += 1
        mark[j] = -1
    if n_new <= link_state.held_id.shape[1]:
        for e in range(n_new):
            link_state.held_id[i, e] = new_id[e]
            link_state.held_at[i, e] = new_at[e]
        link_state.held_count[i] = n_new
    return n_new


@kernel(inline="always")
def scratch(links, n):
    """Work arrays of one block of receivers for :func:`receive` (N agents)."""
    slots = links.medium.slots
    return (np.empty(slots), np.full(slots, -1, np.int64), np.full(slots, -1, np.int64),
            np.empty(n), np.empty(n, np.int64), np.full(n, -1, np.int64), np.empty(n, np.int64),
            np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n))  # fmt: skip


@kernel(inline="always")
def receive(core, links, link_state, st, sent_pos, sent_vel, i, cand, c, refresh, own_pos,
            nb_pos, nb_vel, nb_age, work):  # fmt: skip
    """Receiver i's view at this refresh through lossy links, into nb_pos/nb_vel (and the
    age of each entry's data, in s, into nb_age).

    cand[:c]: the grid candidates around i. Returns (pairs in range, links heard, view
    size, summed age of the view's data in steps, table capacity needed: 0 if it fit).
    Without a table the view is the fresh messages (age t_del); with one, every entry of
    the table (age t_del + refreshes since heard times t_s), read from the delay ring.
    In a periodic box each neighbour is placed at its image nearest the agent.
    """
    level, stamp, wanted, dist2, fresh = work[0], work[1], work[2], work[3], work[4]
    pos, dim, period, schedule = st.pos, st.pos.shape[1], core.period, link_state.schedule
    range2 = core.comm_range * core.comm_range
    sinr = links.link == SINR
    own_slot = schedule[i] if links.medium.mac != ALOHA else SILENT
    for t in range(c):
        j = cand[t]
        r2 = 0.0
        for a in range(dim):
            r2 += wrap_delta(pos[i, a] - pos[j, a], a, period) ** 2
        dist2[t] = r2
        if sinr and r2 <= range2 and schedule[j] != SILENT and schedule[j] != own_slot:
            wanted[schedule[j]] = i
    if sinr:
        slot_interference(links, schedule, i, cand, c, dist2, level, stamp, wanted)
    in_range, k = hear(links, schedule, cand, dist2, c, range2, refresh, i, level, stamp,
                       fresh)  # fmt: skip
    return fill_view(core, links, link_state, st, sent_pos, sent_vel, i, refresh, own_pos,
                     nb_pos, nb_vel, nb_age, work, in_range, k)  # fmt: skip


@kernel(inline="always")
def fill_view(core, links, link_state, st, sent_pos, sent_vel, i, refresh, own_pos, nb_pos,
              nb_vel, nb_age, work, in_range, k):  # fmt: skip
    """The end of :func:`receive`: receiver i's view from the k senders heard now
    (``work[4][:k]``) and its neighbour table; returns receive's 5 counts."""
    fresh, mark, new_id, new_at = work[4], work[5], work[6], work[7]
    dim, period = st.pos.shape[1], core.period
    hold = links.medium.hold
    if hold == 0:
        for t in range(k):
            j = fresh[t]
            for a in range(dim):
                nb_pos[t, a] = own_pos[a] + wrap_delta(sent_pos[j, a] - own_pos[a], a, period)
                nb_vel[t, a] = sent_vel[j, a]
            nb_age[t] = core.delay_steps * core.dt
        return in_range, k, k, k * core.delay_steps, 0
    size = update_table(link_state, i, fresh, k, refresh, hold, st.active, mark, new_id, new_at)
    if size > link_state.held_id.shape[1]:
        return in_range, k, 0, 0, size
    ring = st.hist_pos.shape[0]
    age = 0
    for e in range(size):
        j = new_id[e]
        q = new_at[e]
        slot = q % ring
        for a in range(dim):
            nb_pos[e, a] = own_pos[a] + wrap_delta(st.hist_pos[slot, j, a] - own_pos[a], a,
                                                   period)  # fmt: skip
            nb_vel[e, a] = st.hist_vel[slot, j, a]
        steps = core.delay_steps + (refresh - q) * core.refresh_steps
        nb_age[e] = steps * core.dt
        age += steps
    return in_range, k, size, age, 0


@kernel(inline="always")
def sinr_index(core, links, link_state, st, grid, indexed):
    """What :func:`receive_indexed` reads at one refresh (only when ``indexed``: sinr links
    outside a periodic box; otherwise empty).

    Returns (a cell list of the active drones over comm_range; rank (N,): each drone's
    position in the search grid's ``order``, -1 if inactive; the transmitters of each slot,
    CSR (S + 1,) offsets into (T,) drones sorted by rank, their positions (T, D) in m and
    their search-grid cells (T, 3)). ``grid``: the search grid of this refresh (radius r_I).
    """
    n, dim = st.pos.shape
    lo, size, dims, order = grid[0], grid[1], grid[2], grid[4]
    m = order.shape[0] if indexed else 0
    mask = st.active if indexed else np.zeros(n, np.bool_)
    near = build_grid(st.pos, mask, core.comm_range, 4 * n + 64, 0.0)
    rank = np.full(n, -1, np.int64)
    slots, schedule = links.medium.slots, link_state.schedule
    offsets = np.zeros(slots + 1, np.int64)
    for t in range(m):
        j = order[t]
        rank[j] = t
        if schedule[j] != SILENT:
            offsets[schedule[j] + 1] += 1
    for s in range(slots):
        offsets[s + 1] += offsets[s]
    cursor = offsets[:slots].copy()
    members = np.empty(offsets[slots], np.int64)
    member_pos = np.empty((offsets[slots], dim))
    member_cell = np.zeros((offsets[slots], 3), np.int64)
    for t in range(m):  # in rank order: each slot's list stays sorted by rank
        j = order[t]
        s = schedule[j]
        if s != SILENT:
            q = cursor[s]
            cursor[s] += 1
            members[q] = j
            for a in range(dim):
                member_pos[q, a] = st.pos[j, a]
                member_cell[q, a] = cell_coord(st.pos[j, a], lo, size, dims, a)
    return near, rank, offsets, members, member_pos, member_cell


@kernel(inline="always")
def receive_indexed(core, links, link_state, st, sent_pos, sent_vel, i, grid, index, cand,
                    refresh, own_pos, nb_pos, nb_vel, nb_age, work):  # fmt: skip
    """:func:`receive` for sinr links outside a periodic box, from ``sinr_index``: the
    same numbers, in the same order, without a pass over every drone within r_I.

    The senders within comm_range come from a cell list over that range, sorted back into
    the order in which the search grid (radius r_I) lists them (by rank); each slot that
    receiver i needs sums its transmitters in that same order, from the slot's own list,
    keeping those that the search grid's block around i holds and that lie within r_I.
    So every interference sum adds the same powers in the same order as ``receive``.
    """
    level, stamp, wanted, fresh = work[0], work[1], work[2], work[4]
    near_id, near_d2 = work[8], work[9]
    near, rank, offsets, members, member_pos, member_cell = index
    lo, size, dims, reach = grid[0], grid[1], grid[2], grid[5]
    pos, dim, schedule = st.pos, st.pos.shape[1], link_state.schedule
    range2 = core.comm_range * core.comm_range
    reach2 = links.interference_range * links.interference_range
    own_slot = schedule[i] if links.medium.mac != ALOHA else SILENT
    c = candidates(pos[i], i, near, cand)
    k_in = 0
    for t in range(c):
        j = cand[t]
        r2 = 0.0
        for a in range(dim):
            r2 += (pos[i, a] - pos[j, a]) ** 2
        if r2 <= range2:  # insert, keeping the list sorted by rank
            q = k_in
            while q > 0 and rank[near_id[q - 1]] > rank[j]:
                near_id[q] = near_id[q - 1]
                near_d2[q] = near_d2[q - 1]
                q -= 1
            near_id[q] = j
            near_d2[q] = r2
            k_in += 1
    for t in range(k_in):
        s = schedule[near_id[t]]
        if s != SILENT and s != own_slot:
            wanted[s] = i
    box_lo = np.empty(3, np.int64)
    box_hi = np.zeros(3, np.int64)
    for a in range(dim):
        box_lo[a], box_hi[a] = scan_range(cell_coord(pos[i, a], lo, size, dims, a), reach,
                                          dims[a], False)  # fmt: skip
    if dim == 2:
        box_lo[2] = 0
    for t in range(k_in):
        s = schedule[near_id[t]]
        if s == SILENT or wanted[s] != i or stamp[s] == i:
            continue
        stamp[s] = i
        level[s] = 0.0
        for q in range(offsets[s], offsets[s + 1]):
            j = members[q]
            if j == i:
                continue
            inside = True
            for a in range(3):
                inside = inside and box_lo[a] <= member_cell[q, a] <= box_hi[a]
            if not inside:
                continue
            r2 = 0.0
            for a in range(dim):
                r2 += (pos[i, a] - member_pos[q, a]) ** 2
            if r2 <= reach2:
                level[s] += mean_power(links, np.sqrt(r2))
    in_range, k = hear(links, schedule, near_id, near_d2, k_in, range2, refresh, i, level,
                       stamp, fresh)  # fmt: skip
    return fill_view(core, links, link_state, st, sent_pos, sent_vel, i, refresh, own_pos,
                     nb_pos, nb_vel, nb_age, work, in_range, k)  # fmt: skip
