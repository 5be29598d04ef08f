"""The slump-flow test (EN 12350-8 / ASTM C1611; PHYSICS §6), in 2D and 3D: the run.

The cone is filled (``geometry``), the fill settles under gravity with the cone in place for
``fill_settle_time_s``, then ``schedule.ConeLift`` raises and removes the cone and
``schedule.FlowCeased`` ends the run once the flow has ceased (ended_by "flow_ceased") and
the cone is clear; otherwise it stops at fill + lift + ``max_time_s`` (ended_by
"max_time"). With ``test.strike_off`` (the default) the cone is filled to the brim first
(``strike_off``: poured over, settled until at rest, struck off, masses scaled to ρ·V,
then re-settled in the closed cone as the run simulates it and struck off again until the
scaling no longer moves it; the scene's prelude, checkpointed and resumed like the run) and lifted at once; without it the
sample keeps the mix's count for the cone's volume and ``filled_height_mm`` reports where
its top settled. ``measurements`` gives the result keys (DESIGN.md).
"""
from __future__ import annotations

import numpy as np

from ...case import Case
from ...results import base_results
from ..common import make_simulation
from ..strike_off import overfill as overfill_of, reference_mass, restart, settle_and_strike_off, \
    wants_strike_off
from ..filling import fill_scene
from ..recording import Recorder
from .geometry import ConeGeometry, fill, settled_height_estimate
from .measurements import final_measurements, deposit_shape, observables, t500
from .schedule import ConeLift, FlowCeased

KIND = "slump"


def end_time(case: Case) -> float:
    """Simulated time at which the run stops at the latest, s (fill + lift + max time)."""
    t = case.test
    return t.fill_settle_time_s + t.lift_time_s + t.max_time_s


def run(case: Case, log=None, progress=None) -> dict:
    """Run the slump-flow scene; returns the result object (DESIGN.md keys)."""
    test, dim = case.test, case.simulation.dimension
    seed = case.simulation.seed
    geom = ConeGeometry(case)
    brim = wants_strike_off(case)
    overfill = overfill_of(case) if brim else 1.0
    elements, pos, hopper_top, walls = fill_scene(
        case, geom, lambda c, g, rng: fill(c, g, rng, overfill=overfill))
    has_hopper = "hopper" in walls.names
    sample_height = settled_height_estimate(geom, elements)
    struck = None
    if brim:
        # fill to the brim: settle in the cone and hopper, strike off, lift at once
        if log is not None:
            log(f"poured {len(elements.radius)} elements ({overfill:g}× the mix's count) into "
                f"the cone and a hopper up to {hopper_top * 1e3:.0f} mm; settling "
                f"{test.fill_settle_time_s:g} s, then striking off at the brim")
        struck = settle_and_strike_off(case, pos, elements, walls, geom.height,
                                       reference_mass(case, geom.measure),
                                       test.fill_settle_time_s, sample_height, log=log,
                                       progress=progress,
                                       container=lambda: geom.walls(geom.height),
                                       run_height=geom.height)
        walls, has_hopper = geom.walls(geom.height), False
        sim = restart(case, struck, walls, geom.height, log)
    else:
        sim = make_simulation(case, pos, elements, walls, sample_height=sample_height, log=log)
    if log is not None and not brim:
        log(f"filled {sim.state.n} elements into the cone"
            + (f" and a hopper up to {hopper_top * 1e3:.0f} mm" if has_hopper else "")
            + f"; settling {test.fill_settle_time_s:g} s, lift {test.lift_time_s:g} s")

    total_mass = float(np.sum(sim.state.mass))
    lift = ConeLift(sim.time if brim else test.fill_settle_time_s, test.lift_time_s,
                    geom.height / test.lift_time_s,
                    lifted=("cone", "hopper") if has_hopper else ("cone",), centre=geom.centre,
                    total_mass=total_mass, log=log)
    lift.attach(sim)
    half = 0.5 * test.si("base_plate_size_mm")
    box_lo = (-half,) * (dim - 1) + (0.0,)
    box_hi = (half,) * (dim - 1) + (hopper_top,)
    recorder = Recorder(case, sim, KIND, box_lo, box_hi, observables=observables(geom))
    if struck is not None:
        recorder.prelude = struck.outcome()     # the run's checkpoints hold the sample
    ceased = FlowCeased(lift, total_mass, test.si("flow_ceased_speed_mm_s"),
                        test.flow_ceased_hold_s, every_s=case.output.observable_interval_s,
                        deposit=deposit_shape(geom))
    ceased.attach(sim)

    status, wall = recorder.run(sim, progress, until=lift.end + test.max_time_s)
    ended_by = "flow_ceased" if status.ended_by == "flow_ceased" else "max_time"

    st = sim.state
    final, prof_x, prof_h = final_measurements(st.position, st.outer_radius, dim, geom, test)
    settled = lift.settled_height
    res = base_results(case, KIND, sim, wall, ended_by, recorder, seed)
    res.update(final)
    res.update({
        "t500_s": t500(recorder.history, lift.start, dim, geom),
        "filled_height_mm": settled * 1e3 if settled is not None else None,
        # the drop from the settled fill, not from the cone's top (docs/scenes.md: with the
        # placeholder bond the fill settles below the cone's top, which the slump includes)
        "slump_from_filled_mm": ((settled * 1e3 - final["final_height_mm"])
                                 if settled is not None else None),
        "flow_ceased_at_s": ceased.ceased_at if ended_by == "flow_ceased" else None,
        # "mean_speed" or "deposit_at_rest" (its front and height stopped; schedule.py)
        "flow_ceased_by": ceased.ceased_by if ended_by == "flow_ceased" else None,
        "lift_started_at_s": lift.start,
        "mean_speed_at_lift_mm_s": (lift.settled_speed * 1e3 if lift.settled_speed is not None
                                    else None),
        "hopper_height_mm": (hopper_top - geom.height) * 1e3 if (has_hopper or brim) else 0.0,
        "total_mass_kg": total_mass,
        "reference_mass_kg": reference_mass(case, geom.measure),
        "struck_off_elements": struck.struck if struck else 0,
        "struck_mass_kg": struck.struck_mass_kg if struck else None,
        "mass_scale_factor": struck.mass_scale_factor if struck else 1.0,
        "mass_scale_factors": list(struck.mass_scale_factors) if struck else [],
        "strike_off_passes": struck.strike_off_passes if struck else 0,
        "filled_to_brim": struck is not None,
        "poured_elements": struck.poured if struck else int(sim.state.n),
        # the brim-full fill's settling (the prelude) is not in wall_time_s, which times
        # the recorded run: a 3D pour of twice the sample from a 2 m hopper is a large share
        "fill_wall_time_s": struck.fill_wall_time_s if struck else None,
        "reference_diameter_mm": 2e3 * geom.bottom_radius,
        "reference_height_mm": geom.height * 1e3,
    })
    recorder.finish({**res, "profile_position_m": prof_x, "profile_height_m": prof_h})
    return res
