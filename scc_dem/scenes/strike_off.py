"""Filling to the brim, as EN 12350-8/-9 do: pour more than the container holds, let it
settle with the container closed, strike off what stands above the brim.

Why: the elements carry no volume for the void paste (docs/model.md §1), so the mix's count
for the container's volume settles well below its top (2D: 155 of 300 mm in the cone), and
two thirds of a reported slump then existed before the cone was lifted. Here the container
is filled with ``OVERFILL`` times the mix's count (the rest stands in a hopper above it),
settles for the scene's settling time and on until it is at rest (mean speed below
2 mm/s for 0.1 s, at most 4 s), and every element whose centre is above the brim is
removed. The sample's mass is then compared with ρ·V, the mass of the container's volume of
the mix, and the element masses are scaled by ρ·V / M so that the sample weighs what the
standard's sample weighs (the packing of elements decides how many fit; the density scaling
keeps the bulk density, and so ρ·g·h, the stresses that drive the flow). The factor is
reported (``mass_scale_factor``), with the mass before it (``struck_mass_kg``) beside ρ·V.

The settling runs in a simulation of its own, without a run file: the scene's prelude
(``prelude``), checkpointed like the run and resumed by ``--resume`` to the same struck-off
sample, bit for bit; the sample then goes into the run's checkpoints, so a resume from one
of those skips the settling. The scene's run starts from the struck-off sample (positions
and velocities; contact history starts anew, the bridges re-form at once since the layers
touch).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Elements, make_simulation, out_of_plane_thickness
from .prelude import Prelude, PreludeOutcome

#: How many times the mix's element count for the container's volume is poured in: the
#: elements pack denser than the mix's grains (their paste layers interpenetrate and carry
#: no void paste), 1.5× settled below the brim of the small 2D cone.
OVERFILL = 2.0
#: Element masses are scaled only within these bounds (outside them the fill is reported as
#: too loose or too dense instead of being forced to ρ·V).
MASS_SCALE_BOUNDS = (0.4, 2.5)
#: The fill is at rest when its mean speed √(2KE/M) stays below this (m/s) for REST_HOLD_S;
#: the settling runs at least the scene's settling time and at most MAX_SETTLE_S.
REST_SPEED, REST_HOLD_S, MAX_SETTLE_S = 2e-3, 0.1, 4.0


@dataclass
class StruckSample:
    positions: np.ndarray
    velocities: np.ndarray
    elements: Elements
    poured: int                   # elements poured in
    struck: int                   # elements removed above the brim
    struck_mass_kg: float         # sample mass after the strike-off, before the scaling
    target_mass_kg: float         # ρ·V of the container
    mass_scale_factor: float      # applied to every element's mass
    settled_top_m: float          # highest element top before the strike-off
    settled_at_s: float           # when the fill was at rest

    VALUES = ("poured", "struck", "struck_mass_kg", "target_mass_kg", "mass_scale_factor",
              "settled_top_m", "settled_at_s")

    def outcome(self) -> PreludeOutcome:
        """The sample as the prelude's outcome (for ``recorder.prelude``: the run's
        checkpoints hold it)."""
        e = self.elements
        return PreludeOutcome(PRELUDE, {"position": self.positions, "velocity": self.velocities,
                                        "radius": e.radius, "layer": e.layer, "mass": e.mass},
                              {k: getattr(self, k) for k in self.VALUES})

    @classmethod
    def from_outcome(cls, outcome: PreludeOutcome) -> "StruckSample":
        a, v = outcome.arrays, outcome.values
        return cls(a["position"], a["velocity"], Elements(a["radius"], a["layer"], a["mass"]),
                   **{k: v[k] for k in cls.VALUES})


#: The prelude's name in the checkpoints.
PRELUDE = "strike_off"


def settle_and_strike_off(case, positions, elements: Elements, walls, brim: float,
                          target_mass: float, settle_time: float, sample_height: float,
                          log=None, progress=None) -> StruckSample:
    """Settle ``elements`` (at ``positions``) in ``walls`` for ``settle_time`` s and on until
    at rest, remove those whose centre is above ``brim`` (m), and scale the masses of the
    rest to ``target_mass`` (kg, within MASS_SCALE_BOUNDS). Checkpointed and resumed as the
    scene's prelude (module docstring)."""
    prelude = Prelude(case, PRELUDE)
    saved = prelude.saved_outcome()
    if saved is not None:
        struck = StruckSample.from_outcome(saved)
        if log is not None:
            log(f"resuming after the strike-off (from the checkpoint): {len(struck.positions)} "
                f"elements at rest at t = {struck.settled_at_s:.2f} s, masses × "
                f"{struck.mass_scale_factor:.3f}")
        return struck
    sim = make_simulation(case, positions, elements, walls, sample_height=sample_height, log=log)
    # the loop's state: the sim.run it is in (until), whether the rest watch is on, and for
    # how long the fill has been at rest (quiet, s); a checkpoint holds it
    resumed = prelude.saved_state()
    watch = resumed or {"until": float(settle_time), "watching": False, "quiet": 0.0}
    checkpointing = prelude.start(sim, watch, progress)
    if log is not None and resumed is not None:
        log(f"resuming the settling at t = {sim.time:.3f} s (from the checkpoint)")
    st = sim.state
    total = float(np.sum(st.mass))
    while True:
        sim.run(until=watch["until"], progress=checkpointing)
        if watch["watching"]:
            at_rest = np.sqrt(2 * st.kinetic_energy() / total) < REST_SPEED
            watch["quiet"] = watch["quiet"] + 0.5 * REST_HOLD_S if at_rest else 0.0
        if not (sim.time < MAX_SETTLE_S and watch["quiet"] < REST_HOLD_S):
            break
        watch["watching"] = True
        watch["until"] = sim.time + 0.5 * REST_HOLD_S
    z = st.position[:, -1]
    top = float(np.max(z + st.outer_radius))
    keep = z <= brim
    kept = Elements(st.radius[keep].copy(), st.layer[keep].copy(), st.mass[keep].copy())
    mass = float(np.sum(kept.mass))
    factor = target_mass / mass if mass > 0 else 1.0
    applied = float(np.clip(factor, *MASS_SCALE_BOUNDS))
    kept.mass *= applied
    if log is not None:
        log(f"at rest at t = {sim.time:.2f} s; struck off {int((~keep).sum())} of {st.n} "
            f"elements above the brim "
            f"({brim * 1e3:.0f} mm; settled top {top * 1e3:.0f} mm); sample {mass:.3f} kg "
            f"against ρ·V = {target_mass:.3f} kg: masses × {applied:.3f}"
            + ("" if applied == factor else f" (needed {factor:.3f}, outside the bounds)"))
    struck = StruckSample(st.position[keep].copy(), st.velocity[keep].copy(), kept, st.n,
                          int((~keep).sum()), mass, target_mass, applied, top, sim.time)
    prelude.finish()
    return struck


def wants_strike_off(case) -> bool:
    """The scene fills to the brim: ``test.strike_off``, unless it starts from a given packing
    (``[initial] state``)."""
    given = getattr(case, "initial", None) is not None and bool(case.initial.state)
    return bool(case.test.strike_off) and not given


def reference_mass(case, measure: float) -> float:
    """ρ·V, kg: the mass of a container's volume of the mix (``measure``: m³ in 3D; in 2D the
    plane section, m², times the disc thickness)."""
    rho = case.mix_result.mixture_density_kg_m3
    if case.simulation.dimension == 2:
        measure *= out_of_plane_thickness(case)
    return rho * measure


def restart(case, struck: StruckSample, walls, sample_height: float, log=None):
    """The scene's Simulation from the struck-off sample: positions, velocities, scaled
    masses; its clock goes on from the settling."""
    sim = make_simulation(case, struck.positions, struck.elements, walls,
                          sample_height=sample_height, log=log)
    sim.state.velocity[:] = struck.velocities
    sim.step = int(round(struck.settled_at_s / sim.dt))
    sim.time = sim.step * sim.dt
    return sim
