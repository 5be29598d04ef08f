"""The slump-flow test (EN 12350-8 / ASTM C1611; PHYSICS §6), in 2D and 3D.

Walls: the base plate (the plane z = 0, infinite: the spread is measured, and the result
says whether the deposit ran off a plate of ``base_plate_size_mm``), the Abrams cone (a
frustum on the plate, axis x = 0 [y = 0]; in 2D its plane section, two segments) and, when
the lattice of outer diameters does not hold the mix's element count inside the cone, a
hopper on top of it (a vertical cylinder — two vertical segments in 2D — of the cone's top
radius) that extends the filling region upward.

Filling, without compaction: the cone's volume (2D: its plane section times the disc
thickness) holds ``element_count`` elements of the mix, cores drawn from the case's
grading with the paste layer of ``sccdem mix``; they are placed on a jittered lattice in
the cone (and hopper), bottom up, and settle under gravity with the cone in place for
``fill_settle_time_s``. Nothing is struck off: the sample keeps the mass of the cone's
volume of concrete; ``filled_height_mm`` reports where its top settled.

Schedule: at t = fill_settle_time_s the cone and hopper rise at cone_height/lift_time_s;
at the end of the lift they are removed. From the start of the lift a monitor watches the
mean element speed √(2 KE / M): the flow has ceased when it stays below
``flow_ceased_speed_mm_s`` for ``flow_ceased_hold_s`` (``flow_ceased_at_s`` is the start of
that quiet spell, which may begin while the cone, clear of the deposit, is still rising); the
run then stops (ended_by "flow_ceased") as soon as the cone's rim is above every element, or
else once the cone has been gone for the hold time too. Otherwise it stops at fill + lift +
``max_time_s`` (ended_by "max_time").

Measurements (``measure``; docs/measurements.md): spread D (3D the mean of the two
perpendicular diameters through the cone axis, 2D the deposit's extent), D/D0, the height
at the cone axis, slump H_s = H0 − height and H_s/H0 (D0, H0 the cone's bottom diameter and
height: 200 and 300 mm for the Abrams cone), t500 (3D; from the start of the lift), the
final height profile, and the spread and height over time (observables).
"""
from __future__ import annotations

import math

import numpy as np

from ... import measure
from ...case import Case
from ...walls import ConeFrustum, Plane, Segment, WallSet
from ..common import (Recorder, base_results, element_count, lattice_fill, lattice_sites,
                     make_simulation, sample_elements)

KIND = "slump"
#: t500's threshold (EN 12350-8), m.
T500_DIAMETER = 0.5
#: Room left between a lattice site and a wall, in largest outer radii (≥ 1: no initial contact).
WALL_CLEARANCE = 1.02
#: The filling lattice (common.lattice_sites) and its spacing in largest outer diameters.
LATTICE, LATTICE_SPACING = "close", 1.04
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


def fill(case: Case, geom: ConeGeometry, rng: np.random.Generator):
    """Elements of the mix for the cone's volume and their lattice positions in the cone,
    extended upward by a hopper as far as needed. Returns (elements, positions, hopper top
    in m; equal to the cone height when no hopper is needed)."""
    dim = geom.dimension
    n = element_count(case, geom.measure)
    elements = sample_elements(case, n, rng)
    r_out = float(elements.outer_radius.max())
    margin = WALL_CLEARANCE * r_out
    a = LATTICE_SPACING * 2.0 * r_out
    site_volume = a * a * math.sqrt(3.0) / 2.0 if dim == 2 else a**3 / math.sqrt(2.0)
    top = geom.height
    section = 2.0 * (geom.top_radius - margin) if dim == 2 else math.pi * (geom.top_radius - margin) ** 2
    lo = (-geom.bottom_radius,) * (dim - 1) + (0.0,)
    while True:
        hi = (geom.bottom_radius,) * (dim - 1) + (top,)
        inside = geom.inside(margin, top)
        held = int(inside(lattice_sites(lo, hi, a, dim, LATTICE)).sum())
        if held >= n:
            break
        # grow the hopper by the missing sites' volume, and a little more
        top = max(top, geom.height + margin) + 1.1 * (n - held) * site_volume / section + a
    positions = lattice_fill(inside, lo, hi, elements, rng, dim, LATTICE_SPACING, LATTICE)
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


