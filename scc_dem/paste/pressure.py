"""The paste's pressure: the share of the mixture's weight that the paste carries as a fluid.

Why. Fresh SCC is a saturated suspension: the grains sit in a paste that fills every void,
and under its own weight the mixture's hydrostatic pressure is carried by that paste, not by
grain-to-grain contacts; the contacts carry only the grains' buoyant weight (Terzaghi's
effective stress, σ' = σ − u). A DEM assembly whose contacts carry the whole weight has a
shear strength that grows with depth — about 0.1–0.3 × the contact pressure even when every
contact's own tangential strength is independent of its load (frictionless, repulsive
packings: Peyneau & Roux 2008; measured here with the rheometer scene, docs/rheometer.md) —
and spreads as a frictional pile whatever the paste's yield stress (docs/validation.md).
Moving the paste's share of the weight off the contacts and into a pressure field removes
that share of the pressure-dependent strength; what is left of the strength is the paste's.

Method (one code path for 2D and 3D; in 2D the grid has one cell along y):
- a grid of cubes (squares) of side ``cell`` over the elements' centres; a cell is *paste*
  when it holds an element's centre, or when it is a hole closed by paste on at least four
  of its six faces (three of four in 2D), or a void the outside air cannot reach (through
  faces no wall cuts): only faces to the outside air are free surface;
- the pressure head φ = p / (ρ_p g) (m) solves Laplace's equation over the paste cells — the
  quasi-static incompressible paste: ∇·u = 0 and inertia neglected give ∇²p = ρ ∇·g = 0 —
  with φ = 0 on a face to a cell that is not paste (the free surface, at atmospheric
  pressure) and, on a face a wall cuts, the hydrostatic flux ∂φ/∂z = −1 (the paste presses on
  a wall as at rest; nothing flows through it). Solved by successive over-relaxation, warm
  started from the previous field;
- each element whose centre is in a paste cell receives F = −β·m·g·∇φ (central differences,
  the same face rules), β the paste's share of the weight. At rest under a free surface
  φ = h − z, so F = β·m·g upwards: the contacts carry (1 − β) of the weight, and where the
  surface slopes the gradient pushes the mixture down the slope — the drive of a spreading
  yield-stress fluid (Roussel & Coussot 2005). At an open outlet φ falls to zero and the
  gradient drives the paste out, as a fluid drains.

Time integration: the field depends on where the mass is, which changes slowly against a
contact's period; it is re-solved every ``every_steps`` steps and applied as one kick
Δv = −β·g·∇φ·τ for the coming τ = every_steps·dt (operator splitting; the mass cancels).

The kernels take plain arrays; ``PastePressure`` is the operation a scene attaches.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..engine.operations import Operation

# wall kinds (walls.WALL_*; copied as literals so this module's kernels do not inline
# walls.py's — see _numba_cache: a kernel cache is invalidated by its own file only)
_PLANE, _SEGMENT, _CONE = 0, 1, 2

# face directions of a cell: −x, +x, −y, +y, −z, +z
_DX = (-1, 1, 0, 0, 0, 0)
_DY = (0, 0, -1, 1, 0, 0)
_DZ = (0, 0, 0, 0, -1, 1)


@njit(cache=True)
def centre_index_bounds(pos, cell):
    """Lowest and highest cell index of the element centres along x, y, z (y = 0 in 2D)."""
    n, dim = pos.shape
    lo = np.zeros(3, np.int64)
    hi = np.zeros(3, np.int64)
    for a in range(3):
        lo[a] = 1 << 60
        hi[a] = -(1 << 60)
    if dim == 2:
        lo[1] = 0
        hi[1] = 0
    for i in range(n):
        for a in range(dim):
            ax = a if dim == 3 else (0 if a == 0 else 2)
            k = int(math.floor(pos[i, a] / cell))
            if k < lo[ax]:
                lo[ax] = k
            if k > hi[ax]:
                hi[ax] = k
    return lo, hi


@njit(cache=True)
def _cell_of(pos, i, dim, cell, lo, shape):
    """Grid index (ix, iy, iz) of element i's centre, or (-1, -1, -1) outside the grid."""
    ix = int(math.floor(pos[i, 0] / cell)) - lo[0]
    if dim == 3:
        iy = int(math.floor(pos[i, 1] / cell)) - lo[1]
        iz = int(math.floor(pos[i, 2] / cell)) - lo[2]
    else:
        iy = 0
        iz = int(math.floor(pos[i, 1] / cell)) - lo[2]
    if ix < 0 or iy < 0 or iz < 0 or ix >= shape[0] or iy >= shape[1] or iz >= shape[2]:
        return -1, -1, -1
    return ix, iy, iz


