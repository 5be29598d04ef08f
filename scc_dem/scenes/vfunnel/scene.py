"""The V-funnel test (EN 12350-9; PHYSICS §6), in 2D and 3D: the run.

The funnel is filled (``geometry``) and the filling settles against the closed gate;
``schedule.GateOpening`` removes the gate at ``rest_time_s`` and ``schedule.DischargeMonitor``
ends the run "empty", "blocked" or at ``max_time_s``.

Results (DESIGN.md; ``measurements``): flow time t_v (EN 12350-9: from the gate opening until
one first sees down through the outlet; None when blocked, never opened, not finished or the
view stayed covered), the mass-based time beside it (until the mass left is
``empty_mass_fraction`` of the total), blocked, the mass left and the total mass,
the verdict (self-compacting = complete discharge under its own weight, the paper's
criterion) and the EN 206 V-funnel class (VF1 t_v < 9 s, VF2 9–25 s, else none), the steady
discharge rate in the middle of the discharge and the Beverloo estimate for the same outlet
(a cohesionless reference, not a prediction for a paste).
"""
from __future__ import annotations

import numpy as np

from ... import measure
from ...case import Case
from ...errors import SccDemError
from ...results import base_results
from ..common import make_simulation, scale
from ..filling import fill_scene
from ..strike_off import OVERFILL, overfill as overfill_of, reference_mass, restart
from ..strike_off import settle_and_strike_off, wants_strike_off
from .geometry import FunnelGeometry, fill
from .measurements import beverloo_rate, outlet_clear, steady_discharge_rate, vf_class, verdict
from .recording import FunnelRecorder
from .schedule import DischargeMonitor, GateOpening, removal_level

KIND = "vfunnel"
#: The 3D funnel's overfill (the mix's count × this, ``test.overfill`` unless given): the 3D
#: funnels at s = 6 kept 0.87–0.93 × the mix's count after 2 × was poured, so the first
#: settling pass carried twice the sample it keeps and was 55–64 % of a run's wall time
#: (docs/performance-log.md, "The V-funnel, fill and discharge"). With 1.4 × the first pass keeps
#: 0.6 % fewer elements and the final sample within 0.4 % of the count and 0.3 % of the
#: mass factor at 2 × (s = 12, N4, seed 1; docs/vfunnel.md), for 0.7 × its elements. The 2D
#: funnels keep 1.37 × and pour OVERFILL (2 ×).
OVERFILL_3D = 1.4


def overfill(case: Case) -> float:
    """How many times the mix's count the brim-full fill pours: ``test.overfill``, else
    OVERFILL_3D in 3D and the cone's OVERFILL in 2D."""
    return overfill_of(case, OVERFILL_3D if case.simulation.dimension == 3 else OVERFILL)


def end_time(case: Case) -> float:
    """Simulated time at which the run stops at the latest, s (for the progress bar); an
    empty or blocked funnel stops it earlier."""
    t = case.test
    if not t.gate_opens:
        return t.rest_time_s + t.blocked_after_s
    return t.max_time_s


