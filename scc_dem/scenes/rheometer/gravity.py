"""The shear box loaded by gravity alone (``[test] loading = "gravity"``): the strength of
a sample built as a slump's deposit is — poured, settled under its own weight, the paste's
pressure on (docs/model.md §6b), no piston — on a plane a few elements below its free
surface.

Why: the piston-loaded box measures a network its piston has compacted (about twice the
contacts per element of a cone's deposit, docs/validation.md §3) against the contacts'
stress with the paste's pressure off. The cone's deposit is a layer two to three elements
thick, loaded by its buoyant weight. This box shears such a layer over a bed of the same
sample: what Roussel–Coussot's spread needs, τ0 of the material as it sits in the deposit.

1. Fill (``filling``) the box of one piece (floor and sides, no piston) with the mix's
   element count for ``sample_height_diameters``; settle under gravity with the paste's
   pressure on for the free fall's time plus ``consolidation_time_s`` (the scene's
   prelude, checkpointed).
2. The settled surface (the median, over columns one mean diameter wide, of the highest
   element top) sets the shear plane ``shear_plane_depth_diameters`` below it; the box
   splits there (halves ``RING_GAP`` smallest outer radii apart).
3. After the pre-shear (``preshear_travel_diameters`` at the highest rate, if any: a fresh
   sample's first stage reads its peak), for each rate γ̇ of ``shear_rates_per_s`` the upper
   box moves at V = γ̇·H (H the surface's height) for ``shear_travel_diameters``, back and
   forth on alternate stages;
   over the last ``measure_fraction`` of the travel τ = F_x(upper box)/A and the plane's
   effective normal stress σ' = ((1 − β)·g·M_above − F_z(upper box))/A are averaged — the
   buoyant weight of the elements above the plane (β the paste's share of the weight)
   less what the upper box's walls hold up.
4. ``scene.fit_flow_curve``: one normal stress, so the Bingham line through the rates
   and the quasi-static strength τ_s (the stress at the lowest rate); the pressure
   dependence takes two runs at two depths.
"""
from __future__ import annotations

import math

import numpy as np

from ...case import Case
from ...errors import SccDemError
from ...paste.coefficients import resolve_paste_coefficients
from ...results import base_results
from ..common import make_simulation
from ..prelude import Prelude, PreludeOutcome
from ..recording import Recorder
from .geometry import ShearBox
from .protocol import ShearProtocol
from .schedule import mean_wall_force, wall_rows

#: The prelude's name in the checkpoints.
PRELUDE = "gravity_settling"
UPPER = ("upper_box",)


def surface_height(position: np.ndarray, outer_radius: np.ndarray, column: float) -> float:
    """Height of the sample's free surface, m: the median over columns ``column`` wide
    (2D: along x; 3D: squares inside the ring) of the highest element top in each — the
    rough surface's mean level, not its highest grain."""
    top = position[:, -1] + outer_radius
    cols = np.floor(position[:, :-1] / column).astype(np.int64)
    if position.shape[1] == 2:
        keys = cols[:, 0]
    else:
        keys = cols[:, 0] * 1_000_003 + cols[:, 1]
    order = np.argsort(keys, kind="stable")
    k, t = keys[order], top[order]
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    highest = np.maximum.reduceat(t, starts)
    return float(np.median(highest))


