"""Walls the scenes need: infinite plane, segment (2D; a strip infinite along y in 3D), the inner
surface of a cone frustum (3D; two segments in 2D), and any of them as a removable gate.

Walls use the same contact laws as grains, with the wall as a grain of infinite radius and
mass (R* = R_i, h = δ_i). They translate on a schedule (``WallSet.move``) and can be removed
(``WallSet.remove``). Geometry is packed into arrays once for the kernels; the layout per wall
type is fixed by the ``G_*`` index constants below, so no kernel reads a magic position.

Coordinates inside the kernels are always (x, y, z) scalars; a 2D state (x, z) has y = 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

WALL_PLANE = 0      # point (G0..G2), unit normal into the domain (G3..G5); one-sided
WALL_SEGMENT = 1    # end points (x_a, z_a) = (G0, G1), (x_b, z_b) = (G2, G3); two-sided
WALL_CONE = 2       # axis through (x, y) = (G0, G1), vertical; meridian segment
                    # (ρ_a, z_a) = (G2, G3) to (ρ_b, z_b) = (G4, G5); two-sided
N_GEOM = 6


@dataclass
class Plane:
    """Infinite plane through ``point`` with unit ``normal`` pointing into the domain (m)."""
    point: tuple
    normal: tuple


@dataclass
class Segment:
    """Segment from ``a`` = (x, z) to ``b`` = (x, z) in the vertical plane, m. In 3D a strip
    infinite along y (the funnel faces, closed in y by planes)."""
    a: tuple
    b: tuple


@dataclass
class ConeFrustum:
    """Inner surface of a cone frustum with a vertical axis through ``centre`` (x[, y]), m:
    radius ``bottom_radius`` at height ``bottom_z`` to ``top_radius`` at ``bottom_z + height``.
    In 2D it is the plane section: two segments at x = centre ± r(z)."""
    centre: tuple
    bottom_radius: float
    top_radius: float
    bottom_z: float
    height: float


@dataclass
class WallSet:
    """Named walls packed into kernel arrays; a name may stand for several primitives (a 2D
    cone is two segments), so that moving or removing it acts on all of them."""
    dimension: int
    names: list = field(default_factory=list)     # one per primitive
    kinds: list = field(default_factory=list)

    def __post_init__(self):
        self.version = 0      # bumped by add/move/remove: the engine rebuilds its wall lists
        self.type = np.zeros(0, np.int64)
        self.geom = np.zeros((0, N_GEOM))
        self.offset = np.zeros((0, 3))
        self.velocity = np.zeros((0, 3))
        self.active = np.zeros(0, np.uint8)

    def add(self, name: str, wall) -> "WallSet":
        prims = _primitives(wall, self.dimension)
        for t, g in prims:
            self.names.append(name)
            self.kinds.append(type(wall).__name__)
            self.type = np.append(self.type, t)
            self.geom = np.vstack([self.geom, np.asarray(g, float)[None, :]])
            self.offset = np.vstack([self.offset, np.zeros((1, 3))])
            self.velocity = np.vstack([self.velocity, np.zeros((1, 3))])
            self.active = np.append(self.active, np.uint8(1))
        self.version += 1
        return self

    def _index(self, name):
        idx = [k for k, n in enumerate(self.names) if n == name]
        if not idx:
            raise KeyError(f"no wall named {name!r} (walls: {sorted(set(self.names))})")
        return idx

    def move(self, name: str, velocity) -> None:
        """Set the translation velocity (m/s; (vx, vz) in 2D or (vx, vy, vz) in 3D)."""
        v = _to3(velocity, self.dimension)
        for k in self._index(name):
            self.velocity[k] = v
        self.version += 1

    def remove(self, name: str) -> None:
        for k in self._index(name):
            self.active[k] = 0
            self.velocity[k] = 0.0
        self.version += 1

    def displacement(self, name: str) -> np.ndarray:
        """How far the wall has moved since it was added, m (x, y, z)."""
        return self.offset[self._index(name)[0]].copy()

    def is_active(self, name: str) -> bool:
        return bool(self.active[self._index(name)[0]])

    def __len__(self):
        return len(self.names)


def _to3(v, dim):
    v = np.asarray(v, float)
    if dim == 2:
        return np.array([v[0], 0.0, v[1]])
    return v.astype(float).copy()


def _primitives(wall, dim):
    if isinstance(wall, Plane):
        p, n = _to3(wall.point, dim), _to3(wall.normal, dim)
        n = n / np.linalg.norm(n)
        return [(WALL_PLANE, [p[0], p[1], p[2], n[0], n[1], n[2]])]
    if isinstance(wall, Segment):
        return [(WALL_SEGMENT, [wall.a[0], wall.a[1], wall.b[0], wall.b[1], 0.0, 0.0])]
    if isinstance(wall, ConeFrustum):
        z0, z1 = wall.bottom_z, wall.bottom_z + wall.height
        if dim == 2:
            cx = wall.centre[0]
            return [
                (WALL_SEGMENT, [cx - wall.bottom_radius, z0, cx - wall.top_radius, z1, 0.0, 0.0]),
                (WALL_SEGMENT, [cx + wall.bottom_radius, z0, cx + wall.top_radius, z1, 0.0, 0.0]),
            ]
        return [(WALL_CONE, [wall.centre[0], wall.centre[1], wall.bottom_radius, z0,
                             wall.top_radius, z1])]
    raise TypeError(f"unknown wall type {type(wall).__name__}")


def segment_distance(x, z, a, b):
    """Distance from the points (x, z) (arrays, m) to the segment from ``a`` = (x, z) to
    ``b`` in the x–z plane, m: the array form of ``_segment_closest`` (the kernels' scalar
    one), for a scene's geometry (which lattice sites keep clear of a wall)."""
    ex, ez = b[0] - a[0], b[1] - a[1]
    t = np.clip(((x - a[0]) * ex + (z - a[1]) * ez) / (ex * ex + ez * ez), 0.0, 1.0)
    return np.hypot(x - (a[0] + t * ex), z - (a[1] + t * ez))