def end_time(case: Case) -> float:
    """Simulated time at which the run stops at the latest, s (fill + lift + max time)."""
    t = case.test
    return t.fill_settle_time_s + t.lift_time_s + t.max_time_s


def _final_measurements(pos, r_out, dim, geom: ConeGeometry, test) -> dict:
    mask = measure.deposit_mask(pos, r_out, dim)
    kw = dict(mask=mask)
    extents = measure.spread_extents(pos, r_out, dim, geom.centre if dim == 3 else None, **kw)
    spread = float(np.mean(extents))
    height = measure.deposit_height(pos, r_out, dim, geom.centre, **kw)
    prof_x, prof_h = measure.height_profile(pos, r_out, dim, geom.centre, **kw)
    d0, h0 = 2.0 * geom.bottom_radius, geom.height
    half_plate = 0.5 * test.si("base_plate_size_mm")
    p, r = pos[mask], r_out[mask]
    horizontal = p[:, :dim - 1]
    ran_off = bool(np.any(np.abs(horizontal) + r[:, None] > half_plate))
    out = {
        "spread_diameter_mm": spread * 1e3,
        "relative_spread": spread / d0,
        "slump_mm": (h0 - height) * 1e3,
        "relative_slump": (h0 - height) / h0,
        "final_height_mm": height * 1e3,
    }
    if dim == 3:
        out["spread_extents_mm"] = [e * 1e3 for e in extents]
    out.update({"ran_off_plate": ran_off, "stray_elements": int((~mask).sum())})
    return out, prof_x, prof_h


