"""The V-funnel (EN 12350-9) and how it is filled.

Geometry (docs/vfunnel.md), centred on x = 0 with the gate level z = 0 at the bottom of the
outlet: the outlet walls are the vertical segments x = ±w_o/2 from z = 0 up to the outlet
height h_o; the taper walls run from (±w_o/2, h_o) to (±w_top/2, h_o + h_t); the gate is the
plane z = 0 under the outlet. In 3D the segments are strips infinite along y and the funnel
is closed by the planes y = 0 and y = depth. When the lattice of outer diameters does not
hold the mix's element count inside the funnel, a hopper (vertical walls x = ±w_top/2 above
the top) extends the filling region upward, as in the slump scene; it stays in place.

Filling, without compaction: the funnel's volume up to ``fill_height_mm`` (2D: its plane
section times the disc thickness) holds ``element_count`` elements of the mix; they are
placed on a jittered lattice, bottom up (``filling.fill_container``), and fall and settle
under gravity against the closed gate.
"""
from __future__ import annotations

import numpy as np

from ...case import Case
from ...errors import SccDemError
from ...walls import Plane, Segment, WallSet, segment_distance
from ..common import element_count, sample_elements
from ..filling import fill_container

#: The filling lattice (filling.lattice_sites) per dimension. 3D: face-centred cubic, which
#: holds 1.4x the sites of the simple cubic one, so the hopper is shorter and the fall into
#: the funnel too. 2D: square; it already holds the fill with a hopper a few grains high, and
#: a hexagonal start of discs this close in size would settle as a crystal.
LATTICE = {2: "cubic", 3: "close"}


class FunnelGeometry:
    """The funnel of a case, in SI units: x = 0 on the axis, z = 0 at the gate."""

    def __init__(self, case: Case):
        t = case.test
        self.dimension = case.simulation.dimension
        self.top_width = t.si("top_width_mm")
        self.outlet_width = t.si("outlet_width_mm")
        self.taper_height = t.si("taper_height_mm")
        self.outlet_height = t.si("outlet_height_mm")
        self.depth = t.si("depth_mm")
        self.fill_height = t.si("fill_height_mm")
        self.height = self.outlet_height + self.taper_height

    def half_width(self, z):
        """Inner half-width at height z, m (the top's above the funnel: hopper)."""
        z = np.asarray(z, float)
        ho, ht = self.outlet_height, self.taper_height
        a, b = 0.5 * self.outlet_width, 0.5 * self.top_width
        return np.where(z <= ho, a, a + (b - a) * np.clip(z - ho, 0.0, ht) / ht)

    def section_area(self, z: float) -> float:
        """Area of the plane section between the gate and height z ≤ funnel height, m²."""
        ho = self.outlet_height
        if z <= ho:
            return self.outlet_width * z
        w_z = 2.0 * float(self.half_width(z))
        return self.outlet_width * ho + 0.5 * (self.outlet_width + w_z) * (z - ho)

    def measure(self, z: float) -> float:
        """What fills to height z: volume, m³ (3D), or plane-section area, m² (2D)."""
        area = self.section_area(z)
        return area * self.depth if self.dimension == 3 else area

    def segments(self, hopper_top: float) -> dict[str, list[tuple]]:
        """The side walls as (x, z) segments, by wall name."""
        a, b = 0.5 * self.outlet_width, 0.5 * self.top_width
        ho, h = self.outlet_height, self.height
        segs = {"outlet": [((-a, 0.0), (-a, ho)), ((a, 0.0), (a, ho))],
                "taper": [((-a, ho), (-b, h)), ((a, ho), (b, h))]}
        if hopper_top > h:
            segs["hopper"] = [((-b, h), (-b, hopper_top)), ((b, h), (b, hopper_top))]
        return segs

    def walls(self, hopper_top: float) -> WallSet:
        dim = self.dimension
        walls = WallSet(dim)
        for name, segs in self.segments(hopper_top).items():
            for a, b in segs:
                walls.add(name, Segment(a, b))
        up = (0.0, 1.0) if dim == 2 else (0.0, 0.0, 1.0)
        walls.add("gate", Plane((0.0,) * dim, up))
        if dim == 3:
            walls.add("front", Plane((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)))
            walls.add("back", Plane((0.0, self.depth, 0.0), (0.0, -1.0, 0.0)))
        return walls

    def bounds(self, top: float):
        """The box around the funnel (and hopper) up to ``top``: (lo, hi), m."""
        half = 0.5 * self.top_width
        if self.dimension == 3:
            return (-half, 0.0, 0.0), (half, self.depth, top)
        return (-half, 0.0), (half, top)

    def hopper_section(self, margin: float) -> float:
        """Cross-section of the hopper's filling region, ``margin`` in from its walls."""
        section = self.top_width - 2.0 * margin
        if self.dimension == 3:
            section *= self.depth - 2.0 * margin
        return section

    def inside(self, margin: float, top: float):
        """``inside(points) -> mask`` of the points inside the funnel (and hopper) at least
        ``margin`` from every wall and the gate, and below ``top − margin``."""
        segs = [s for group in self.segments(top).values() for s in group]

        def inside(p):
            x, z = p[:, 0], p[:, -1]
            ok = (z >= margin) & (z <= top - margin) & (np.abs(x) < self.half_width(z))
            for a, b in segs:
                ok &= segment_distance(x, z, a, b) >= margin
            if self.dimension == 3:
                ok &= (p[:, 1] >= margin) & (p[:, 1] <= self.depth - margin)
            return ok
        return inside


def fill(case: Case, geom: FunnelGeometry, rng: np.random.Generator, overfill: float = 1.0):
    """Elements of the mix for ``overfill`` × the funnel's volume up to the fill height, and
    their lattice positions in the funnel, extended upward by a hopper as far as needed.
    Returns (elements, positions, hopper top in m; the funnel height when no hopper is
    needed)."""
    n = int(round(overfill * element_count(case, geom.measure(geom.fill_height))))
    if n < 1:
        raise SccDemError("filling: the funnel holds no element of this mix; lower "
                          "simulation.coarse_grain or raise test.fill_height_mm")
    elements = sample_elements(case, n, rng)
    positions, top = fill_container(geom, elements, rng, geom.dimension, LATTICE[geom.dimension])
    return elements, positions, top
