"""Neighbour search: a uniform cell list (fast path) and all-pairs (test reference).

A grid is a tuple ``(lo, size, dims, start, order, reach, period)``: lower corner (D,) in
m, cell side in m, cells per axis (D,), CSR offsets into ``order`` per flattened cell, the
active agents sorted by cell (stable in agent index, so traversal order is deterministic),
the number of cells to scan on each side, and the side of the periodic box in m (0: no
box). In a periodic box (arena shape "periodic", square [-L/2, L/2) in x and y, z open)
the cells tile the box exactly and the scan wraps around; distances are minimum-image.
Only active agents are put in the grid. Cells are half the search radius (fewer
candidates than radius-sized cells) unless the cap on the number of cells makes them
larger; ``reach * size >= radius`` always holds, so the scanned block holds every agent
within the radius.
"""

from __future__ import annotations

import numpy as np

from skyflock.geometry.jit import kernel


@kernel
def build_grid(pos, active, radius, max_cells, period):
    """Cell list of the active agents for searches within ``radius``.

    Args:
        pos: (N, D) positions in m (inside the box when ``period`` > 0).
        active: (N,) bool.
        radius: search radius in m (> 0; < period / 2 in a box).
        max_cells: cap on the number of cells; the side grows to respect it.
        period: side L of the periodic box in m, or 0.
    """
    n, dim = pos.shape
    lo = np.empty(dim)
    hi = np.empty(dim)
    for a in range(dim):
        lo[a] = np.inf
        hi[a] = -np.inf
    n_active = 0
    for i in range(n):
        if active[i]:
            n_active += 1
            for a in range(dim):
                if np.isfinite(pos[i, a]):  # a NaN or inf position sits in a border cell
                    lo[a] = min(lo[a], pos[i, a])
                    hi[a] = max(hi[a], pos[i, a])
    for a in range(dim):
        if lo[a] > hi[a]:  # no active agent (or none with a finite coordinate)
            lo[a] = 0.0
            hi[a] = 0.0
    if period > 0.0:
        for a in range(2):
            lo[a] = -0.5 * period
            hi[a] = 0.5 * period
    size = 0.5 * radius
    for _ in range(1000):  # grow the cells until they fit the cap (float product: no overflow)
        total_f = 1.0
        for a in range(dim):
            total_f *= np.floor((hi[a] - lo[a]) / size) + 1.0
        if total_f <= max_cells:
            break
        size *= max(1.1, (total_f / max_cells) ** (1.0 / dim))
    else:  # spans near the float limit: one cell (never an endless loop)
        size = np.inf
    if period > 0.0:  # whole cells across the box: the side grows a little, never shrinks
        size = period / max(1, int(period / size))
    dims = np.ones(dim, np.int64)
    total = 1
    for a in range(dim):
        span = (hi[a] - lo[a]) / size
        dims[a] = int(span) + 1 if span < max_cells else 1  # (NaN: inf / inf spans)
        if period > 0.0 and a < 2:
            dims[a] = max(1, round(period / size))
        total *= dims[a]
    start = np.zeros(total + 1, np.int64)
    cell = np.empty(n, np.int64)
    for i in range(n):
        cell[i] = -1
    for i in range(n):
        if active[i]:
            c = cell_index(pos[i], lo, size, dims)
            cell[i] = c
            start[c + 1] += 1
    for c in range(total):
        start[c + 1] += start[c]
    cursor = np.empty(total, np.int64)
    for c in range(total):
        cursor[c] = start[c]
    order = np.empty(n_active, np.int64)
    for i in range(n):
        c = cell[i]
        if c >= 0:
            order[cursor[c]] = i
            cursor[c] += 1
    reach = int(np.ceil(radius / size - 1e-9))
    return lo, size, dims, start, order, reach, period


@kernel(inline="always")
def cell_coord(x, lo, size, dims, a):
    """The cell of coordinate x on axis a, clamped to the grid (NaN: the first cell)."""
    u = (x - lo[a]) / size
    if not u > 0.0:  # also NaN: int() of it is undefined
        return 0
    if u >= dims[a]:
        return dims[a] - 1
    return int(u)


