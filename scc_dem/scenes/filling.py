"""Filling a container, shared by the scenes: lattice sites in a box, elements placed on
them without overlap, and the hopper that extends a container upward until its lattice
holds the mix's element count.

A container (the slump cone, the V-funnel) tells ``fill_container`` its ``height``,
``inside(margin, top)`` (a mask function of the points at least ``margin`` from its walls
below ``top − margin``), ``bounds(top)`` (the box around it, ``lo``, ``hi``) and
``hopper_section(margin)`` (the hopper's cross-section, m² in 3D or m in 2D, that turns
missing sites into height). Nothing is struck off: the sample keeps the mass of the
container's volume of concrete.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..errors import SccDemError
from .common import Elements

#: Room left between a lattice site and a wall, in largest outer radii (≥ 1: no initial contact).
WALL_CLEARANCE = 1.02
#: Nearest-neighbour distance of the filling lattice, in largest outer diameters.
LATTICE_SPACING = 1.04


def lattice_sites(lo, hi, spacing: float, dimension: int, lattice: str = "cubic") -> np.ndarray:
    """Sites, (M, dimension) m, of a lattice of nearest-neighbour distance ``spacing`` in the
    box ``lo``–``hi`` (half a spacing in from each face). ``cubic``: simple cubic (square in
    2D), packing π/6 (π/4) of spheres (discs) of diameter ``spacing``; ``close``: face-centred
    cubic (hexagonal in 2D), packing 0.74 (0.91) — 1.41 (1.15) times as many sites."""
    a = float(spacing)
    if lattice == "cubic":
        axes = [np.arange(lo[k] + 0.5 * a, hi[k] - 0.5 * a + 1e-12, a) for k in range(dimension)]
        return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    if lattice != "close":
        raise ValueError(f"lattice must be 'cubic' or 'close', got {lattice!r}")
    if dimension == 2:      # rows a·√3/2 apart, every other row shifted by a/2
        dz = a * math.sqrt(3.0) / 2.0
        rows = []
        for k, z in enumerate(np.arange(lo[1] + 0.5 * a, hi[1] - 0.5 * a + 1e-12, dz)):
            x = np.arange(lo[0] + 0.5 * a + 0.5 * a * (k % 2), hi[0] - 0.5 * a + 1e-12, a)
            rows.append(np.column_stack([x, np.full(len(x), z)]))
        return np.concatenate(rows) if rows else np.zeros((0, 2))
    c = a * math.sqrt(2.0)  # fcc: cubic cell of side a√2 with a four-site basis
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * c
    axes = [np.arange(lo[k] + 0.5 * a, hi[k] - 0.5 * a + 1e-12, c) for k in range(3)]
    corners = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    sites = (corners[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    return sites[np.all(sites <= np.asarray(hi, float) - 0.5 * a + 1e-12, axis=1)]


def lattice_fill(inside: Callable[[np.ndarray], np.ndarray], lo, hi, elements: Elements,
                 rng: np.random.Generator, dimension: int, spacing_factor: float = 1.04,
                 lattice: str = "cubic") -> np.ndarray:
    """Place elements without overlap on a jittered lattice inside a region, bottom up.

    ``inside(points) -> bool mask`` says which lattice sites lie in the container (with room
    for an element); ``lo``/``hi`` bound the region, m, (x, z) or (x, y, z). The lattice
    (``lattice_sites``: ``cubic`` or ``close``) has the nearest-neighbour distance
    ``spacing_factor`` × the largest outer diameter, and each site is jittered by up to half
    the spare gap, so no two elements touch and the settled packing is random.
    The lowest sites are used first; raises SccDemError when the region is too small.
    Returns positions (count, dimension), in random order of elements over the sites.
    """
    n = len(elements.radius)
    a = spacing_factor * 2.0 * float(elements.outer_radius.max())
    sites = lattice_sites(lo, hi, a, dimension, lattice)
    sites = sites[inside(sites)]
    if len(sites) < n:
        raise SccDemError(f"filling: the container holds {len(sites)} lattice sites but the mix "
                          f"needs {n} elements; raise simulation.coarse_grain or check the mix")
    order = np.lexsort((rng.random(len(sites)), sites[:, -1]))  # bottom up, random within a layer
    sites = sites[order[:n]]
    gap = a - 2.0 * elements.outer_radius.max()
    jitter = rng.uniform(-0.45 * gap, 0.45 * gap, size=sites.shape)
    return sites + jitter


def fill_scene(case, geom, fill):
    """A scene's start: ``fill(case, geom, rng)`` → (elements, positions, top) with the random
    generator seeded by ``simulation.seed``, and the container's walls up to ``top`` (the
    hopper among them when the fill needed one). Returns (elements, positions, top, walls)."""
    rng = np.random.default_rng(case.simulation.seed)
    elements, positions, top = fill(case, geom, rng)
    return elements, positions, top, geom.walls(top)


def site_volume(a: float, dimension: int, lattice: str) -> float:
    """Volume (3D, m³) or area (2D, m²) per site of a lattice of spacing ``a``."""
    if lattice == "cubic":
        return a**dimension
    return a * a * math.sqrt(3.0) / 2.0 if dimension == 2 else a**3 / math.sqrt(2.0)


def fill_container(container, elements, rng: np.random.Generator, dimension: int,
                   lattice: str, spacing: float = LATTICE_SPACING,
                   clearance: float = WALL_CLEARANCE):
    """Place ``elements`` on a jittered lattice in ``container`` (module docstring), bottom
    up, growing a hopper above it — by the missing sites' volume over the hopper section, and
    a little more — until the lattice holds them all. Returns (positions, top of the filling
    region in m: the container's height when no hopper is needed)."""
    n = len(elements.radius)
    r_out = float(elements.outer_radius.max())
    margin = clearance * r_out
    a = spacing * 2.0 * r_out
    per_site = site_volume(a, dimension, lattice)
    top = container.height
    section = container.hopper_section(margin)
    while True:
        lo, hi = container.bounds(top)
        inside = container.inside(margin, top)
        held = int(inside(lattice_sites(lo, hi, a, dimension, lattice)).sum())
        if held >= n:
            break
        top = max(top, container.height + margin) + 1.1 * (n - held) * per_site / section + a
    positions = lattice_fill(inside, lo, hi, elements, rng, dimension, spacing, lattice)
    return positions, top
