"""Neighbour search: cell lists and a half Verlet list in CSR form, with per-pair history.

The list holds each pair once (in the row of the smaller index i, column j > i) when the centres are closer than
R_i + R_j + reach, reach = the interaction range beyond core contact (0 for Hooke, the largest
bridge rupture distance for the two-phase law) plus the Verlet skin. It is rebuilt when some
element has moved more than half the skin since the last build (``needs_rebuild``); building is
O(N) (counting sort into cells, then a 3^D-cell stencil per element). Pair history (tangential
spring, rolling spring, bridge state) is carried from the old list to the new one by
``transfer_history``, so bridges survive rebuilds. The list is built in one scan into a pair
buffer (scanned again at the size found when a packing holds more pairs than it), then
sorted into CSR rows: no fixed capacity can overflow.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..walls import wall_distance

MAX_CELLS_PER_ELEMENT = 8   # cap on the grid size: a sparse cloud gets larger cells, never O(N²) memory
#: The one-pass scan's buffer, pairs per element: a half list holds 2–6 in the scenes (the
#: pour's dense fill the most); a packing with more is scanned a second time at its size.
PAIR_BUFFER_PER_ELEMENT = 8


@njit(cache=True)
def walls_moved(w_offset, w_offset_at_build, half_skin):
    """True when some wall has moved more than half the skin since the last build."""
    lim = half_skin * half_skin
    for w in range(w_offset.shape[0]):
        d2 = 0.0
        for a in range(3):
            d = w_offset[w, a] - w_offset_at_build[w, a]
            d2 += d * d
        if d2 > lim:
            return True
    return False


@njit(cache=True)
def needs_rebuild(pos, pos_at_build, half_skin, w_offset, w_offset_at_build):
    """True when some element or wall has moved more than half the skin since the last build,
    or when a position is not finite (the force pass then reports it). pos: (N, D) m;
    w_offset: (W, 3) m, the walls' displacements."""
    n, dim = pos.shape
    lim = half_skin * half_skin
    if walls_moved(w_offset, w_offset_at_build, half_skin):
        return True
    for i in range(n):
        d2 = 0.0
        for a in range(dim):
            d = pos[i, a] - pos_at_build[i, a]
            d2 += d * d
        if not d2 <= lim:      # also true for NaN
            return True
    return False


@njit(cache=True)
def _grid(pos, cell_size):
    n, dim = pos.shape
    lo = np.empty(dim)
    hi = np.empty(dim)
    for a in range(dim):
        lo[a] = np.inf
        hi[a] = -np.inf
    for i in range(n):
        for a in range(dim):
            v = pos[i, a]
            if v < lo[a]:
                lo[a] = v
            if v > hi[a]:
                hi[a] = v
    # grow cells until the grid has at most MAX_CELLS_PER_ELEMENT·N cells
    size = cell_size
    ncell = np.ones(3, np.int64)
    while True:
        total = 1.0     # in floats: far outliers make the integer product overflow int64
        for a in range(dim):
            total *= math.floor((hi[a] - lo[a]) / size) + 1.0
        if total <= MAX_CELLS_PER_ELEMENT * n + 27:
            break
        size *= 1.5
    for a in range(dim):
        ncell[a] = max(1, int((hi[a] - lo[a]) / size) + 1)
    return lo, size, ncell


@njit(cache=True)
def build_cell_list(pos, cell_size):
    """Counting sort of elements into a regular grid over their bounding box.

    Returns (cell_of (N,) int64, cell_start (C+1,) int64, cell_elements (N,) int64,
    lo (D,) m, size m, ncell (3,) int64)."""
    n, dim = pos.shape
    lo, size, ncell = _grid(pos, cell_size)
    ctot = ncell[0] * ncell[1] * ncell[2]
    cell_of = np.empty(n, np.int64)
    for i in range(n):
        c = 0
        for a in range(dim):
            k = int((pos[i, a] - lo[a]) / size)
            if k >= ncell[a]:
                k = ncell[a] - 1
            if k < 0:
                k = 0
            c = c * ncell[a] + k
        cell_of[i] = c
    start = np.zeros(ctot + 1, np.int64)
    for i in range(n):
        start[cell_of[i] + 1] += 1
    for c in range(ctot):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    elems = np.empty(n, np.int64)
    for i in range(n):
        c = cell_of[i]
        elems[fill[c]] = i
        fill[c] += 1
    return cell_of, start, elems, lo, size, ncell


