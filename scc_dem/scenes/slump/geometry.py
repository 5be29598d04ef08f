"""The slump test's apparatus: the Abrams cone on the base plate, the hopper above it when
the fill needs one, and how the cone is filled.

Walls: the base plate (the plane z = 0, infinite: the spread is measured, and the result
says whether the deposit ran off a plate of ``base_plate_size_mm``), the Abrams cone (a
frustum on the plate, axis x = 0 [y = 0]; in 2D its plane section, two segments) and, when
the lattice of outer diameters does not hold the mix's element count inside the cone, a
hopper on top of it (a vertical cylinder — two vertical segments in 2D — of the cone's top
radius) that extends the filling region upward.

Filling, without compaction: the cone's volume (2D: its plane section times the disc
thickness) holds ``element_count`` elements of the mix, cores drawn from the case's
grading with the paste layer of ``sccdem mix``; they are placed on a jittered lattice in
the cone (and hopper), bottom up (``filling.fill_container``).
"""
from __future__ import annotations

import math

import numpy as np

from ...case import Case
from ...walls import ConeFrustum, Plane, Segment, WallSet
from ..common import element_count, sample_elements
from ..filling import fill_container

#: The filling lattice (filling.lattice_sites).
LATTICE = "close"
#: Core area (2D) / volume (3D) fraction of the settled fill, for its expected height: measured
#: with the placeholder bond (α = 1) at coarse_grain 4 (2D: 0.76) and 8 (3D: 0.53).
SETTLED_CORE_PACKING = {2: 0.76, 3: 0.53}


class ConeGeometry:
    """The cone (and hopper) of a case, in SI units, with the axis at x = 0 (y = 0)."""

    def __init__(self, case: Case):
        t = case.test
        self.dimension = case.simulation.dimension
        self.bottom_radius = 0.5 * t.si("cone_bottom_diameter_mm")
        self.top_radius = 0.5 * t.si("cone_top_diameter_mm")
        self.height = t.si("cone_height_mm")
        self.centre = (0.0,) * (self.dimension - 1)

    @property
    def measure(self) -> float:
        """The cone's volume, m³ (3D), or its plane-section area, m² (2D)."""
        r0, r1, h = self.bottom_radius, self.top_radius, self.height
        if self.dimension == 3:
            return math.pi * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)
        return (r0 + r1) * h

    def radius_at(self, z):
        """Inner radius of the cone at height z, m (the top radius above the cone: hopper)."""
        r0, r1, h = self.bottom_radius, self.top_radius, self.height
        return np.where(z < h, r0 - (r0 - r1) * np.clip(z, 0.0, h) / h, r1)

    def inside(self, margin: float, top: float):
        """``inside(points) -> mask`` of the points at least ``margin`` from the plate, the
        cone's (slanted) wall and the hopper's (vertical) wall, and below ``top − margin``."""
        r0, r1, h = self.bottom_radius, self.top_radius, self.height
        cos_wall = h / math.hypot(h, r0 - r1)   # perpendicular distance to the slanted wall

        def inside(p):
            z = p[:, -1]
            rho = np.abs(p[:, 0]) if self.dimension == 2 else np.hypot(p[:, 0], p[:, 1])
            in_cone = (z <= h) & ((self.radius_at(z) - rho) * cos_wall >= margin)
            in_hopper = (z > h) & (r1 - rho >= margin)
            return (z >= margin) & (z <= top - margin) & (in_cone | in_hopper)
        return inside

    def bounds(self, top: float):
        """The box around the cone (and hopper) up to ``top``: (lo, hi), m."""
        dim = self.dimension
        return ((-self.bottom_radius,) * (dim - 1) + (0.0,),
                (self.bottom_radius,) * (dim - 1) + (top,))

    def hopper_section(self, margin: float) -> float:
        """Cross-section of the hopper's filling region, ``margin`` in from its wall."""
        if self.dimension == 2:
            return 2.0 * (self.top_radius - margin)
        return math.pi * (self.top_radius - margin) ** 2

    def walls(self, hopper_top: float) -> WallSet:
        walls = WallSet(self.dimension)
        up = (0.0, 1.0) if self.dimension == 2 else (0.0, 0.0, 1.0)
        walls.add("base_plate", Plane((0.0,) * self.dimension, up))
        walls.add("cone", ConeFrustum(self.centre, self.bottom_radius, self.top_radius, 0.0,
                                      self.height))
        if hopper_top > self.height:
            r1, h = self.top_radius, self.height
            if self.dimension == 2:
                walls.add("hopper", Segment((-r1, h), (-r1, hopper_top)))
                walls.add("hopper", Segment((r1, h), (r1, hopper_top)))
            else:
                walls.add("hopper", ConeFrustum(self.centre, r1, r1, h, hopper_top - h))
        return walls


def fill(case: Case, geom: ConeGeometry, rng: np.random.Generator, overfill: float = 1.0):
    """Elements of the mix for ``overfill`` × the cone's volume and their lattice positions in
    the cone, extended upward by a hopper as far as needed. Returns (elements, positions,
    hopper top in m; equal to the cone height when no hopper is needed)."""
    n = int(round(overfill * element_count(case, geom.measure)))
    elements = sample_elements(case, n, rng)
    positions, top = fill_container(geom, elements, rng, geom.dimension, LATTICE)
    return elements, positions, top


def settled_height_estimate(geom: ConeGeometry, elements) -> float:
    """Height the settled fill is expected to reach, m, for the grain-stiffness rule: the cone
    height, or more when the cores at a loose random packing (``SETTLED_CORE_PACKING``) need
    more than the cone's volume — the rest then stands in the hopper. Only the settled sample
    loads the contacts statically; the taller lattice column falls freely into the cone."""
    dim = geom.dimension
    r = elements.radius
    core = float(np.sum(np.pi * r**2 if dim == 2 else 4.0 / 3.0 * np.pi * r**3))
    needed = core / SETTLED_CORE_PACKING[dim]
    if needed <= geom.measure:
        return geom.height
    section = 2.0 * geom.top_radius if dim == 2 else math.pi * geom.top_radius**2
    return geom.height + (needed - geom.measure) / section
