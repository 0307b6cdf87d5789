"""The neighbour table (every lossy link model, ``comms.max_age`` >= t_s).

A receiver keeps the last message heard from each sender and uses it, t_del + (refreshes
since heard) t_s old, until it was heard more than max_age ago; entries of inactive drones
are dropped at once. The messages themselves stay in the delay ring
(``state.history_slots``), so an entry is only (sender, refresh heard). Capacity per
receiver is fixed, and a refresh that would overflow it reports the capacity it needs; the
caller grows the table and redoes the refresh (``sim.loop``), never truncating.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from skyflock.geometry.jit import kernel
from skyflock.sim.comms.medium import SILENT

if TYPE_CHECKING:
    from skyflock.sim.comms.layer import Links

INITIAL_CAPACITY = 32  # table entries per receiver before the first growth


class LinkState(NamedTuple):
    """The link layer's state in a run with lossy links. N agents, K table entries each.

    The table row of receiver i holds ``held_count[i]`` entries (sender, refresh at which
    it was last heard), in the order they were first heard.
    """

    schedule: np.ndarray  # (N,) int64, the slot each drone transmits in this frame, or SILENT
    held_id: np.ndarray  # (N, K) int32, senders in each receiver's table
    held_at: np.ndarray  # (N, K) int32, refresh index at which each was last heard
    held_count: np.ndarray  # (N,) int32, entries in use per receiver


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
    )


def with_capacity(link_state: LinkState, need: int) -> LinkState:
    """The same table with room for at least ``need`` entries per receiver (doubling)."""
    n, k = link_state.held_id.shape
    k_new = min(max(n - 1, 1), max(need, 2 * k))
    held_id = np.zeros((n, k_new), np.int32)
    held_at = np.zeros((n, k_new), np.int32)
    held_id[:, :k] = link_state.held_id
    held_at[:, :k] = link_state.held_at
    return link_state._replace(held_id=held_id, held_at=held_at)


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
