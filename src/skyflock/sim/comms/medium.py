"""Medium access (``comms.mac``, sinr only; disk and lossy links have no interference).

Every refresh period t_s is one frame. ``tdma``: S = ``comms.slots`` slots, drone i owns slot
i mod S; ``csma``: each drone draws a start slot and a backoff and sends in the first slot
from its start in which it senses no carrier of at least ``comms.carrier_sense``, else
skips the frame; ``aloha``: one shared slot. Under every MAC a drone takes part in a frame
with probability ``tx_probability``. With tdma and csma a drone cannot receive in the slot
it sends in (half-duplex); aloha keeps the older full-duplex reading. Every draw is
counter-based on (stream key, refresh index, drone, ...), independent of threads.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.config.units import to_watts
from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import build_grid, candidates, wrap_delta
from skyflock.geometry.rngkernel import hash_uniform
from skyflock.sim.comms.budget import link_budget, lossy_links, mean_power

MACS = {"tdma": 0, "csma": 1, "aloha": 2}
TDMA, CSMA, ALOHA = MACS["tdma"], MACS["csma"], MACS["aloha"]
SILENT = -1  # schedule entry of a drone that does not transmit in this frame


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


@kernel(inline="always")
def transmits(p, refresh, sender):
    """The sender takes part in this frame (probability ``tx_probability``)."""
    return p.tx_probability >= 1.0 or hash_uniform(p.tx_key, refresh, sender, 0) < p.tx_probability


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
