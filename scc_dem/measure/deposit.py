"""The deposit's geometry (docs/measurements.md): which elements form the deposit, its
spread (EN 12350-8's two diameters, the extents, the front), its height and height profile.
Conventions: the package docstring."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

#: Default gap, in mean outer diameters, that separates a stray grain from the deposit.
GAP_DIAMETERS = 2.0
#: Default half-width of the band around each measuring line (3D spread), in diameters.
BAND_DIAMETERS = 2.0
#: Default surface-cell / profile-bin width, in mean outer diameters.
CELL_DIAMETERS = 2.0
#: Default half-width of the central window for the deposit height, in diameters.
WINDOW_DIAMETERS = 4.0
#: Directions (evenly over 180°) searched for the largest spread diameter (3D).
DIRECTIONS = 180


def _prepare(pos, outer_radius, dimension):
    if dimension not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, got {dimension!r}")
    pos = np.asarray(pos, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != dimension:
        raise ValueError(f"pos must have shape (N, {dimension}), got {pos.shape}")
    if len(pos) == 0:
        raise ValueError("no elements")
    r = np.broadcast_to(np.asarray(outer_radius, dtype=np.float64), (len(pos),))
    return pos, r


def _components_1d(x, r, gap):
    """Cluster labels of the intervals [x − r, x + r]: a new cluster starts where the
    next interval (sorted by its left end) begins more than ``gap`` beyond the right
    end of everything before it. Exact, O(N log N)."""
    order = np.argsort(x - r, kind="stable")
    left = (x - r)[order]
    reach = np.maximum.accumulate((x + r)[order])
    starts = np.zeros(len(x), dtype=np.int64)
    starts[1:] = left[1:] - reach[:-1] > gap
    labels = np.empty(len(x), dtype=np.int64)
    labels[order] = np.cumsum(starts)
    return labels


def _components_2d(xy, link):
    """Connected components of the horizontal occupancy grid of cell side ``link``
    (8-neighbour cells connected): elements closer than ``link`` horizontally are
    always together; elements more than 2√2·link apart with no occupied cell between
    are always apart. Hook-and-compress label propagation over occupied cells only."""
    cell = np.floor((xy - xy.min(axis=0)) / link).astype(np.int64) + 1
    width = int(cell[:, 1].max()) + 2
    keys = cell[:, 0] * width + cell[:, 1]
    occupied, elem_cell = np.unique(keys, return_inverse=True)
    a_list, b_list = [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        nb = occupied + dx * width + dy
        j = np.minimum(np.searchsorted(occupied, nb), len(occupied) - 1)
        hit = occupied[j] == nb
        a_list.append(np.nonzero(hit)[0])
        b_list.append(j[hit])
    a, b = np.concatenate(a_list), np.concatenate(b_list)
    labels = np.arange(len(occupied))
    while True:
        m = np.minimum(labels[a], labels[b])
        new = labels.copy()
        np.minimum.at(new, a, m)
        np.minimum.at(new, b, m)
        while True:  # pointer jumping: point every cell at its root
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, labels):
            return labels[elem_cell.reshape(-1)]
        labels = new


def deposit_mask(pos, outer_radius, dimension: int, *, gap: float | None = None) -> np.ndarray:
    """Boolean (N,) mask of the main deposit: the largest (by element count) group of
    elements connected in horizontal projection, ignoring stray grains.

    2D: elements are linked when the horizontal gap between their outer extents
    [x − r, x + r] is at most ``gap``, exact, O(N log N).
    3D: elements are linked through a horizontal occupancy grid of cell side
    ``gap + 2·max(r)``: a grain within ``gap`` (surface to surface) of the body always
    belongs to it; one separated from it by more than 2√2 cells of empty floor never
    does. O(N log N).
    ``gap`` defaults to GAP_DIAMETERS mean outer diameters. The vertical is ignored:
    what counts is the footprint on the plate, as the operator sees it from above.
    """
    pos, r = _prepare(pos, outer_radius, dimension)
    if gap is None:
        gap = GAP_DIAMETERS * 2.0 * float(r.mean())
    if dimension == 2:
        labels = _components_1d(pos[:, 0], r, gap)
    else:
        labels = _components_2d(pos[:, :2], gap + 2.0 * float(r.max()))
    counts = np.bincount(labels)
    return labels == int(np.argmax(counts))


def _deposit(pos, outer_radius, dimension, gap, mask):
    pos, r = _prepare(pos, outer_radius, dimension)
    if mask is None:
        mask = deposit_mask(pos, r, dimension, gap=gap)
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (len(pos),) or not mask.any():
        raise ValueError("mask must be an (N,) boolean array selecting at least one element")
    return pos[mask], r[mask]


def _centre(pos, dimension, centre):
    if centre is None:
        return pos[:, : dimension - 1].mean(axis=0)
    c = np.asarray(centre, dtype=np.float64).reshape(-1)
    if c.shape != (dimension - 1,):
        raise ValueError(f"centre must have {dimension - 1} horizontal component(s), got {c.shape}")
    return c


def spread_extents(pos, outer_radius, dimension: int, centre=None, *, band: float | None = None,
                   gap: float | None = None, mask=None) -> tuple[float, ...]:
    """The deposit's horizontal extent(s), m, including the outer radii.

    2D: one value, max(x + r) − min(x − r) over the deposit.
    3D: (D_x, D_y): along x, the extent of the deposit elements whose centres lie within
    ``band`` (default BAND_DIAMETERS mean outer diameters) of the line y = y_c through
    the centre; along y likewise about x = x_c. A band with no element (a hole at the
    centre line) falls back to the whole deposit's extent along that axis.
    ``centre`` (horizontal coordinates) defaults to the deposit's mean position; the
    deposit is :func:`deposit_mask` unless ``mask`` is given.
    """
    p, r = _deposit(pos, outer_radius, dimension, gap, mask)
    if dimension == 2:
        return (float((p[:, 0] + r).max() - (p[:, 0] - r).min()),)
    c = _centre(p, dimension, centre)
    if band is None:
        band = BAND_DIAMETERS * 2.0 * float(r.mean())
    out = []
    for axis, across in ((0, 1), (1, 0)):
        sel = np.abs(p[:, across] - c[across]) <= band
        if not sel.any():
            sel = np.ones(len(p), dtype=bool)
        out.append(float((p[sel, axis] + r[sel]).max() - (p[sel, axis] - r[sel]).min()))
    return tuple(out)


def _outline_candidates(h, r) -> np.ndarray:
    """Indices of the elements that can bound the deposit's horizontal width in some
    direction: the discs (centres ``h``, radii ``r``) whose centre lies within
    r_i − min(r) of the boundary of the centres' convex hull. (Element i bounds the width
    along u only if u·p_i + r_i ≥ u·p_v + r_v for the hull vertex v farthest along u, so
    max_v u·p_v − u·p_i ≤ r_i − min r; the least of the left side over u is p_i's
    distance to the hull's boundary.) All elements when there are few or the hull is flat."""
    n = len(h)
    if n < 64:
        return np.arange(n)
    try:
        from scipy.spatial import ConvexHull
        eq = ConvexHull(h).equations                      # n·x + c ≤ 0 inside, |n| = 1
    except Exception:                                      # flat or degenerate: no hull
        return np.arange(n)
    depth = np.full(n, np.inf)
    for k in range(0, len(eq), 256):
        e = eq[k:k + 256]
        depth = np.minimum(depth, (-(h @ e[:, :2].T + e[:, 2])).min(axis=1))
    return np.flatnonzero(depth <= r - r.min() + 1e-12 * (1.0 + np.abs(h).max()))