@njit(cache=True)
def _scan(ps, rs, reach, cell_start, cell_elems, ncell, c_lo, c_hi, counts, pair_row, pair_col):
    """Visit each pair of elements in the same or adjacent cells once (a half stencil: the
    cell itself and its 'forward' neighbours — 4 in 2D, 13 in 3D) and store each pair within
    reach as (row, column) = (smaller index, larger) in visiting order, counting the rows, so
    a pair always has the same key whatever cells its elements are in — the key
    ``transfer_history`` matches on. One pass: the distances are computed once (a count pass
    and a fill pass computed them twice). ``ps``, ``rs``: the positions and radii in cell
    order (slot q holds element ``cell_elems[q]``), so the inner loops read memory in a row.
    Only the cells c_lo … c_hi − 1 (flat index) are visited, with their forward neighbours:
    ``build_neighbor_list_chunks`` gives each thread a range. Returns the number of pairs
    found; only the first ``len(pair_row)`` are stored (the caller scans again with a buffer
    that size when there were more)."""
    dim = ps.shape[1]
    cap = pair_row.shape[0]
    n0, n1, n2 = ncell[0], ncell[1], ncell[2]
    d2_lo, d2_hi = (-1, 2) if dim == 3 else (0, 1)
    m = 0
    # the cells in their flat order (c0 slowest), their coordinates stepped along, not divided
    if dim == 3:
        c0, c1, c2 = c_lo // (n1 * n2), (c_lo // n2) % n1, c_lo % n2 - 1
    else:
        c0, c1, c2 = c_lo // n1, c_lo % n1 - 1, 0
    for c in range(c_lo, c_hi):
        if dim == 3:
            c2 += 1
            if c2 == n2:
                c2 = 0
                c1 += 1
        else:
            c1 += 1
        if c1 == n1:
            c1 = 0
            c0 += 1
        s0, s1 = cell_start[c], cell_start[c + 1]
        if s0 == s1:
            continue
        # pairs inside the cell
        for q in range(s0, s1):
            x0, x1, x2, ri = ps[q, 0], ps[q, 1], ps[q, dim - 1], rs[q]
            for q2 in range(q + 1, s1):
                dd0 = x0 - ps[q2, 0]
                dd1 = x1 - ps[q2, 1]
                d2s = dd0 * dd0 + dd1 * dd1
                if dim == 3:
                    dd2 = x2 - ps[q2, 2]
                    d2s += dd2 * dd2
                lim = ri + rs[q2] + reach   # as (R_i + R_j) + reach: the same list to the bit
                if d2s < lim * lim:
                    i, j = cell_elems[q], cell_elems[q2]
                    row = min(i, j)
                    if m < cap:
                        pair_row[m] = row
                        pair_col[m] = max(i, j)
                    counts[row] += 1
                    m += 1
        # forward neighbour cells: (d0, d1, d2) > (0, 0, 0) in lexicographic order
        for d0 in range(0, 2):
            e0 = c0 + d0
            if e0 >= n0:
                continue
            for d1 in range(-1, 2):
                if d0 == 0 and d1 < 0:
                    continue
                e1 = c1 + d1
                if e1 < 0 or e1 >= n1:
                    continue
                for d2 in range(d2_lo, d2_hi):
                    if d0 == 0 and d1 == 0 and d2 <= 0:
                        continue
                    if dim == 3:
                        e2 = c2 + d2
                        if e2 < 0 or e2 >= n2:
                            continue
                        e = (e0 * n1 + e1) * n2 + e2
                    else:
                        e = e0 * n1 + e1
                    t0, t1 = cell_start[e], cell_start[e + 1]
                    if t0 == t1:
                        continue
                    for q in range(s0, s1):
                        x0, x1, x2 = ps[q, 0], ps[q, 1], ps[q, dim - 1]
                        ri = rs[q]
                        for q2 in range(t0, t1):
                            dd0 = x0 - ps[q2, 0]
                            dd1 = x1 - ps[q2, 1]
                            d2s = dd0 * dd0 + dd1 * dd1
                            if dim == 3:
                                dd2 = x2 - ps[q2, 2]
                                d2s += dd2 * dd2
                            lim = ri + rs[q2] + reach   # as (R_i + R_j) + reach: the same list to the bit
                            if d2s < lim * lim:
                                i, j = cell_elems[q], cell_elems[q2]
                                row = min(i, j)
                                if m < cap:
                                    pair_row[m] = row
                                    pair_col[m] = max(i, j)
                                counts[row] += 1
                                m += 1
    return m


