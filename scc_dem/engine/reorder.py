"""Elements re-sorted by cell, for memory locality (issue 10 item 1).

The pair pass reads, for each listed pair (i, j), element j's position, velocity, rotation,
radius and mass, and adds into its force and torque: rows scattered through the arrays cost a
cache miss each, rows next to i's are already in cache. A fill begins in a spatially coherent
order (its lattice or its pour), which a flow undoes: in the N3 3D slump at s = 6 the mean
index distance of a listed pair, |i − j| / N, grows from 0.013 at the lift to 0.056 after
0.4 s of flow, and a settled column shuffled at random runs its pair pass 1.4 × slower
(docs/performance-log.md, "Elements sorted by cell"). Sorting the elements into the order of
the neighbour build's cells (``neighbors.build_cell_list``: the same grid, the same order)
puts each element's neighbours in the rows around its own again.

``cell_order`` gives the permutation, ``permute_pairs`` carries the pair list and its history
into the new numbering (the list stores each pair in the row of its smaller index, so a pair
whose ends change order is stored the other way round, and its vector history — the
tangential and rolling springs, which are i's relative to j — changes sign).
``Simulation.reorder`` applies both (and the per-element arrays, the wall history, the
elements' tags); the run does it every ``simulation.reorder_every_rebuilds`` rebuilds.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .neighbors import build_cell_list


def cell_order(pos: np.ndarray, cell_size: float) -> np.ndarray:
    """The permutation that sorts the elements by the neighbour build's cell (stable: within
    a cell the present order): new row q holds element ``perm[q]``."""
    if pos.shape[0] == 0:
        return np.zeros(0, np.int64)
    return build_cell_list(pos, cell_size)[2]


def inverse_permutation(perm: np.ndarray) -> np.ndarray:
    """inv[perm[q]] = q: an element's new row."""
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.shape[0], dtype=perm.dtype)
    return inv


@njit(cache=True)
def permute_pairs(nb_start, nb_j, hist_t, hist_r, hist_b, inv):
    """The half list (CSR: row i holds the j > i) renumbered by ``inv`` (an element's new
    row), with its history; only the pairs with a state (hist_b ≠ 0) are kept, since a pair
    with state 0 has zero history (``contact.dispatch``) and a rebuild lists it again.

    A pair whose new numbers are in the other order (inv[i] > inv[j]) is stored in row
    inv[j]; its tangential and rolling history, the row element's relative to the column's,
    change sign; the bridge state is the pair's. Returns (start, j, hist_t, hist_r, hist_b)."""
    n = nb_start.shape[0] - 1
    counts = np.zeros(n, np.int64)
    m = 0
    for i in range(n):
        for k in range(nb_start[i], nb_start[i + 1]):
            if hist_b[k] != 0:
                a, b = inv[i], inv[nb_j[k]]
                counts[a if a < b else b] += 1
                m += 1
    start = np.zeros(n + 1, np.int64)
    for i in range(n):
        start[i + 1] = start[i] + counts[i]
    fill = start[:-1].copy()
    new_j = np.empty(m, np.int64)
    new_t = np.empty((m, hist_t.shape[1]))
    new_r = np.empty((m, hist_r.shape[1]))
    new_b = np.empty(m, np.int8)
    for i in range(n):
        for k in range(nb_start[i], nb_start[i + 1]):
            if hist_b[k] == 0:
                continue
            a, b = inv[i], inv[nb_j[k]]
            sign = 1.0
            if a > b:
                a, b = b, a
                sign = -1.0
            q = fill[a]
            fill[a] += 1
            new_j[q] = b
            for c in range(hist_t.shape[1]):
                new_t[q, c] = sign * hist_t[k, c]
            for c in range(hist_r.shape[1]):
                new_r[q, c] = sign * hist_r[k, c]
            new_b[q] = hist_b[k]
    return start, new_j, new_t, new_r, new_b