class SpreadDiameters(NamedTuple):
    """EN 12350-8's two diameters, m: ``largest`` d1, ``perpendicular`` d2 (at right angles
    to d1, across its middle; None in 2D), ``angle`` of d1 from the x axis, rad in [0, π)."""

    largest: float
    perpendicular: float | None
    angle: float

    @property
    def mean(self) -> float:
        """D = (d1 + d2)/2 (3D); d1 in 2D."""
        return self.largest if self.perpendicular is None else 0.5 * (self.largest
                                                                       + self.perpendicular)


def spread_diameters(pos, outer_radius, dimension: int, *, directions: int = DIRECTIONS,
                     band: float | None = None, gap: float | None = None,
                     mask=None) -> SpreadDiameters:
    """The largest spread diameter and the one perpendicular to it (EN 12350-8), m.

    3D: d1 is the deposit's largest extent, its outline including the outer radii: the
    widest of its widths max(u·p + r) − min(u·p − r) over ``directions`` directions u
    evenly over 180°, sharpened to the distance |p_i − p_j| + r_i + r_j of the two
    elements that bound that width (never below it, never above the true largest
    extent). d2 is the extent along the perpendicular direction of the elements whose
    centres lie within ``band`` (default BAND_DIAMETERS mean outer diameters) of the line
    at right angles to d1 through d1's middle — where the operator lays the tape; a band
    with no element falls back to the whole deposit. No centre is needed: the diameters
    are the deposit's own. 2D: d1 is the extent along x, d2 None.
    The deposit is :func:`deposit_mask` unless ``mask`` is given."""
    p, r = _deposit(pos, outer_radius, dimension, gap, mask)
    if dimension == 2:
        return SpreadDiameters(float((p[:, 0] + r).max() - (p[:, 0] - r).min()), None, 0.0)
    if directions < 2:
        raise ValueError("directions must be at least 2")
    h = p[:, :2]
    cand = _outline_candidates(h, r)                       # only these can bound a width
    hc, rc = h[cand], r[cand]
    theta = np.arange(directions) * (math.pi / directions)
    u = np.stack([np.cos(theta), np.sin(theta)])          # (2, K)
    hi = np.full(directions, -np.inf)
    lo = np.full(directions, np.inf)
    i_hi = np.zeros(directions, dtype=np.int64)
    i_lo = np.zeros(directions, dtype=np.int64)
    for k in range(0, len(hc), 4096):                     # (4096, K) at a time
        proj = hc[k:k + 4096] @ u
        top, bot = proj + rc[k:k + 4096, None], proj - rc[k:k + 4096, None]
        a, b = top.argmax(axis=0), bot.argmin(axis=0)
        ta, bb = top[a, np.arange(directions)], bot[b, np.arange(directions)]
        up, down = ta > hi, bb < lo
        hi[up], i_hi[up] = ta[up], a[up] + k
        lo[down], i_lo[down] = bb[down], b[down] + k
    j = int(np.argmax(hi - lo))
    i, m = int(cand[i_hi[j]]), int(cand[i_lo[j]])
    sep = h[i] - h[m]
    dist = float(np.hypot(*sep))
    if dist > 0.0:
        largest, axis = dist + r[i] + r[m], sep / dist
    else:                                                  # one element bounds both sides
        largest, axis = float(hi[j] - lo[j]), u[:, j]
    largest = max(largest, float(hi[j] - lo[j]))
    across = np.array([-axis[1], axis[0]])
    along = h @ axis
    middle = 0.5 * (float((along + r).max()) + float((along - r).min()))
    if band is None:
        band = BAND_DIAMETERS * 2.0 * float(r.mean())
    sel = np.abs(along - middle) <= band
    if not sel.any():
        sel = np.ones(len(h), dtype=bool)
    w = h[sel] @ across
    perpendicular = float((w + r[sel]).max() - (w - r[sel]).min())
    angle = float(math.atan2(axis[1], axis[0]) % math.pi)
    return SpreadDiameters(float(largest), perpendicular, angle)