@kernel
def cell_index(p, lo, size, dims):
    flat = 0
    for a in range(p.shape[0]):
        flat = flat * dims[a] + cell_coord(p[a], lo, size, dims, a)
    return flat


@kernel
def candidates(p, exclude, grid, out):
    """Write into ``out`` every grid agent in the block of cells around point ``p``.

    Agent ``exclude`` is skipped. Returns the count. ``out`` must hold N entries.
    """
    return _scan(p, exclude, grid, out, False)


@kernel
def candidate_slots(p, exclude, grid, out):
    """:func:`candidates` as positions in the grid's ``order`` (agent ``order[t]``), in
    the same sequence: a caller that keeps its agents' data sorted by cell reads them from
    contiguous rows (see :func:`slot_span`)."""
    return _scan(p, exclude, grid, out, True)


@kernel(inline="always")
def block(p, grid):
    """The block of cells scanned around point ``p`` (D,): (x_lo, x_hi, y_lo, y_hi, z_lo,
    z_hi) inclusive, x and y unwrapped (taken modulo the cells per axis in a periodic box;
    z_lo = z_hi = 0 in 2-D), and the cell coordinates (u_x, u_y, u_z) of p before
    rounding, in cell sides."""
    lo, size, dims, reach, period = grid[0], grid[1], grid[2], grid[5], grid[6]
    dim = p.shape[0]
    wrap = period > 0.0
    cx = cell_coord(p[0], lo, size, dims, 0)
    cy = cell_coord(p[1], lo, size, dims, 1)
    cz = cell_coord(p[2], lo, size, dims, 2) if dim == 3 else 0
    nz = dims[2] if dim == 3 else 1
    x_lo, x_hi = scan_range(cx, reach, dims[0], wrap)
    y_lo, y_hi = scan_range(cy, reach, dims[1], wrap)
    u_x = (p[0] - lo[0]) / size
    u_y = (p[1] - lo[1]) / size
    u_z = (p[2] - lo[2]) / size if dim == 3 else 0.0
    return (x_lo, x_hi, y_lo, y_hi, max(cz - reach, 0), min(cz + reach, nz - 1), u_x, u_y,
            u_z)  # fmt: skip


@kernel(inline="always")
def gap(u, c):
    """Distance in cell sides from coordinate u (cell sides) to cell c (0 inside it)."""
    return max(0.0, c - u, u - (c + 1))


@kernel(inline="always")
def _scan(p, exclude, grid, out, slots):
    """The block of cells around ``p``, x-major, then y, then z, each cell in agent order;
    writes agents (or their positions in ``order`` when ``slots``) into ``out``."""
    dims, start, order = grid[2], grid[3], grid[4]
    x_lo, x_hi, y_lo, y_hi, z_lo, z_hi, _, _, _ = block(p, grid)
    nz = dims[2] if p.shape[0] == 3 else 1
    count = 0
    for xr in range(x_lo, x_hi + 1):
        x = xr % dims[0]
        for yr in range(y_lo, y_hi + 1):
            y = yr % dims[1]
            for z in range(z_lo, z_hi + 1):
                c = (x * dims[1] + y) * nz + z
                for t in range(start[c], start[c + 1]):
                    j = order[t]
                    if j != exclude:
                        out[count] = t if slots else j
                        count += 1
    return count


@kernel
def slot_span(pos, grid, first, last):
    """Positions [lo, hi) in ``order`` that :func:`candidate_slots` can return for the
    agents at positions first..last-1 of ``order`` (pos: (N, D) in m, the grid's
    positions): their x-columns of cells widened by the reach (everything in a periodic
    box)."""
    lo, size, dims, start, order, reach, period = grid
    if last <= first:
        return 0, 0
    if period > 0.0:
        return 0, order.shape[0]
    x_first = cell_coord(pos[order[first], 0], lo, size, dims, 0)
    x_last = cell_coord(pos[order[last - 1], 0], lo, size, dims, 0)
    column = start.shape[0] - 1
    column //= dims[0]  # cells per x-column
    x_lo = max(x_first - reach, 0)
    x_hi = min(x_last + reach, dims[0] - 1)
    return start[x_lo * column], start[(x_hi + 1) * column]


