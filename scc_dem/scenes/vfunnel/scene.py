"""The V-funnel test (EN 12350-9; PHYSICS §6), in 2D and 3D.

Geometry (docs/vfunnel.md), centred on x = 0 with the gate level z = 0 at the bottom of the
outlet: the outlet walls are the vertical segments x = ±w_o/2 from z = 0 up to the outlet
height h_o; the taper walls run from (±w_o/2, h_o) to (±w_top/2, h_o + h_t); the gate is the
plane z = 0 under the outlet. In 3D the segments are strips infinite along y and the funnel
is closed by the planes y = 0 and y = depth. When the lattice of outer diameters does not
hold the mix's element count inside the funnel, a hopper (vertical walls x = ±w_top/2 above
the top) extends the filling region upward, as in the slump scene; it stays in place.

Filling, without compaction: the funnel's volume up to ``fill_height_mm`` (2D: its plane
section times the disc thickness) holds ``element_count`` elements of the mix; they are
placed on a jittered lattice, bottom up, and fall and settle under gravity against the
closed gate. Nothing is struck off: the sample keeps the mass of that volume of concrete.

Schedule: at t = ``rest_time_s`` the gate is removed (unless ``gate_opens`` is false: a
control run that ends at rest_time_s + blocked_after_s). From then on the mass left above
the gate level (``measure.mass_above``) is watched by a ``measure.DischargeMonitor``: the
run stops "empty" when it has fallen to ``empty_mass_fraction`` of the total, "blocked" when
no mass has left (less than 0.1 % of the total) for ``blocked_after_s``, or "max_time" at
``max_time_s``. Elements that have fallen ``REMOVE_BELOW_OUTLET_WIDTHS`` outlet widths below
the gate are taken out of the simulation (they have left the funnel for good and would only
cost time); the run file keeps them where they were taken out, at rest.

Results (DESIGN.md): flow time t_v (from the gate opening until empty; None when blocked,
never opened or not finished), blocked, the mass left and the total mass, the verdict
(self-compacting = complete discharge under its own weight, the paper's criterion) and the
EN 206 V-funnel class (VF1 t_v < 9 s, VF2 9–25 s, else none), the steady discharge rate in
the middle of the discharge and the Beverloo estimate for the same outlet (a cohesionless
reference, not a prediction for a paste).
"""
from __future__ import annotations

import math

import numpy as np

from ... import measure
from ...case import Case
from ...errors import SccDemError
from ...walls import Plane, Segment, WallSet
from ..common import (Recorder, base_results, element_count, lattice_fill, lattice_sites,
                     make_simulation, sample_elements, scale)

KIND = "vfunnel"
#: Room left between a lattice site and a wall, in largest outer radii (≥ 1: no initial contact).
WALL_CLEARANCE = 1.02
#: The filling lattice (common.lattice_sites) per dimension and its spacing in largest outer
#: diameters. 3D: face-centred cubic, which holds 1.4x the sites of the simple cubic one, so
#: the hopper is shorter and the fall into the funnel too. 2D: square; it already holds the
#: fill with a hopper a few grains high, and a hexagonal start of discs this close in size
#: would settle as a crystal.
LATTICE = {2: "cubic", 3: "close"}
LATTICE_SPACING = 1.04
#: Discharged elements are removed once their centre is this many outlet widths below the gate.
REMOVE_BELOW_OUTLET_WIDTHS = 3.0
#: EN 206 V-funnel classes: VF1 t_v < 9.0 s, VF2 9.0 s ≤ t_v ≤ 25.0 s (docs/vfunnel.md).
VF1_BELOW_S = 9.0
VF2_UP_TO_S = 25.0
#: The steady discharge rate is the slope of the discharged mass between these fractions
#: of the total (the middle of the discharge: past the start-up, before the tail).
STEADY_WINDOW = (0.2, 0.7)
#: The view down through the outlet (EN 12350-9's end of the flow) is looked for once the
#: mass left has fallen below this fraction of the total (before, the bulk blocks it).
LIGHT_CHECK_BELOW = 0.10
#: Beverloo's constants used for the reference rate (measure.beverloo_mass_flow_rate).
BEVERLOO_C = 1.03
BEVERLOO_K = 1.5