def spread_diameter(pos, outer_radius, dimension: int, centre=None, **kwargs) -> float:
    """Spread D, m, as EN 12350-8 defines it: 3D the mean of the largest diameter and the
    one perpendicular to it (:func:`spread_diameters`; ``centre`` is not needed and not
    used), 2D the deposit's extent along x. Keyword arguments (``band``, ``gap``,
    ``mask``, ``directions``) go to :func:`spread_diameters`. (The two diameters along
    the axes through a given centre are :func:`spread_extents`.)"""
    return spread_diameters(pos, outer_radius, dimension, **kwargs).mean


def front_diameter(pos, outer_radius, dimension: int, centre=None, *, gap: float | None = None,
                   mask=None) -> float:
    """Diameter of the smallest circle about ``centre`` (the cone axis; default the
    deposit's mean horizontal position) that holds the deposit's outline, m:
    2·max(|h − c| + r) over the deposit, h the horizontal position. The flow front
    touches a circle of diameter D_c about the axis, in some direction, exactly when this
    reaches D_c — what t500 watches (:func:`t500`). 2D: 2·max(|x − x_c| + r)."""
    p, r = _deposit(pos, outer_radius, dimension, gap, mask)
    c = _centre(p, dimension, centre)
    h = p[:, : dimension - 1] - c
    return float(2.0 * np.max(np.sqrt((h * h).sum(axis=1)) + r))


def _surface_cells(p, r, dimension, c, cell):
    """Highest element top (z + r) per horizontal cell of side ``cell``, the cells
    centred on the lattice c + k·cell. Returns (cell offsets (M, dim−1) in cells,
    top (M,)) for occupied cells only."""
    h = p[:, : dimension - 1]
    idx = np.rint((h - c) / cell).astype(np.int64)
    top = p[:, -1] + r
    cells, inverse = np.unique(idx, axis=0, return_inverse=True)
    tops = np.full(len(cells), -np.inf)
    np.maximum.at(tops, inverse.reshape(-1), top)
    return cells, tops