def run(case: Case, log=None, progress=None) -> dict:
    """Run the gravity-loaded box; returns the result object (flow curve, fit)."""
    from .scene import KIND, RING_GAP, SLUMP_COLUMN_M, SETTLE_EXTRA_S, filled_box, \
        fit_flow_curve
    test, dim = case.test, case.simulation.dimension
    g = float(case.simulation.gravity_m_s2)
    if g <= 0.0:
        raise SccDemError(f"{case.source}: simulation.gravity_m_s2 = {g:g}: the rheometer's "
                          "gravity loading needs gravity (expected > 0)")
    fill = filled_box(case)
    d_out, width, area, n = fill.d_out, fill.width, fill.area, fill.n
    elements, positions, fill_top, box = fill.elements, fill.positions, fill.fill_top, fill.box
    top = box.top
    beta = resolve_paste_coefficients(case).pressure_share
    mass = float(np.sum(elements.mass))

    settled = _settled(case, box, positions, elements, d_out,
                       math.sqrt(2.0 * fill_top / g) + SETTLE_EXTRA_S + test.consolidation_time_s,
                       log, progress)
    position = np.array(settled.arrays["position"], float)
    surface = float(settled.values["surface_height_m"])
    depth = test.shear_plane_depth_diameters * d_out
    split = surface - depth
    if split < 2.0 * d_out:
        raise SccDemError(
            f"{case.source}: test.shear_plane_depth_diameters = "
            f"{test.shear_plane_depth_diameters:g}: the settled sample is only "
            f"{surface / d_out:.1f} diameters high, which leaves "
            f"{split / d_out:.1f} below the plane (expected at least 2: a smaller depth or a "
            "larger sample_height_diameters)")
    if log:
        log(f"settled under gravity: surface at {surface * 1e3:.1f} mm "
            f"({surface / d_out:.1f} diameters), shear plane {depth * 1e3:.1f} mm below it, "
            f"{n} elements, the paste carries {beta:.3f} of the weight")

    sim = make_simulation(case, position, elements,
                          box.shear_walls(split, None, RING_GAP * float(elements.outer_radius.min())),
                          sample_height=SLUMP_COLUMN_M)
    sim.state.velocity[:] = settled.arrays["velocity"]
    upper = wall_rows(sim.walls, UPPER)

    def above_weight(s) -> float:
        st = s.state
        return (1.0 - beta) * g * float(st.mass[st.position[:, -1] > split].sum())

    def plane_stress(s, impulse0, t0) -> float:
        # the buoyant weight above the plane less what the upper box's walls hold up
        f_up = mean_wall_force(s, upper, impulse0[upper].sum(axis=0), t0)
        return (above_weight(s) - float(f_up[-1])) / area

    nominal = above_weight(sim) / area
    recorder = Recorder(case, sim, KIND, (0.0,) * dim, box.bounds(top)[1])
    recorder.prelude = settled
    travel = test.shear_travel_diameters * d_out
    protocol = ShearProtocol(
        test, None, lambda s: surface,
        # the work the upper box may do: the whole sample's weight dragged over the travel
        lambda speed: mass * speed ** 2 + mass * g * travel,
        d_out, area, log=log, sigmas=[nominal], upper=UPPER, normal_stress_of=plane_stress)
    protocol.attach(sim)
    points, wall = recorder.run_protocol(sim, protocol.run, progress)

    fit = fit_flow_curve(points)
    res = base_results(case, KIND, sim, wall, "protocol_done", recorder, case.simulation.seed)
    res.update({
        "loading": "gravity", "box_width_m": width, "sample_height_m": surface,
        "sample_area_m2": area, "shear_plane_height_m": split, "shear_plane_depth_m": depth,
        "paste_pressure_share": beta,
        # the layer's buoyant weight per area at the split, before the box moved
        "nominal_normal_stress_pa": nominal,
        "bulk_density_kg_m3": mass / (area * surface),
        "mixture_density_kg_m3": case.mix_result.mixture_density_kg_m3,
        "flow_curve": points, **fit,
    })
    recorder.finish(res)
    return res


def _settled(case, box: ShearBox, positions, elements, d_out: float, until: float, log,
             progress) -> PreludeOutcome:
    """The prelude: the fill settles under gravity with the paste's pressure on in the box
    of one piece, until ``until`` (s). Its outcome: the packing (position, velocity) and
    ``surface_height_m`` (columns ``d_out``, the mean outer diameter, wide)."""
    from .scene import SLUMP_COLUMN_M
    prelude = Prelude(case, PRELUDE)
    saved = prelude.saved_outcome(log, "the settling")
    if saved is not None:
        return saved
    sim = make_simulation(case, positions, elements, box.consolidation_walls(None),
                          sample_height=SLUMP_COLUMN_M, log=log)
    at = prelude.saved_state() or {"step": "settle", "until": until}
    checkpointing = prelude.start(sim, at, progress)
    sim.run(until=at["until"], progress=checkpointing)
    prelude.finish()
    st, given = sim.state, sim.given_order()
    surface = surface_height(st.position, st.outer_radius, d_out)
    # in the order of the scene's elements, which the next simulation is built from
    return PreludeOutcome(PRELUDE, {"position": st.position[given],
                                    "velocity": st.velocity[given]},
                          {"surface_height_m": surface})