@njit(cache=True, inline="always")
def _segment_closest(px, pz, ax, az, bx, bz):
    """Vector from the closest point of segment ab to p, in a plane (``segment_distance``
    is its array form)."""
    ex, ez = bx - ax, bz - az
    l2 = ex * ex + ez * ez
    t = 0.0
    if l2 > 0.0:
        t = ((px - ax) * ex + (pz - az) * ez) / l2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    return px - (ax + t * ex), pz - (az + t * ez)


@njit(cache=True, inline="always")
def wall_distance(wtype, g0, g1, g2, g3, g4, g5, ox, oy, oz, x, y, z):
    """Distance from a point to the wall surface, m, and the unit normal from wall to point.

    g0..g5: the wall's geometry row (scalars: an array argument to a helper in the hot loop
    costs reference counting, measured several times slower); (ox, oy, oz): its current
    displacement. For a one-sided plane the distance is signed (negative behind the plane)."""
    x -= ox
    y -= oy
    z -= oz
    if wtype == WALL_PLANE:
        nx, ny, nz = g3, g4, g5
        d = (x - g0) * nx + (y - g1) * ny + (z - g2) * nz
        return d, nx, ny, nz
    if wtype == WALL_SEGMENT:
        dx, dz = _segment_closest(x, z, g0, g1, g2, g3)
        d = math.sqrt(dx * dx + dz * dz)
        if d > 0.0:
            return d, dx / d, 0.0, dz / d
        return 0.0, 0.0, 0.0, 1.0
    # cone: work in the meridian plane (ρ, z)
    rx, ry = x - g0, y - g1
    rho = math.sqrt(rx * rx + ry * ry)
    dr, dz = _segment_closest(rho, z, g2, g3, g4, g5)
    d = math.sqrt(dr * dr + dz * dz)
    if rho > 0.0:
        ex, ey = rx / rho, ry / rho
    else:
        ex, ey = 1.0, 0.0
    if d > 0.0:
        return d, dr / d * ex, dr / d * ey, dz / d
    return 0.0, -ex, -ey, 0.0