@njit(cache=True)
def build_neighbor_list(pos, radius, reach, cell_size):
    """Half neighbour list in CSR form: each pair once, in the row of the smaller index,
    when |x_ij| < R_i + R_j + reach.

    pos (N, D) m; radius (N,) m (core radii); reach m (interaction range + skin);
    cell_size m (≥ 2·max radius + reach). Returns (nb_start (N+1,) int64, nb_j (M,) int64).
    One scan into a buffer of PAIR_BUFFER_PER_ELEMENT pairs per element (scanned again, at
    the size found, in the rare packing that holds more), then a stable counting sort by
    row: within a row the columns keep the order the scan met them in."""
    n, dim = pos.shape
    _, cstart, celems, lo, size, ncell = build_cell_list(pos, cell_size)
    cap = PAIR_BUFFER_PER_ELEMENT * n + 64
    pair_row = np.empty(cap, np.int64)
    pair_col = np.empty(cap, np.int64)
    counts = np.zeros(n, np.int64)
    ps = np.empty((n, dim))
    rs = np.empty(n)
    for q in range(n):
        e = celems[q]
        for a in range(dim):
            ps[q, a] = pos[e, a]
        rs[q] = radius[e]
    ctot = cstart.shape[0] - 1
    m = _scan(ps, rs, reach, cstart, celems, ncell, 0, ctot, counts, pair_row, pair_col)
    if m > cap:
        pair_row = np.empty(m, np.int64)
        pair_col = np.empty(m, np.int64)
        counts[:] = 0
        _scan(ps, rs, reach, cstart, celems, ncell, 0, ctot, counts, pair_row, pair_col)
    nb_start = np.empty(n + 1, np.int64)
    nb_start[0] = 0
    for i in range(n):
        nb_start[i + 1] = nb_start[i] + counts[i]
    nb_j = np.empty(m, np.int64)
    fill = nb_start[:-1].copy()
    for q in range(m):
        row = pair_row[q]
        nb_j[fill[row]] = pair_col[q]
        fill[row] += 1
    return nb_start, nb_j


@njit(cache=True, inline="always")
def _transfer_rows(old_start, old_j, old_t, old_r, old_b, new_start, new_j, new_t, new_r, new_b,
                   lo, hi):
    for i in range(lo, hi):
        k0, k1 = new_start[i], new_start[i + 1]
        if k0 == k1:
            continue
        for q in range(old_start[i], old_start[i + 1]):
            if old_b[q] == 0:
                continue
            j = old_j[q]
            for k in range(k0, k1):
                if new_j[k] == j:
                    for a in range(old_t.shape[1]):
                        new_t[k, a] = old_t[q, a]
                    for a in range(old_r.shape[1]):
                        new_r[k, a] = old_r[q, a]
                    new_b[k] = old_b[q]
                    break


@njit(cache=True)
def transfer_history(old_start, old_j, old_t, old_r, old_b, new_start, new_j):
    """Carry per-pair history from the old list to the new one (pairs keyed by (i, j), i < j).

    old_t (M, D) tangential spring, m; old_r (M, R) rolling spring, rad; old_b (M,) int8
    bridge state. Pairs new to the list start from zero history.

    Only the old pairs with a non-zero state are looked up: state 0 means zero history
    (``contact.dispatch``), which the new arrays start with — and most listed pairs are
    apart (81–87 % in a 3D slump), so this visits a fraction of the list."""
    n = new_start.shape[0] - 1
    m = new_j.shape[0]
    new_t = np.zeros((m, old_t.shape[1]))
    new_r = np.zeros((m, old_r.shape[1]))
    new_b = np.zeros(m, np.int8)
    _transfer_rows(old_start, old_j, old_t, old_r, old_b, new_start, new_j, new_t, new_r, new_b,
                   0, n)
    return new_t, new_r, new_b