@njit(cache=True)
def mark_paste(pos, cell, lo, shape):
    """uint8 grid: 1 where a cell holds an element centre or is a closed hole (see module)."""
    n, dim = pos.shape
    nx, ny, nz = shape[0], shape[1], shape[2]
    held = np.zeros((nx, ny, nz), np.uint8)
    for i in range(n):
        ix, iy, iz = _cell_of(pos, i, dim, cell, lo, shape)
        if ix >= 0:
            held[ix, iy, iz] = 1
    out = held.copy()
    need = 4 if dim == 3 else 3
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                if held[ix, iy, iz]:
                    continue
                c = 0
                for d in range(6):
                    if dim == 2 and (d == 2 or d == 3):
                        continue
                    jx, jy, jz = ix + _DX[d], iy + _DY[d], iz + _DZ[d]
                    if 0 <= jx < nx and 0 <= jy < ny and 0 <= jz < nz and held[jx, jy, jz]:
                        c += 1
                if c >= need:
                    out[ix, iy, iz] = 1
    return out


@njit(cache=True, inline="always")
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
    """Whether segment AB meets segment CD (touching counts)."""
    d1 = _orient(cx, cy, dx, dy, ax, ay)
    d2 = _orient(cx, cy, dx, dy, bx, by)
    d3 = _orient(ax, ay, bx, by, cx, cy)
    d4 = _orient(ax, ay, bx, by, dx, dy)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and \
            ((d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)):
        return True
    # collinear or touching at an end: within the bounding boxes
    for (o, px, py, qx, qy, rx, ry) in ((d1, cx, cy, dx, dy, ax, ay), (d2, cx, cy, dx, dy, bx, by),
                                        (d3, ax, ay, bx, by, cx, cy), (d4, ax, ay, bx, by, dx, dy)):
        if o == 0.0 and min(px, qx) <= rx <= max(px, qx) and min(py, qy) <= ry <= max(py, qy):
            return True
    return False


@njit(cache=True, inline="always")
def _wall_cuts(wt, g0, g1, g2, g3, g4, g5, ox, oy, oz, ax, ay, az, bx, by, bz):
    """Whether the wall (kind wt, geometry row g0 … g5, displacement o) cuts the segment
    A→B. (The row's numbers, not the row: an array view made per face in ``wall_faces``'
    inner loop costs reference counting.)"""
    if wt == _PLANE:
        da = (ax - ox - g0) * g3 + (ay - oy - g1) * g4 + (az - oz - g2) * g5
        db = (bx - ox - g0) * g3 + (by - oy - g1) * g4 + (bz - oz - g2) * g5
        return (da < 0.0) != (db < 0.0) or da < 0.0
    if wt == _SEGMENT:
        return _segments_cross(ax - ox, az - oz, bx - ox, bz - oz, g0, g1, g2, g3)
    # cone: in the meridian plane (ρ, z) about the axis through (g0, g1) + offset
    cx, cy = g0 + ox, g1 + oy
    ra = math.sqrt((ax - cx) ** 2 + (ay - cy) ** 2)
    rb = math.sqrt((bx - cx) ** 2 + (by - cy) ** 2)
    return _segments_cross(ra, az - oz, rb, bz - oz, g2, g3, g4, g5)


@njit(cache=True)
def _wall_bounds(w_type, w_geom):
    """Per wall, a box outside which it cuts no segment (for the cull in ``wall_faces``):
    rows (x_lo, x_hi, z_lo, z_hi, r²_lo, r²_hi) in the coordinates ``_wall_cuts`` compares —
    a segment wall's x and z less its offset, a cone's z less its offset and its squared
    distance from the axis; a plane has no bounds (its own test is as cheap as a cull)."""
    nw = w_type.shape[0]
    b = np.empty((nw, 6))
    for w in range(nw):
        g = w_geom[w]
        b[w, 0], b[w, 1] = -np.inf, np.inf
        b[w, 2], b[w, 3] = -np.inf, np.inf
        b[w, 4], b[w, 5] = -np.inf, np.inf
        if w_type[w] == _SEGMENT:
            b[w, 0], b[w, 1] = min(g[0], g[2]), max(g[0], g[2])
            b[w, 2], b[w, 3] = min(g[1], g[3]), max(g[1], g[3])
        elif w_type[w] == _CONE:
            b[w, 2], b[w, 3] = min(g[3], g[5]), max(g[3], g[5])
            r_lo, r_hi = min(g[2], g[4]), max(g[2], g[4])
            # squared radii with a relative margin: the cull compares squares where the
            # test compares square roots, so it only skips what is clearly apart
            b[w, 4] = r_lo * r_lo * (1.0 - 1e-9) if r_lo > 0.0 else -np.inf
            b[w, 5] = r_hi * r_hi * (1.0 + 1e-9)
    return b