def run(case: Case, log=None, progress=None) -> dict:
    """Run the V-funnel scene; returns the result object (DESIGN.md keys)."""
    test, dim = case.test, case.simulation.dimension
    if test.gate_opens and test.max_time_s <= test.rest_time_s:
        raise SccDemError(f"test.max_time_s: {test.max_time_s:g} s ends the run before the gate "
                          f"opens at rest_time_s = {test.rest_time_s:g} s (expected more)")
    seed = case.simulation.seed
    geom = FunnelGeometry(case)
    brim = wants_strike_off(case)
    poured = overfill(case) if brim else 1.0
    elements, pos, hopper_top, walls = fill_scene(
        case, geom, lambda c, g, rng: fill(c, g, rng, overfill=poured))
    has_hopper = "hopper" in walls.names
    sample_height = max(geom.fill_height, float(np.max(pos[:, -1] + elements.outer_radius)))
    struck, gate_at = None, test.rest_time_s
    if brim:
        struck = settle_and_strike_off(case, pos, elements, walls, geom.fill_height,
                                       reference_mass(case, geom.measure(geom.fill_height)),
                                       test.rest_time_s, geom.fill_height, log=log,
                                       progress=progress,
                                       container=lambda: geom.walls(geom.height),
                                       run_height=geom.fill_height)
        elements, walls, has_hopper = struck.elements, geom.walls(geom.height), False
        sim = restart(case, struck, walls, geom.fill_height, log)
        gate_at = sim.time
    else:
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

    def observables(snap):
        return {"mass_left": measure.mass_above(snap.position, snap.mass, gate_level)}

    half = 0.5 * geom.top_width
    bottom = removal_level(geom, gate_level)
    box_lo = (-half, 0.0, bottom) if dim == 3 else (-half, bottom)
    box_hi = (half, geom.depth, hopper_top) if dim == 3 else (half, hopper_top)
    recorder = FunnelRecorder(case, sim, KIND, box_lo, box_hi, observables=observables)
    if struck is not None:
        recorder.prelude = struck.outcome()     # the run's checkpoints hold the sample
    discharge = DischargeMonitor(geom, total_mass, test.empty_mass_fraction,
                                 test.blocked_after_s, case.output.observable_interval_s,
                                 remove=recorder.remove, gate_level=gate_level,
                                 draining_speed=1e-3 * test.draining_speed_mm_s)
    gate = GateOpening(gate_at, discharge, total_mass, thickness, log=log)
    if test.gate_opens:
        gate.attach(sim)
        t_end = gate_at + (test.max_time_s - test.rest_time_s)
    else:
        t_end = gate_at + test.blocked_after_s
    discharge.attach(sim)

    status, wall = recorder.run(sim, progress, until=t_end)
    discharge.count_particle_steps(sim)

    st = sim.state
    mass_left = discharge.mass_left(st.position, st.mass)
    clear = outlet_clear(st.position, st.outer_radius, geom, gate_level) if st.n else True
    opened_at = discharge.opened_at
    if status.ended_by in ("empty", "blocked"):
        ended_by = status.ended_by
    else:
        ended_by = "gate_closed" if not test.gate_opens else "max_time"
    # t_v (EN 12350-9): until one first sees down through the outlet; the mass-based time
    # (mass left down to empty_mass_fraction) beside it. Neither for a blocked run.
    light = discharge.light_at - opened_at if discharge.light_at is not None else None
    flow_time = light if ended_by == "empty" else None
    flow_time_mass = discharge.detector.flow_time if ended_by == "empty" else None
    blocked = ended_by == "blocked"
    self_compacting = True if ended_by == "empty" else False if blocked else None
    cls = vf_class(flow_time)
    hist = recorder.history
    rate = None
    if opened_at is not None:
        rate = steady_discharge_rate(hist["time"], hist["mass_left"], total_mass)
    rest = gate.rest
    rho_b = rest.get("bulk_density")
    res = base_results(case, KIND, sim, wall, ended_by, recorder, seed)
    # base_results counts the elements left at the end; this run starts with more
    res["elements"] = int(len(elements.radius))
    res["particle_steps_per_s"] = discharge.particle_steps / wall if wall > 0 else None
    res.update({
        "flow_time_s": flow_time,
        "flow_time_mass_s": flow_time_mass,
        "blocked": blocked,
        "mass_left_kg": mass_left,
        "mass_total_kg": total_mass,
        "mass_left_fraction": mass_left / total_mass,
        "self_compacting": self_compacting,
        "vf_class": cls,
        "verdict": verdict(ended_by, flow_time, cls, mass_left, total_mass, clear,
                           flow_time_mass),
        "outlet_clear_at_end": clear,
        "light_through_s": light,
        "gate_opened_at_s": opened_at,
        "stopped_at_s": discharge.detector.verdict_time,
        "discharge_rate_kg_s": rate,
        "beverloo_rate_kg_s": beverloo_rate(rho_b, geom, d_core, case.simulation.gravity_m_s2,
                                            thickness),
        "bulk_density_kg_m3": rho_b,
        "mean_speed_at_opening_mm_s": rest["speed"] * 1e3 if "speed" in rest else None,
        "filling_top_mm": rest["top"] * 1e3 if "top" in rest else None,
        "outlet_width_in_diameters": geom.outlet_width / d_out,
        "mean_outer_diameter_mm": d_out * 1e3,
        "mean_core_diameter_mm": d_core * 1e3,
        "elements_at_end": int(st.n),
        "elements_removed": int(discharge.removed),
        "hopper_height_mm": (hopper_top - geom.height) * 1e3 if (has_hopper or brim) else 0.0,
        "filled_to_brim": struck is not None,
        "fill_at_rest_s": gate_at,
        "poured_elements": struck.poured if struck else int(len(elements.radius)),
        "fill_wall_time_s": struck.fill_wall_time_s if struck else None,   # not in wall_time_s
        "struck_off_elements": struck.struck if struck else 0,
        "struck_mass_kg": struck.struck_mass_kg if struck else None,
        "reference_mass_kg": struck.target_mass_kg if struck else None,
        "mass_scale_factor": struck.mass_scale_factor if struck else 1.0,
        "mass_scale_factors": list(struck.mass_scale_factors) if struck else [],
        "strike_off_passes": struck.strike_off_passes if struck else 0,
        "out_of_plane_thickness_mm": thickness * 1e3 if thickness is not None else None,
    })
    recorder.finish(res)
    if log is not None:
        log(res["verdict"])
    return res
