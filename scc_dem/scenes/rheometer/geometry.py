"""The direct shear box: a lower half (floor and side walls up to the split plane), an upper
half (side walls above it, which move sideways) and a piston (a plane on top, which moves
vertically to hold the normal stress and sideways with the upper half, as the loading cap
of a laboratory shear box does). 2D: the x–z section (side walls are segments); 3D: a ring
(two cylinders, the cone-frustum wall with equal radii) — a circular shear box.

Before the split exists the sample is consolidated in a box of one piece
(``consolidation_walls``); the shear walls (``shear_walls``) then split it at the middle of
the consolidated height, so the shear plane is where the sample is.
"""
from __future__ import annotations

import math

import numpy as np

from ...walls import ConeFrustum, Plane, Segment, WallSet

UPPER = ("upper_box", "piston")     # the walls whose force on the sample is the shear force


class ShearBox:
    """Width ``width`` (m; 3D: ring diameter), wall height ``top`` (m) above the floor."""

    def __init__(self, dimension: int, width: float, top: float):
        self.dimension, self.width, self.top = dimension, float(width), float(top)

    def area(self, thickness: float | None) -> float:
        """Cross-section of the sample, m² (2D: width × disc thickness)."""
        if self.dimension == 3:
            return math.pi * self.width ** 2 / 4.0
        return self.width * float(thickness)

    def centre(self) -> tuple:
        return (0.5 * self.width,) if self.dimension == 2 else (0.5 * self.width, 0.5 * self.width)

    def inside(self, margin: float, top: float):
        """Mask function of the points at least ``margin`` inside the box, below top − margin."""
        w, dim = self.width, self.dimension

        def inside(p):
            z = p[:, -1]
            ok = (z >= margin) & (z <= top - margin)
            if dim == 2:
                return ok & (p[:, 0] >= margin) & (p[:, 0] <= w - margin)
            rho = np.hypot(p[:, 0] - 0.5 * w, p[:, 1] - 0.5 * w)
            return ok & (rho <= 0.5 * w - margin)
        return inside

    def bounds(self, top: float):
        if self.dimension == 2:
            return (0.0, 0.0), (self.width, top)
        return (0.0, 0.0, 0.0), (self.width, self.width, top)

    def _side(self, walls: WallSet, name: str, z0: float, z1: float) -> None:
        if self.dimension == 2:
            walls.add(name, Segment((0.0, z0), (0.0, z1)))
            walls.add(name, Segment((self.width, z0), (self.width, z1)))
        else:
            r = 0.5 * self.width
            walls.add(name, ConeFrustum(self.centre(), r, r, z0, z1 - z0))

    def _floor_and_piston(self, walls: WallSet, piston_z: float | None) -> None:
        """The floor, and the piston at ``piston_z`` unless it is None (the box loaded by
        gravity has no piston: the sample's surface is free)."""
        d = self.dimension
        up = (0.0,) * (d - 1) + (1.0,)
        down = (0.0,) * (d - 1) + (-1.0,)
        walls.add("floor", Plane((0.0,) * d, up))
        if piston_z is not None:
            walls.add("piston", Plane((0.0,) * (d - 1) + (piston_z,), down))

    def consolidation_walls(self, piston_z: float | None) -> WallSet:
        walls = WallSet(self.dimension)
        self._floor_and_piston(walls, piston_z)
        self._side(walls, "box", 0.0, self.top)
        return walls

    def shear_walls(self, split_z: float, piston_z: float | None, gap: float = 0.0) -> WallSet:
        """The split box: halves ``gap`` (m) apart at ``split_z``, as the rings of a
        laboratory shear box are set a little apart, so that no element is cut between the
        two rims (the gap is kept narrower than the smallest element). ``piston_z`` None: no
        piston (the gravity-loaded box)."""
        walls = WallSet(self.dimension)
        self._floor_and_piston(walls, piston_z)
        self._side(walls, "lower_box", 0.0, split_z - 0.5 * gap)
        self._side(walls, "upper_box", split_z + 0.5 * gap, self.top)
        return walls