@njit(cache=True, inline="always")
def _culled(wt, x_lo, x_hi, z_lo, z_hi, r2_lo, r2_hi, ox, oz, cx, cy, ax, ay, az, bx, by, bz):
    """True when segment A→B lies clearly outside a wall's bounds (``_wall_bounds``: x, z
    and squared radius; scalars, no array view in the inner loop), so that ``_wall_cuts``
    would return False: a strict separation, touching is tested."""
    if wt == _PLANE:
        return False
    za, zb = az - oz, bz - oz
    if max(za, zb) < z_lo or min(za, zb) > z_hi:
        return True
    if wt == _SEGMENT:
        xa, xb = ax - ox, bx - ox
        return max(xa, xb) < x_lo or min(xa, xb) > x_hi
    ra2 = (ax - cx) ** 2 + (ay - cy) ** 2
    rb2 = (bx - cx) ** 2 + (by - cy) ** 2
    return max(ra2, rb2) < r2_lo or min(ra2, rb2) > r2_hi


@njit(cache=True)
def wall_faces(paste, cell, lo, dim, w_type, w_geom, w_offset, w_active, cull=True):
    """uint8 grid of bit masks: bit d set when an active wall cuts the segment from a
    cell's centre to its neighbour's across face d (−x, +x, −y, +y, −z, +z); every cell (the
    void search needs the walls between empty cells too).

    With ``cull`` a segment wall or a cone is tested only where the face's segment reaches
    its bounding box (``_culled``): the full test of every face against a cone, whose offset
    changes at every re-solve while the cone is lifted, was 10 % of a 3D slump's step time;
    the result is the same (``cull=False`` is the reference the tests hold it to)."""
    nx, ny, nz = paste.shape
    mask = np.zeros((nx, ny, nz), np.uint8)
    nw = w_type.shape[0]
    bounds = _wall_bounds(w_type, w_geom)
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                ax = (lo[0] + ix + 0.5) * cell
                ay = (lo[1] + iy + 0.5) * cell if dim == 3 else 0.0
                az = (lo[2] + iz + 0.5) * cell
                m = 0
                for d in range(6):
                    if dim == 2 and (d == 2 or d == 3):
                        continue
                    bx = ax + cell * _DX[d]
                    by = ay + cell * _DY[d]
                    bz = az + cell * _DZ[d]
                    for w in range(nw):
                        if not w_active[w]:
                            continue
                        if cull and _culled(w_type[w], bounds[w, 0], bounds[w, 1], bounds[w, 2],
                                            bounds[w, 3], bounds[w, 4], bounds[w, 5],
                                            w_offset[w, 0], w_offset[w, 2],
                                            w_geom[w, 0] + w_offset[w, 0],
                                            w_geom[w, 1] + w_offset[w, 1],
                                            ax, ay, az, bx, by, bz):
                            continue
                        if _wall_cuts(w_type[w], w_geom[w, 0], w_geom[w, 1], w_geom[w, 2],
                                      w_geom[w, 3], w_geom[w, 4], w_geom[w, 5], w_offset[w, 0],
                                      w_offset[w, 1], w_offset[w, 2], ax, ay, az, bx, by, bz):
                            m |= 1 << d
                            break
                mask[ix, iy, iz] = m
    return mask