def vf_class(flow_time_s: float | None) -> str | None:
    """EN 206 V-funnel class of a flow time: "VF1" below 9.0 s, "VF2" from 9.0 to 25.0 s,
    None above 25 s or without a time (blocked, not finished)."""
    if flow_time_s is None:
        return None
    if flow_time_s < VF1_BELOW_S:
        return "VF1"
    if flow_time_s <= VF2_UP_TO_S:
        return "VF2"
    return None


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

    def inside(self, margin: float, top: float):
        """``inside(points) -> mask`` of the points inside the funnel (and hopper) at least
        ``margin`` from every wall and the gate, and below ``top − margin``."""
        segs = [s for group in self.segments(top).values() for s in group]

        def inside(p):
            x, z = p[:, 0], p[:, -1]
            ok = (z >= margin) & (z <= top - margin) & (np.abs(x) < self.half_width(z))
            for a, b in segs:
                ok &= _segment_distance(x, z, a, b) >= margin
            if self.dimension == 3:
                ok &= (p[:, 1] >= margin) & (p[:, 1] <= self.depth - margin)
            return ok
        return inside


def _segment_distance(x, z, a, b):
    """Distance from the points (x, z) to the segment ab in the x–z plane, m."""
    ex, ez = b[0] - a[0], b[1] - a[1]
    t = np.clip(((x - a[0]) * ex + (z - a[1]) * ez) / (ex * ex + ez * ez), 0.0, 1.0)
    return np.hypot(x - (a[0] + t * ex), z - (a[1] + t * ez))


def fill(case: Case, geom: FunnelGeometry, rng: np.random.Generator):
    """Elements of the mix for the funnel's volume up to the fill height, and their lattice
    positions in the funnel, extended upward by a hopper as far as needed. Returns
    (elements, positions, hopper top in m; the funnel height when no hopper is needed)."""
    dim = geom.dimension
    n = element_count(case, geom.measure(geom.fill_height))
    if n < 1:
        raise SccDemError("filling: the funnel holds no element of this mix; lower "
                          "simulation.coarse_grain or raise test.fill_height_mm")
    elements = sample_elements(case, n, rng)
    r_out = float(elements.outer_radius.max())
    margin = WALL_CLEARANCE * r_out
    lattice = LATTICE[dim]
    a = LATTICE_SPACING * 2.0 * r_out
    if lattice == "cubic":
        site_volume = a**dim
    else:
        site_volume = a * a * math.sqrt(3.0) / 2.0 if dim == 2 else a**3 / math.sqrt(2.0)
    top = geom.height
    section = geom.top_width - 2.0 * margin
    if dim == 3:
        section *= geom.depth - 2.0 * margin
    half = 0.5 * geom.top_width
    lo = (-half, 0.0, 0.0) if dim == 3 else (-half, 0.0)
    while True:
        hi = (half, geom.depth, top) if dim == 3 else (half, top)
        inside = geom.inside(margin, top)
        held = int(inside(lattice_sites(lo, hi, a, dim, lattice)).sum())
        if held >= n:
            break
        # grow the hopper by the missing sites' volume, and a little more
        top = max(top, geom.height + margin) + 1.1 * (n - held) * site_volume / section + a
    positions = lattice_fill(inside, lo, hi, elements, rng, dim, LATTICE_SPACING, lattice)
    return elements, positions, top


def end_time(case: Case) -> float:
    """Simulated time at which the run stops at the latest, s (for the progress bar); an
    empty or blocked funnel stops it earlier."""
    t = case.test
    if not t.gate_opens:
        return t.rest_time_s + t.blocked_after_s
    return t.max_time_s


def steady_discharge_rate(times, mass_left, total_mass: float, window=STEADY_WINDOW):
    """Mass-flow rate, kg/s, in the middle of the discharge: the least-squares slope of the
    discharged mass M − m_left(t) over the samples where it lies between window[0] and
    window[1] of the total. None when fewer than 3 samples fall in the window."""
    t = np.asarray(times, float)
    out = total_mass - np.asarray(mass_left, float)
    sel = (out >= window[0] * total_mass) & (out <= window[1] * total_mass)
    if sel.sum() < 3:
        return None
    slope = np.polyfit(t[sel], out[sel], 1)[0]
    return float(slope)