@kernel(inline="always")
def scan_range(c, reach, n, wrap):
    """First and last cell (unwrapped) to scan on an axis of ``n`` cells around cell ``c``.

    On a periodic axis the range may leave [0, n) and is taken modulo n; it never holds a
    cell twice.
    """
    if not wrap:
        return max(c - reach, 0), min(c + reach, n - 1)
    if 2 * reach + 1 >= n:
        return 0, n - 1
    return c - reach, c + reach


@kernel(inline="always")
def wrap_delta(d, axis, period):
    """Minimum-image difference on ``axis`` (x and y wrap in a box of side ``period``)."""
    if period > 0.0 and axis < 2:
        return d - period * np.floor(d / period + 0.5)
    return d


@kernel(inline="always")
def separation2(a, b, period):
    """Squared minimum-image distance between points a and b (D,), in m^2."""
    s = 0.0
    for k in range(a.shape[0]):
        d = wrap_delta(a[k] - b[k], k, period)
        s += d * d
    return s


@kernel(inline="always")
def distance2(a, b):
    s = 0.0
    for k in range(a.shape[0]):
        d = a[k] - b[k]
        s += d * d
    return s


@kernel(inline="always")
def distance(a, b):
    return np.sqrt(distance2(a, b))


@kernel
def pairs_within(pos, active, radius, period):
    """All pairs i < j of active agents with distance <= ``radius``, via the cell list.

    ``period``: side of the periodic box in m (minimum-image distances), or 0. Returns
    (i, j, r): int64 (P,), int64 (P,), float64 (P,) in m, ordered by i, then by
    cell-list traversal (deterministic). The agents are visited in cell order, reading a
    copy of their positions sorted by cell (contiguous, cache-friendly at large N); the
    output and its order do not depend on that.
    """
    n, dim = pos.shape
    grid = build_grid(pos, active, radius, 4 * n + 64, period)
    order = grid[4]
    m = order.shape[0]
    sorted_pos = np.empty((m, dim))  # the active positions in cell order: contiguous reads
    for t in range(m):
        for a in range(dim):
            sorted_pos[t, a] = pos[order[t], a]
    cand = np.empty(n, np.int64)
    counts = np.zeros(n + 1, np.int64)
    for s in range(m):  # agents in cell order; each agent's pairs in traversal order
        i = order[s]
        c = candidate_slots(pos[i], i, grid, cand)
        for t in range(c):
            u = cand[t]
            if order[u] < i:
                continue
            if separation2(sorted_pos[s], sorted_pos[u], period) <= radius * radius:
                counts[i + 1] += 1
    for i in range(n):
        counts[i + 1] += counts[i]
    ii = np.empty(counts[n], np.int64)
    jj = np.empty(counts[n], np.int64)
    rr = np.empty(counts[n])
    for s in range(m):
        i = order[s]
        c = candidate_slots(pos[i], i, grid, cand)
        k = counts[i]
        for t in range(c):
            u = cand[t]
            j = order[u]
            if j < i:
                continue
            r = np.sqrt(separation2(sorted_pos[s], sorted_pos[u], period))
            if r <= radius:
                ii[k] = i
                jj[k] = j
                rr[k] = r
                k += 1
    return ii, jj, rr


def pairs_within_brute(pos: np.ndarray, active: np.ndarray, radius: float, period: float = 0.0):
    """All-pairs reference of :func:`pairs_within` (O(N^2) memory and time)."""
    idx = np.flatnonzero(active)
    p = pos[idx]
    diff = p[:, None, :] - p[None, :, :]
    if period > 0:
        diff[..., :2] -= period * np.round(diff[..., :2] / period)
    d = np.sqrt((diff**2).sum(-1))
    a, b = np.nonzero(np.triu(d <= radius, k=1))
    return idx[a], idx[b], d[a, b]