@njit(cache=True)
def fill_enclosed_voids(paste, mask, dim):
    """Mark as paste every empty cell that the outside air cannot reach (a void inside the
    mass, or one closed off by a wall): only faces to the outside air are a free surface.
    A void left empty would be a pressure sink inside the paste, its neighbours pushed into
    it by gradients many times g (a dilating column then rose on itself). The air is every
    empty cell connected to the grid's boundary layer through faces no wall cuts (the grid
    is padded by one cell, so the boundary layer is outside the mass). Returns how many
    cells were filled."""
    nx, ny, nz = paste.shape
    air = np.zeros((nx, ny, nz), np.uint8)
    stack = np.empty(nx * ny * nz, np.int64)
    top = 0
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                edge = ix == 0 or ix == nx - 1 or iz == 0 or iz == nz - 1 or \
                    (dim == 3 and (iy == 0 or iy == ny - 1))
                if edge and not paste[ix, iy, iz]:
                    air[ix, iy, iz] = 1
                    stack[top] = (ix * ny + iy) * nz + iz
                    top += 1
    while top > 0:
        top -= 1
        f = stack[top]
        ix = f // (ny * nz)
        iy = (f // nz) % ny
        iz = f % nz
        for d in range(6):
            if dim == 2 and (d == 2 or d == 3):
                continue
            if mask[ix, iy, iz] & (1 << d):
                continue
            jx, jy, jz = ix + _DX[d], iy + _DY[d], iz + _DZ[d]
            if 0 <= jx < nx and 0 <= jy < ny and 0 <= jz < nz and not paste[jx, jy, jz] \
                    and not air[jx, jy, jz]:
                air[jx, jy, jz] = 1
                stack[top] = (jx * ny + jy) * nz + jz
                top += 1
    filled = 0
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                if not paste[ix, iy, iz] and not air[ix, iy, iz]:
                    paste[ix, iy, iz] = 1
                    filled += 1
    return filled


@njit(cache=True, inline="always")
def _neighbour_head(paste, mask, head, ix, iy, iz, d, cell):
    """(value, kind) across face d: kind 0 paste neighbour, 1 wall (the hydrostatic ghost
    φ_k − e_z·c), 2 free surface (the ghost −φ_k, so that φ = 0 on the face)."""
    nx, ny, nz = paste.shape
    if mask[ix, iy, iz] & (1 << d):
        ez = 1.0 if d == 5 else (-1.0 if d == 4 else 0.0)
        return head[ix, iy, iz] - ez * cell, 1
    jx, jy, jz = ix + _DX[d], iy + _DY[d], iz + _DZ[d]
    if 0 <= jx < nx and 0 <= jy < ny and 0 <= jz < nz and paste[jx, jy, jz]:
        return head[jx, jy, jz], 0
    return -head[ix, iy, iz], 2


@njit(cache=True)
def _stencil(paste, mask, cell, dim):
    """The paste cells as a compact list: their flat grid index, each face's neighbour (its
    place in the list, −1 for none), the constant the wall faces add (Σ −e_z·c) and the
    diagonal weight (paste faces + 2 × free-surface faces) of the discrete Laplacian."""
    nx, ny, nz = paste.shape
    place = -np.ones(nx * ny * nz, np.int64)
    count = 0
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                if paste[ix, iy, iz]:
                    place[(ix * ny + iy) * nz + iz] = count
                    count += 1
    flat = np.empty(count, np.int64)
    nbr = -np.ones((count, 6), np.int64)
    const = np.zeros(count)
    diag = np.zeros(count)
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                f = (ix * ny + iy) * nz + iz
                p = place[f]
                if p < 0:
                    continue
                flat[p] = f
                for d in range(6):
                    if dim == 2 and (d == 2 or d == 3):
                        continue
                    if mask[ix, iy, iz] & (1 << d):
                        const[p] -= _DZ[d] * cell
                        continue
                    jx, jy, jz = ix + _DX[d], iy + _DY[d], iz + _DZ[d]
                    if 0 <= jx < nx and 0 <= jy < ny and 0 <= jz < nz and paste[jx, jy, jz]:
                        nbr[p, d] = place[(jx * ny + jy) * nz + jz]
                        diag[p] += 1.0
                    else:
                        diag[p] += 2.0
    return flat, nbr, const, diag


@njit(cache=True)
def solve_head(paste, mask, head, cell, dim, sweeps, omega):
    """``sweeps`` SOR sweeps of the discrete Laplace equation for the head φ (m) over the
    paste cells, in place (warm start: ``head`` as given); φ = 0 elsewhere. Returns the
    largest change of the last sweep, m."""
    flat, nbr, const, diag = _stencil(paste, mask, cell, dim)
    return sweep_head(flat, nbr, const, diag, head, sweeps, omega)


@njit(cache=True)
def sweep_head(flat, nbr, const, diag, head, sweeps, omega):
    """``solve_head`` on a stencil already built (``_stencil``: it depends only on the paste
    cells and the faces, which a field at rest keeps from one solve to the next)."""
    h = head.ravel()
    n = flat.shape[0]
    hc = np.empty(n)
    for p in range(n):
        hc[p] = h[flat[p]]
    change = 0.0
    for _ in range(sweeps):
        change = 0.0
        for p in range(n):
            if diag[p] == 0.0:
                new = 0.0
            else:
                s = const[p]
                for d in range(6):
                    q = nbr[p, d]
                    if q >= 0:
                        s += hc[q]
                new = s / diag[p]
            old = hc[p]
            val = old + omega * (new - old)
            hc[p] = val
            if abs(val - old) > change:
                change = abs(val - old)
    h[:] = 0.0
    for p in range(n):
        h[flat[p]] = hc[p]
    return change


@njit(cache=True)
def head_gradient(paste, mask, head, ix, iy, iz, cell, dim):
    """∇φ at a paste cell by central differences with the face rules (dimensionless)."""
    gy = 0.0
    p, _ = _neighbour_head(paste, mask, head, ix, iy, iz, 1, cell)
    m, _ = _neighbour_head(paste, mask, head, ix, iy, iz, 0, cell)
    gx = (p - m) / (2.0 * cell)
    if dim == 3:
        p, _ = _neighbour_head(paste, mask, head, ix, iy, iz, 3, cell)
        m, _ = _neighbour_head(paste, mask, head, ix, iy, iz, 2, cell)
        gy = (p - m) / (2.0 * cell)
    p, _ = _neighbour_head(paste, mask, head, ix, iy, iz, 5, cell)
    m, _ = _neighbour_head(paste, mask, head, ix, iy, iz, 4, cell)
    gz = (p - m) / (2.0 * cell)
    return gx, gy, gz


@njit(cache=True)
def pressure_kick(pos, vel, paste, mask, head, cell, lo, dv_per_grad):
    """v −= dv_per_grad·∇φ for every element whose centre is in a paste cell
    (dv_per_grad = β·g·τ, m/s). The gradient is taken once per cell. Returns how many
    elements were kicked."""
    n, dim = pos.shape
    nx, ny, nz = paste.shape
    shape = np.array(paste.shape, np.int64)
    grad = np.zeros((nx, ny, nz, 3))
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                if paste[ix, iy, iz]:
                    gx, gy, gz = head_gradient(paste, mask, head, ix, iy, iz, cell, dim)
                    grad[ix, iy, iz, 0] = dv_per_grad * gx
                    grad[ix, iy, iz, 1] = dv_per_grad * gy
                    grad[ix, iy, iz, 2] = dv_per_grad * gz
    kicked = 0
    for i in range(n):
        ix, iy, iz = _cell_of(pos, i, dim, cell, lo, shape)
        if ix < 0 or not paste[ix, iy, iz]:
            continue
        vel[i, 0] -= grad[ix, iy, iz, 0]
        if dim == 3:
            vel[i, 1] -= grad[ix, iy, iz, 1]
            vel[i, 2] -= grad[ix, iy, iz, 2]
        else:
            vel[i, 1] -= grad[ix, iy, iz, 2]
        kicked += 1
    return kicked


def element_forces(pos, paste, mask, head, cell, lo, share_g, mass):
    """The pressure force on each element, N (for tests and diagnostics): −β·m·g·∇φ."""
    vel = np.zeros_like(pos)
    pressure_kick(pos, vel, paste, mask, head, cell, np.asarray(lo, np.int64), share_g)
    return vel * mass[:, None]


class PastePressure(Operation):
    """Attach to a Simulation: the paste carries ``share`` of the weight as a pressure field
    (module docstring). ``cell`` (m) is the grid's side; ``every_steps`` how often the field
    is re-solved and applied; ``sweeps`` the SOR sweeps per re-solve after the first
    (``first_sweeps``)."""

    name = "paste_pressure"
    MODIFIES_STATE = True

    def __init__(self, share: float, cell: float, every_steps: int = 10, sweeps: int = 20,
                 first_sweeps: int = 400, omega: float = 1.8):
        if not 0.0 <= share < 1.0:
            raise ValueError(f"paste pressure share must be in [0, 1), got {share}")
        if cell <= 0.0:
            raise ValueError("paste pressure cell must be positive")
        self.share = float(share)
        self.cell = float(cell)
        self.every = max(1, int(every_steps))
        self.sweeps = int(sweeps)
        self.first_sweeps = int(first_sweeps)
        self.omega = float(omega)
        self.lo = np.zeros(3, np.int64)
        self.head = np.zeros((0, 0, 0))
        self.paste = np.zeros((0, 0, 0), np.uint8)
        self.mask = np.zeros((0, 0, 0), np.uint8)
        self.solves = 0
        self.last_change = 0.0
        self.voids_filled = 0
        self._sim = None
        self._faces_key = None
        self._faces = np.zeros((0, 0, 0), np.uint8)
        self._marked = None                 # the paste cells the last void search started from
        self._stencil = None                # the solve's stencil of those cells (``_stencil``)

    def attach(self, sim) -> None:
        g = np.asarray(sim.gravity3, float)
        if g[0] != 0.0 or g[1] != 0.0 or g[2] > 0.0:
            raise ValueError("the paste pressure needs gravity along −z")
        self._g = float(-g[2])
        self._sim = sim
        sim.attach(self._apply, every_steps=self.every)

    # ---- the field ----
    def update(self, sim) -> None:
        """Re-grid the paste cells, find the wall faces, re-solve the head."""
        s = sim.state
        if s.n == 0:
            self.head = np.zeros((0, 0, 0))
            return
        lo, hi = centre_index_bounds(s.position, self.cell)
        # one cell of air around the mass (in 2D not along y): the void search starts there
        pad = np.array([1, 1 if s.dimension == 3 else 0, 1], np.int64)
        lo, hi = lo - pad, hi + pad
        shape = hi - lo + 1
        head = np.zeros(tuple(int(v) for v in shape))
        if self.head.size:                              # warm start: carry the overlap over
            a = np.maximum(lo, self.lo)
            b = np.minimum(hi, self.lo + np.array(self.head.shape) - 1)
            if np.all(b >= a):
                dst = tuple(slice(int(a[k] - lo[k]), int(b[k] - lo[k] + 1)) for k in range(3))
                src = tuple(slice(int(a[k] - self.lo[k]), int(b[k] - self.lo[k] + 1)) for k in range(3))
                head[dst] = self.head[src]
        self.lo = lo
        marked = mark_paste(s.position, self.cell, lo, shape)
        w = sim.walls
        if len(w):
            wt, wg, wo, wa = w.type, w.geom, w.offset, w.active
        else:
            wt, wg, wo, wa = (np.zeros(0, np.int64), np.zeros((0, 6)), np.zeros((0, 3)),
                              np.zeros(0, np.uint8))
        # the wall-cut faces depend only on the grid's placement and the walls: between two
        # solves these mostly stay put (a static plate, a cone at rest), and the test of
        # every face against every wall was a fifth of a 3D slump's step time
        key = (tuple(int(v) for v in lo), tuple(int(v) for v in shape), s.dimension,
               wt.tobytes(), wg.tobytes(), wo.tobytes(), wa.tobytes())
        if key != self._faces_key:
            self._faces = wall_faces(marked, self.cell, lo, s.dimension, wt, wg, wo, wa)
            self._faces_key = key
            self._marked = None
        self.mask = self._faces             # read-only below
        # the void search's answer depends only on the paste cells and the faces: where
        # neither changed since the last solve (a deposit at rest, a funnel before its gate),
        # it is the last one (a flood fill of the whole grid at every solve was a third of
        # the field's cost in a 3D slump)
        if self._marked is None or not np.array_equal(marked, self._marked):
            self._marked = marked.copy()
            self.voids_filled = int(fill_enclosed_voids(marked, self.mask, s.dimension))
            self.paste = marked             # read-only below, as the mask
            self._stencil = _stencil(self.paste, self.mask, self.cell, s.dimension)
        sweeps = self.first_sweeps if self.solves == 0 else self.sweeps
        self.last_change = float(sweep_head(*self._stencil, head, sweeps, self.omega))
        self.head = head
        self.solves += 1

    def _apply(self, snap) -> None:
        sim = self._sim
        if self.share == 0.0 or self._g == 0.0:
            return
        self.update(sim)
        if self.head.size:
            pressure_kick(sim.state.position, sim.state.velocity, self.paste, self.mask,
                          self.head, self.cell, self.lo, self.share * self._g * self.every * sim.dt)

    # ---- checkpoints ----
    def state_dict(self) -> dict:
        return {"lo": [int(v) for v in self.lo], "shape": list(self.head.shape),
                "head": self.head.ravel().tolist(), "solves": int(self.solves)}

    def load_state_dict(self, state: dict) -> None:
        self.lo = np.asarray(state["lo"], np.int64)
        self.head = np.asarray(state["head"], float).reshape(tuple(state["shape"]))
        self.solves = int(state["solves"])