def outlet_clear(pos, outer_radius, geom: FunnelGeometry, gate_level: float = 0.0,
                 samples: int = 64) -> bool:
    """True when one can see vertically down through the outlet past every element above the
    gate level (EN 12350-9 stops its clock at the first such view): some point of the outlet
    cross-section — sampled on a grid of ``samples`` points across the width (and as many
    along the depth in 3D) — lies outside every element's horizontal outline (2D: the
    interval x ± r; 3D: the disc of radius r about (x, y))."""
    above = pos[:, -1] > gate_level
    p, r = pos[above], np.asarray(outer_radius)[above]
    half = 0.5 * geom.outlet_width
    near = np.abs(p[:, 0]) < half + r
    p, r = p[near], r[near]
    xs = (np.arange(samples) + 0.5) / samples * geom.outlet_width - half
    if geom.dimension == 2:
        points = xs[:, None]
    else:
        ys = (np.arange(samples) + 0.5) / samples * geom.depth
        points = np.stack([g.ravel() for g in np.meshgrid(xs, ys, indexing="ij")], axis=1)
    covered = np.zeros(len(points), bool)
    for k in range(0, len(p), 256):          # 256 elements × the grid at a time
        c, rc = p[k:k + 256, : geom.dimension - 1], r[k:k + 256]
        d2 = ((points[None, :, :] - c[:, None, :]) ** 2).sum(axis=2)
        covered |= (d2 <= (rc * rc)[:, None]).any(axis=0)
        if covered.all():
            return False
    return True


def bulk_density(pos, mass, geom: FunnelGeometry, thickness: float | None) -> float | None:
    """Bulk density of the settled filling, kg/m³: the mass of the elements whose centres
    lie in a window over the upper outlet and the lower taper (|x| < w_o/2, h_o/2 < z <
    h_o + h_t/4, clipped to the fill height) over the window's volume (2D: area × the disc
    thickness). Away from the free surface; the side walls' loose layer weighs in as it
    does at the outlet. None when the window holds nothing."""
    z0 = 0.5 * geom.outlet_height
    z1 = min(geom.outlet_height + 0.25 * geom.taper_height, 0.8 * geom.fill_height)
    half = 0.5 * geom.outlet_width
    if z1 <= z0:
        return None
    sel = (np.abs(pos[:, 0]) < half) & (pos[:, -1] > z0) & (pos[:, -1] < z1)
    if not sel.any():
        return None
    volume = geom.outlet_width * (z1 - z0) * (geom.depth if geom.dimension == 3 else thickness)
    return float(np.sum(mass[sel]) / volume)


