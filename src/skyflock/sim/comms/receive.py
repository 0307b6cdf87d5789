"""The receive paths: receiver i's view at one refresh through lossy links, from the
senders it hears (``budget.link_ok``, after the medium access) and its neighbour table.

``receive`` scans the search grid's candidates around i; ``receive_indexed`` (sinr links
outside a periodic box) gives the same numbers, in the same order, from per-slot lists of
transmitters (``sinr_index``). Both end in one view builder, ``fill_view``.
"""

from __future__ import annotations

import numpy as np

from skyflock.geometry.jit import kernel
from skyflock.geometry.neighbors import build_grid, candidates, cell_coord, scan_range, wrap_delta
from skyflock.sim.comms.budget import SINR, link_ok, mean_power
from skyflock.sim.comms.medium import ALOHA, SILENT
from skyflock.sim.comms.table import update_table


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