def run(case: Case, log=None, progress=None) -> dict:
    """Run the slump-flow scene; returns the result object (DESIGN.md keys)."""
    test, dim = case.test, case.simulation.dimension
    seed = case.simulation.seed
    rng = np.random.default_rng(seed)
    geom = ConeGeometry(case)
    elements, pos, hopper_top = fill(case, geom, rng)
    walls = geom.walls(hopper_top)
    has_hopper = "hopper" in walls.names
    sample_height = settled_height_estimate(geom, elements)
    sim = make_simulation(case, pos, elements, walls, sample_height=sample_height, log=log)
    if log is not None:
        log(f"filled {sim.state.n} elements into the cone"
            + (f" and a hopper up to {hopper_top * 1e3:.0f} mm" if has_hopper else "")
            + f"; settling {test.fill_settle_time_s:g} s, lift {test.lift_time_s:g} s")

    t_lift = test.fill_settle_time_s
    t_lifted = t_lift + test.lift_time_s
    t_end = t_lifted + test.max_time_s
    lift_speed = geom.height / test.lift_time_s
    lifted = ("cone", "hopper") if has_hopper else ("cone",)
    total_mass = float(np.sum(sim.state.mass))
    settled = {}

    def start_lift(s):
        st = s.state
        settled["height"] = measure.deposit_height(st.position, st.outer_radius, dim, geom.centre)
        settled["speed"] = math.sqrt(2.0 * st.kinetic_energy() / total_mass)
        for name in lifted:
            s.walls.move(name, (0.0,) * (dim - 1) + (lift_speed,))
        if log is not None:
            log(f"t = {s.time:.3f} s: lifting the cone (sample top {settled['height'] * 1e3:.1f} mm, "
                f"mean speed {settled['speed'] * 1e3:.2f} mm/s)")

    def end_lift(s):
        for name in lifted:
            s.walls.remove(name)

    sim.schedule(t_lift, start_lift, "lift the cone")
    sim.schedule(t_lifted, end_lift, "remove the cone")

    def observables(snap):
        p, r = snap.position, snap.outer_radius
        mask = measure.deposit_mask(p, r, dim)
        return {"spread_diameter": measure.spread_diameter(p, r, dim, geom.centre if dim == 3 else None,
                                                           mask=mask),
                "deposit_height": measure.deposit_height(p, r, dim, geom.centre, mask=mask)}

    half = 0.5 * test.si("base_plate_size_mm")
    box_lo = (-half,) * (dim - 1) + (0.0,)
    box_hi = (half,) * (dim - 1) + (hopper_top,)
    recorder = Recorder(case, sim, KIND, box_lo, box_hi, observables=observables)

    # Flow has ceased: the mean speed stays below the threshold for the hold time, counted
    # from the start of the lift (the flow may stop while the cone is still rising, clear of
    # the deposit). The run then stops once the cone's rim is above every element, or else
    # once the cone has been gone for the hold time too, so that whatever it carried has
    # fallen. Motion that resumes before then starts the watch afresh.
    threshold, hold = test.si("flow_ceased_speed_mm_s"), test.flow_ceased_hold_s
    stop_after = t_lifted + hold
    watch_state = {"monitor": measure.FlowCeasedMonitor(total_mass, threshold, hold, after=t_lift)}

    def cone_clear(snap):
        """The cone's rim has risen above every element: nothing touches it or rides on it."""
        rim = lift_speed * (snap.time - t_lift)
        return rim > float(np.max(snap.position[:, -1] + snap.outer_radius))

    def watch(snap):
        monitor = watch_state["monitor"]
        ke = snap.kinetic_energy
        if not monitor.update(snap.time, ke):
            return
        if snap.time >= stop_after - 0.5 * sim.dt or cone_clear(snap):
            sim.request_stop("flow_ceased")
        elif math.sqrt(2.0 * ke / total_mass) >= threshold:
            monitor = measure.FlowCeasedMonitor(total_mass, threshold, hold, after=t_lift)
            monitor.update(snap.time, ke)
            watch_state["monitor"] = monitor
    sim.attach(watch, every_s=case.output.observable_interval_s)

    status, wall = recorder.run(sim, progress, until=t_end)
    ended_by = "flow_ceased" if status.ended_by == "flow_ceased" else "max_time"

    st = sim.state
    final, prof_x, prof_h = _final_measurements(st.position, st.outer_radius, dim, geom, test)
    hist = recorder.history
    t500 = None
    if dim == 3 and "spread_diameter" in hist:
        t500 = measure.t500(np.asarray(hist["time"]), np.asarray(hist["spread_diameter"]),
                            T500_DIAMETER, start_time=t_lift)
    res = base_results(case, KIND, sim, wall, ended_by, recorder, seed)
    res.update(final)
    res.update({
        "t500_s": t500,
        "filled_height_mm": settled["height"] * 1e3 if "height" in settled else None,
        # the drop from the settled fill, not from the cone's top (docs/scenes.md: with the
        # placeholder bond the fill settles below the cone's top, which the slump includes)
        "slump_from_filled_mm": ((settled["height"] * 1e3 - final["final_height_mm"])
                                 if "height" in settled else None),
        "flow_ceased_at_s": watch_state["monitor"].ceased_at if ended_by == "flow_ceased" else None,
        "lift_started_at_s": t_lift,
        "mean_speed_at_lift_mm_s": settled["speed"] * 1e3 if "speed" in settled else None,
        "hopper_height_mm": (hopper_top - geom.height) * 1e3 if has_hopper else 0.0,
        "total_mass_kg": total_mass,
        "reference_diameter_mm": 2e3 * geom.bottom_radius,
        "reference_height_mm": geom.height * 1e3,
    })
    recorder.finish({**res, "profile_position_m": prof_x, "profile_height_m": prof_h})
    return res