@njit(cache=True)
def build_wall_candidates(pos, radius, reach, w_type, w_geom, w_offset, w_active):
    """For each active wall, the elements whose core surface is within ``reach`` of it
    (CSR: w_start (W+1,), w_idx). Valid until an element or a wall has moved more than half
    the skin (``needs_rebuild``): each wall is then checked against a few elements, not all."""
    n, dim = pos.shape
    nw = w_type.shape[0]
    w_start = np.zeros(nw + 1, np.int64)
    buf = np.empty(n * max(nw, 1), np.int64)
    m = 0
    for w in range(nw):
        if w_active[w] != 0:
            g0, g1, g2 = w_geom[w, 0], w_geom[w, 1], w_geom[w, 2]
            g3, g4, g5 = w_geom[w, 3], w_geom[w, 4], w_geom[w, 5]
            ox, oy, oz = w_offset[w, 0], w_offset[w, 1], w_offset[w, 2]
            for i in range(n):
                if dim == 3:
                    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
                else:
                    x, y, z = pos[i, 0], 0.0, pos[i, 1]
                d, _, _, _ = wall_distance(w_type[w], g0, g1, g2, g3, g4, g5, ox, oy, oz, x, y, z)
                if d - radius[i] < reach:
                    buf[m] = i
                    m += 1
        w_start[w + 1] = m
    return w_start, buf[:m].copy()


# ---------- the same builds split over threads (simulation.threads > 1) ----------
# Each gives exactly the serial function's result (the same arrays, element for element),
# whatever the chunk count: the chunks are contiguous ranges visited in the serial order and
# their pieces are put together in chunk order. So a run's results depend on its thread
# count only through the force pass's chunks, never through the lists.