class _FunnelRecorder(Recorder):
    """The Recorder, for a run whose elements leave the simulation: frames keep every
    element the run started with; one taken out stays where it was, at rest."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.ids = np.arange(self.writer.n_particles)   # original index of each live element
        self._last: dict[str, np.ndarray] = {}

    def _frame(self, snap):
        arrays = {}
        for f in self.fields:
            live = np.array(snap.get(f))
            if f not in self._last:
                self._last[f] = np.zeros((self.writer.n_particles,) + live.shape[1:])
            self._last[f][self.ids] = live
            arrays[f] = self._last[f]
        self.writer.write_frame(snap.step, snap.time, arrays)

    def remove(self, sim, keep: np.ndarray) -> int:
        """Take the elements where ``keep`` is False out of ``sim``; later frames show them
        where they are now, with zero velocity (and force)."""
        keep = np.asarray(keep, bool)
        gone = self.ids[~keep]
        snap = sim.snapshot()
        for f in self.fields:
            if f not in self._last:
                continue
            if f in ("position", "radius"):
                self._last[f][gone] = np.array(snap.get(f))[~keep]
            else:
                self._last[f][gone] = 0.0
        self.ids = self.ids[keep]
        return sim.remove_elements(keep)


def run(case: Case, log=None, progress=None) -> dict:
    """Run the V-funnel scene; returns the result object (DESIGN.md keys)."""
    test, dim = case.test, case.simulation.dimension
    if test.gate_opens and test.max_time_s <= test.rest_time_s:
        raise SccDemError(f"test.max_time_s: {test.max_time_s:g} s ends the run before the gate "
                          f"opens at rest_time_s = {test.rest_time_s:g} s (expected more)")
    seed = case.simulation.seed
    rng = np.random.default_rng(seed)
    geom = FunnelGeometry(case)
    elements, pos, hopper_top = fill(case, geom, rng)
    walls = geom.walls(hopper_top)
    has_hopper = "hopper" in walls.names
    sample_height = max(geom.fill_height, float(np.max(pos[:, -1] + elements.outer_radius)))
    sim = make_simulation(case, pos, elements, walls, sample_height=sample_height, log=log)
    total_mass = float(np.sum(sim.state.mass))
    thickness = case.simulation.si("out_of_plane_thickness_mm") if dim == 2 else None
    d_out = 2.0 * float(np.mean(elements.outer_radius))
    d_core = 2.0 * float(np.mean(elements.radius))
    if log is not None:
        log(f"filled {sim.state.n} elements ({total_mass:.3g} kg) into the funnel up to "
            f"{geom.fill_height * 1e3:.0f} mm" + (f" and a hopper up to {hopper_top * 1e3:.0f} mm"
                                                  if has_hopper else "")
            + f"; outlet {geom.outlet_width / d_out:.1f} outer diameters wide "
              f"(coarse grain {scale(case):g}); rest {test.rest_time_s:g} s")

    gate_level = 0.0
    remove_level = gate_level - REMOVE_BELOW_OUTLET_WIDTHS * geom.outlet_width
    monitor = measure.DischargeMonitor(total_mass, test.empty_mass_fraction, test.blocked_after_s)
    # particle-steps done, counted per stretch between removals (the count changes)
    state = {"opened_at": None, "rest": {}, "removed": 0, "particle_steps": 0, "counted_to": 0,
             "light_at": None}

    def count_particle_steps(s):
        state["particle_steps"] += s.state.n * (s.step - state["counted_to"])
        state["counted_to"] = s.step

    def open_gate(s):
        st = s.state
        state["rest"] = {
            "speed": math.sqrt(2.0 * st.kinetic_energy() / total_mass),
            "top": float(np.max(st.position[:, -1] + st.outer_radius)),
            "bulk_density": bulk_density(st.position, st.mass, geom, thickness),
        }
        s.walls.remove("gate")
        state["opened_at"] = s.time
        monitor.update(s.time, measure.mass_above(st.position, st.mass, gate_level))
        if log is not None:
            log(f"t = {s.time:.3f} s: gate open (filling top {state['rest']['top'] * 1e3:.1f} mm, "
                f"mean speed {state['rest']['speed'] * 1e3:.2f} mm/s)")

    if test.gate_opens:
        sim.schedule(test.rest_time_s, open_gate, "open the gate")
        t_end = test.max_time_s
    else:
        t_end = test.rest_time_s + test.blocked_after_s

    def observables(snap):
        return {"mass_left": measure.mass_above(snap.position, snap.mass, gate_level)}

    half = 0.5 * geom.top_width
    box_lo = (-half, 0.0, remove_level) if dim == 3 else (-half, remove_level)
    box_hi = (half, geom.depth, hopper_top) if dim == 3 else (half, hopper_top)
    recorder = _FunnelRecorder(case, sim, KIND, box_lo, box_hi, observables=observables)

    def watch(snap):
        if state["opened_at"] is None:
            return
        left = measure.mass_above(snap.position, snap.mass, gate_level)
        if state["light_at"] is None and left <= LIGHT_CHECK_BELOW * total_mass \
                and outlet_clear(snap.position, snap.outer_radius, geom, gate_level):
            state["light_at"] = snap.time
        verdict = monitor.update(snap.time, left)
        if verdict is not None:
            sim.request_stop(verdict)
            return
        fallen = snap.position[:, -1] < remove_level
        if fallen.any():
            count_particle_steps(sim)
            state["removed"] += recorder.remove(sim, ~fallen)
    sim.attach(watch, every_s=case.output.observable_interval_s)

    status, wall = recorder.run(sim, progress, until=t_end)
    count_particle_steps(sim)

    st = sim.state
    mass_left = measure.mass_above(st.position, st.mass, gate_level)
    clear = outlet_clear(st.position, st.outer_radius, geom, gate_level) if st.n else True
    opened_at = state["opened_at"]
    if status.ended_by in ("empty", "blocked"):
        ended_by = status.ended_by
    else:
        ended_by = "gate_closed" if not test.gate_opens else "max_time"
    flow_time = monitor.flow_time if ended_by == "empty" else None
    blocked = ended_by == "blocked"
    self_compacting = True if ended_by == "empty" else False if blocked else None
    cls = vf_class(flow_time)
    hist = recorder.history
    rate = None
    if opened_at is not None:
        rate = steady_discharge_rate(hist["time"], hist["mass_left"], total_mass)
    rest = state["rest"]
    rho_b = rest.get("bulk_density")
    if rho_b is not None:
        beverloo = measure.beverloo_mass_flow_rate(
            rho_b, geom.outlet_width, d_core, dim, outlet_length=geom.depth if dim == 3 else None,
            g=case.simulation.gravity_m_s2, C=BEVERLOO_C, k=BEVERLOO_K)
        if dim == 2:
            beverloo *= thickness      # per unit depth → the slab of disc thickness
    else:
        beverloo = None
    res = base_results(case, KIND, sim, wall, ended_by, recorder, seed)
    # base_results counts the elements left at the end; this run starts with more
    res["elements"] = int(len(elements.radius))
    res["particle_steps_per_s"] = state["particle_steps"] / wall if wall > 0 else None
    res.update({
        "flow_time_s": flow_time,
        "blocked": blocked,
        "mass_left_kg": mass_left,
        "mass_total_kg": total_mass,
        "mass_left_fraction": mass_left / total_mass,
        "self_compacting": self_compacting,
        "vf_class": cls,
        "verdict": _verdict(ended_by, flow_time, cls, mass_left, total_mass, clear),
        "outlet_clear_at_end": clear,
        "light_through_s": (state["light_at"] - opened_at if state["light_at"] is not None
                            else None),
        "gate_opened_at_s": opened_at,
        "stopped_at_s": monitor.verdict_time,
        "discharge_rate_kg_s": rate,
        "beverloo_rate_kg_s": beverloo,
        "bulk_density_kg_m3": rho_b,
        "mean_speed_at_opening_mm_s": rest["speed"] * 1e3 if "speed" in rest else None,
        "filling_top_mm": rest["top"] * 1e3 if "top" in rest else None,
        "outlet_width_in_diameters": geom.outlet_width / d_out,
        "mean_outer_diameter_mm": d_out * 1e3,
        "mean_core_diameter_mm": d_core * 1e3,
        "elements_at_end": int(st.n),
        "elements_removed": int(state["removed"]),
        "hopper_height_mm": (hopper_top - geom.height) * 1e3 if has_hopper else 0.0,
        "out_of_plane_thickness_mm": thickness * 1e3 if thickness is not None else None,
    })
    recorder.finish(res)
    if log is not None:
        log(res["verdict"])
    return res


def _verdict(ended_by, flow_time, cls, mass_left, total_mass, clear) -> str:
    if ended_by == "empty":
        return (f"self-compacting: empty after t_v = {flow_time:.2f} s, "
                + (f"class {cls}" if cls else "slower than VF2 (> 25 s): no VF class"))
    if ended_by == "blocked":
        where = ("stuck to the walls, the outlet clear" if clear else "arched over the outlet")
        return (f"not self-compacting: blocked with {mass_left:.4g} kg "
                f"({100 * mass_left / total_mass:.1f} %) left in the funnel, {where}")
    if ended_by == "gate_closed":
        return "no verdict: the gate stayed shut (control run)"
    return (f"no verdict: still discharging at max_time_s with {mass_left:.4g} kg "
            f"({100 * mass_left / total_mass:.1f} %) left")