def deposit_height(pos, outer_radius, dimension: int, centre=None, window: float | None = None, *,
                   cell: float | None = None, base_level: float = 0.0, gap: float | None = None,
                   mask=None) -> float:
    """Height of the deposit at its centre, m above ``base_level``.

    The top surface is sampled as the highest element top (z + r) in each horizontal
    cell of side ``cell`` (default CELL_DIAMETERS mean outer diameters; cells centred
    on the centre); the height is the median of that surface over the cells whose
    centres lie within ``window`` (default WINDOW_DIAMETERS mean outer diameters) of the
    centre, empty cells counting as bare plate (0). The median ignores a grain perched
    on the surface and a hole between grains; the per-cell maximum reads the surface,
    not the mean of a column's grains. The slump is H_s = H0 − height.
    ``centre`` defaults to the deposit's mean horizontal position.
    """
    p, r = _deposit(pos, outer_radius, dimension, gap, mask)
    c = _centre(p, dimension, centre)
    d = 2.0 * float(r.mean())
    cell = CELL_DIAMETERS * d if cell is None else float(cell)
    window = WINDOW_DIAMETERS * d if window is None else float(window)
    k = int(math.floor(window / cell + 1e-9))
    cells, tops = _surface_cells(p, r, dimension, c, cell)
    if dimension == 2:
        wanted = np.arange(-k, k + 1)[:, None]
    else:
        gx, gy = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
        keep = gx**2 + gy**2 <= (window / cell) ** 2 + 1e-9
        wanted = np.c_[gx[keep], gy[keep]]
    lookup = {tuple(row): t for row, t in zip(cells.tolist(), tops)}
    heights = np.array([max(lookup.get(tuple(w), base_level) - base_level, 0.0) for w in wanted.tolist()])
    return float(np.median(heights))


def height_profile(pos, outer_radius, dimension: int, centre=None, bin_width: float | None = None, *,
                   cell: float | None = None, base_level: float = 0.0, gap: float | None = None,
                   mask=None) -> tuple[np.ndarray, np.ndarray]:
    """Final height profile of the deposit: (coordinate, height), both (B,) arrays in m.

    2D: bins of width ``bin_width`` (default CELL_DIAMETERS mean outer diameters)
    centred on x_c + k·bin_width across the deposit; coordinate = bin centre − x_c
    (signed); height = highest element top in the bin above ``base_level``, 0 where a
    bin is empty.
    3D: the surface is sampled per horizontal cell of side ``cell`` (default: the bin
    width) as in :func:`deposit_height`; coordinate = the middle of radial bins
    [j·w, (j+1)·w) from the centre; height = mean surface over the cells whose centres
    fall in the bin, empty cells inside the deposit's reach counting as 0 (NaN for a bin
    with no cell centre). ``centre`` defaults to the deposit's mean horizontal position.
    """
    p, r = _deposit(pos, outer_radius, dimension, gap, mask)
    c = _centre(p, dimension, centre)
    w = CELL_DIAMETERS * 2.0 * float(r.mean()) if bin_width is None else float(bin_width)
    if dimension == 2:
        cells, tops = _surface_cells(p, r, 2, c, w)
        k = np.arange(int(cells.min()), int(cells.max()) + 1)
        h = np.zeros(len(k))
        h[cells[:, 0] - k[0]] = np.maximum(tops - base_level, 0.0)
        return k * w, h
    cw = w if cell is None else float(cell)
    cells, tops = _surface_cells(p, r, 3, c, cw)
    reach = float(np.max(np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) + r))
    kmax = int(math.ceil(reach / cw))
    gx, gy = np.meshgrid(np.arange(-kmax, kmax + 1), np.arange(-kmax, kmax + 1), indexing="ij")
    grid = np.zeros(gx.shape)
    grid[cells[:, 0] + kmax, cells[:, 1] + kmax] = np.maximum(tops - base_level, 0.0)
    rad = np.hypot(gx, gy).ravel() * cw
    nbins = int(math.ceil(reach / w))
    j = np.floor(rad / w).astype(np.int64)
    inside = j < nbins
    sums = np.bincount(j[inside], weights=grid.ravel()[inside], minlength=nbins)
    counts = np.bincount(j[inside], minlength=nbins)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return (np.arange(nbins) + 0.5) * w, h