@njit(cache=True, parallel=True)
def build_neighbor_list_chunks(pos, radius, reach, cell_size, nc):
    """``build_neighbor_list`` with the scan split into ``nc`` ranges of cells (balanced by
    element count), one per thread, each into its own stretch of the pair buffer with its own
    row counts; the rows are then filled chunk after chunk, so within a row the columns come
    in the serial scan's order. The counting sort into cells stays serial (O(N), ~5 % of a
    build)."""
    n, dim = pos.shape
    _, cstart, celems, lo, size, ncell = build_cell_list(pos, cell_size)
    ctot = cstart.shape[0] - 1
    ps = np.empty((n, dim))
    rs = np.empty(n)
    for q in prange(n):
        e = celems[q]
        for a in range(dim):
            ps[q, a] = pos[e, a]
        rs[q] = radius[e]
    # cell ranges with about n / nc elements each
    ccut = np.empty(nc + 1, np.int64)
    ccut[0], ccut[nc] = 0, ctot
    for c in range(1, nc):
        ccut[c] = min(max(np.searchsorted(cstart, (n * c) // nc), ccut[c - 1]), ctot)
    base = np.empty(nc + 1, np.int64)
    base[0] = 0
    for c in range(nc):
        elems = cstart[ccut[c + 1]] - cstart[ccut[c]]
        base[c + 1] = base[c] + PAIR_BUFFER_PER_ELEMENT * elems + 64
    counts = np.zeros((nc, n), np.int64)
    found = np.zeros(nc, np.int64)
    pair_row = np.empty(base[nc], np.int64)
    pair_col = np.empty(base[nc], np.int64)
    for c in prange(nc):
        found[c] = _scan(ps, rs, reach, cstart, celems, ncell, ccut[c], ccut[c + 1], counts[c],
                         pair_row[base[c]:base[c + 1]], pair_col[base[c]:base[c + 1]])
    over = False
    for c in range(nc):
        if found[c] > base[c + 1] - base[c]:
            over = True
    if over:            # a denser packing than the buffer allows: again, at the sizes found
        for c in range(nc):
            base[c + 1] = base[c] + found[c]
        pair_row = np.empty(base[nc], np.int64)
        pair_col = np.empty(base[nc], np.int64)
        counts[:, :] = 0
        for c in prange(nc):
            _scan(ps, rs, reach, cstart, celems, ncell, ccut[c], ccut[c + 1], counts[c],
                  pair_row[base[c]:base[c + 1]], pair_col[base[c]:base[c + 1]])
    nb_start = np.empty(n + 1, np.int64)
    nb_start[0] = 0
    fill = np.empty((nc, n), np.int64)
    for i in range(n):
        o = nb_start[i]
        for c in range(nc):
            fill[c, i] = o
            o += counts[c, i]
        nb_start[i + 1] = o
    nb_j = np.empty(nb_start[n], np.int64)
    for c in prange(nc):
        b = base[c]
        for q in range(found[c]):
            row = pair_row[b + q]
            nb_j[fill[c, row]] = pair_col[b + q]
            fill[c, row] += 1
    return nb_start, nb_j


@njit(cache=True, parallel=True)
def transfer_history_chunks(old_start, old_j, old_t, old_r, old_b, new_start, new_j, nc):
    """``transfer_history`` with the new list's rows split into ``nc`` ranges (balanced by
    pairs), one per thread: each new row looks only at its own old row."""
    n = new_start.shape[0] - 1
    m = new_j.shape[0]
    new_t = np.zeros((m, old_t.shape[1]))
    new_r = np.zeros((m, old_r.shape[1]))
    new_b = np.zeros(m, np.int8)
    cuts = np.empty(nc + 1, np.int64)
    cuts[0], cuts[nc] = 0, n
    for c in range(1, nc):
        cuts[c] = min(max(np.searchsorted(new_start, (m * c) // nc), cuts[c - 1]), n)
    for c in prange(nc):
        _transfer_rows(old_start, old_j, old_t, old_r, old_b, new_start, new_j, new_t, new_r,
                       new_b, cuts[c], cuts[c + 1])
    return new_t, new_r, new_b


@njit(cache=True, parallel=True)
def build_wall_candidates_chunks(pos, radius, reach, w_type, w_geom, w_offset, w_active, nc):
    """``build_wall_candidates`` with the elements split into ``nc`` ranges: each thread marks
    its elements near each wall, then the marks are gathered wall by wall in element order."""
    n, dim = pos.shape
    nw = w_type.shape[0]
    near = np.zeros((nw, n), np.uint8)
    for c in prange(nc):
        i0, i1 = (n * c) // nc, (n * (c + 1)) // nc
        for w in range(nw):
            if w_active[w] == 0:
                continue
            g0, g1, g2 = w_geom[w, 0], w_geom[w, 1], w_geom[w, 2]
            g3, g4, g5 = w_geom[w, 3], w_geom[w, 4], w_geom[w, 5]
            ox, oy, oz = w_offset[w, 0], w_offset[w, 1], w_offset[w, 2]
            for i in range(i0, i1):
                if dim == 3:
                    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
                else:
                    x, y, z = pos[i, 0], 0.0, pos[i, 1]
                d, _, _, _ = wall_distance(w_type[w], g0, g1, g2, g3, g4, g5, ox, oy, oz, x, y, z)
                if d - radius[i] < reach:
                    near[w, i] = 1
    w_start = np.zeros(nw + 1, np.int64)
    m = 0
    for w in range(nw):
        for i in range(n):
            m += near[w, i]
        w_start[w + 1] = m
    w_idx = np.empty(m, np.int64)
    m = 0
    for w in range(nw):
        for i in range(n):
            if near[w, i] != 0:
                w_idx[m] = i
                m += 1
    return w_start, w_idx


def brute_force_pairs(pos, radius, reach):
    """All pairs (i < j) with |x_ij| < R_i + R_j + reach, by the O(N²) definition (tests only)."""
    pos = np.asarray(pos)
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    lim = radius[:, None] + radius[None, :] + reach
    i, j = np.nonzero(np.triu(d < lim, k=1))
    return set(zip(i.tolist(), j.tolist()))


def pairs_of(nb_start, nb_j):
    """The set of (i, j) pairs held by a CSR half list."""
    out = set()
    for i in range(len(nb_start) - 1):
        for k in range(nb_start[i], nb_start[i + 1]):
            out.add((i, int(nb_j[k])))
    return out
