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

The sample is then settled again before the lift: the first pass compressed it under the
heavier, unscaled weight, in a simulation whose grain stiffness k_A came from the hopper's
top; scaled and handed to the run as it was, its soft paste layers (zone B) decompressed at
once and it sprang up — 14 % above the brim within 0.07 s of the lift in the small 2D cone
with a soft-layered paste (two_phase_bingham, α_0 = 1000, α_1 = 3), 11 % in 3D —, so the
released sample was taller and heavier than the standard's, and the lift began with a jolt.
Each later pass builds the simulation the run will use (``restart``: the scaled masses,
``make_simulation`` with the container's height, so the run's k_A and time step), in the
container alone, closed (no hopper), runs it for at least RESETTLE_MIN_S and on until at
rest (the same criterion; at most RESETTLE_MAX_S), strikes off what rose above the brim
and rescales the masses to ρ·V. The passes stop once a pass's factor is within
STRIKE_TOLERANCE (2 %) of 1 — the sample then hardly moved — or after MAX_PASSES (3).
``mass_scale_factor`` is the passes' product, ``mass_scale_factors`` each pass's,
``strike_off_passes`` how many ran, and ``struck_mass_kg`` the final sample's mass before
any scaling (so ``mass_scale_factor × struck_mass_kg`` is the sample's mass). The
alternatives were set aside: scaling the masses before the first settling (the count that
the brim holds is only known after it), or carrying the settling's contacts into the run
(the stiffness and masses would still change at the handover); re-settling in the run's
own simulation removes the cause, and the run's start from the last pass (contact history
anew) measured no jolt (kinetic energy 1·10⁻⁷ J over 0.07 s with the cone held).

The settling runs in a simulation of its own (one per pass), without a run file: the
scene's prelude (``prelude``), checkpointed like the run and resumed by ``--resume`` to the
same struck-off sample, bit for bit (the loop state holds the pass and what the passes
before found; a resume in a later pass rebuilds that pass's simulation from the
checkpoint's elements, ``Prelude.saved_engine``); the sample then goes into the run's
checkpoints, so a resume from one of those skips the settling. The scene's run starts from
the last pass's sample (positions and velocities; contact history starts anew, the bridges
re-form at once since the layers touch).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SccDemError
from .common import Elements, make_simulation, out_of_plane_thickness
from .prelude import Prelude, PreludeOutcome

#: How many times the mix's element count for the container's volume is poured in, unless
#: the scene or ``test.overfill`` says otherwise: the elements pack denser than the mix's
#: grains (their paste layers interpenetrate and carry no void paste), 1.5× settled below
#: the brim of the small 2D cone; the 2D funnels keep 1.37× the mix's count, the 3D cones
#: and funnels 0.87–1.03× (a scene may pour less where it measured that it may:
#: vfunnel.scene.OVERFILL_3D).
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
    struck: int                   # elements removed above the brim, all passes
    struck_mass_kg: float         # the sample's mass before any scaling (its elements' own)
    target_mass_kg: float         # ρ·V of the container
    mass_scale_factor: float      # applied to every element's mass: the passes' product
    settled_top_m: float          # highest element top before the first strike-off
    settled_at_s: float           # when the fill was at rest (the end of the last pass)
    strike_off_passes: int = 1    # settle-and-strike passes (the first with the hopper)
    mass_scale_factors: tuple = ()    # each pass's factor
    struck_per_pass: tuple = ()       # elements struck off in each pass
    tops_m: tuple = ()                # highest element top before each pass's strike-off
    fill_wall_time_s: float | None = None   # the settling's wall time, all passes, s

    VALUES = ("poured", "struck", "struck_mass_kg", "target_mass_kg", "mass_scale_factor",
              "settled_top_m", "settled_at_s")
    # (optional: a checkpoint written before they were kept lacks them)
    PASSES = ("strike_off_passes", "mass_scale_factors", "struck_per_pass", "tops_m",
              "fill_wall_time_s")

    def outcome(self) -> PreludeOutcome:
        """The sample as the prelude's outcome (for ``recorder.prelude``: the run's
        checkpoints hold it)."""
        e = self.elements
        values = {k: getattr(self, k) for k in self.VALUES}
        values.update({k: (list(v) if isinstance(v, tuple) else v)
                       for k in self.PASSES for v in [getattr(self, k)]})
        return PreludeOutcome(PRELUDE, {"position": self.positions, "velocity": self.velocities,
                                        "radius": e.radius, "layer": e.layer, "mass": e.mass},
                              values)

    @classmethod
    def from_outcome(cls, outcome: PreludeOutcome) -> "StruckSample":
        a, v = outcome.arrays, outcome.values
        # (a checkpoint written before the passes holds one pass and no per-pass lists)
        passes = {k: (tuple(v[k]) if isinstance(v[k], list) else v[k])
                  for k in cls.PASSES if k in v}
        return cls(a["position"], a["velocity"], Elements(a["radius"], a["layer"], a["mass"]),
                   **{k: v[k] for k in cls.VALUES}, **passes)


#: The prelude's name in the checkpoints.
PRELUDE = "strike_off"
#: The passes after the first (module docstring): each re-settles the struck-off, rescaled
#: sample in the closed container as the run will hold it, for at least RESETTLE_MIN_S and
#: on until at rest (REST_SPEED, REST_HOLD_S), at most RESETTLE_MAX_S; the passes end once
#: a pass's factor is within STRIKE_TOLERANCE of 1, or after MAX_PASSES.
RESETTLE_MIN_S, RESETTLE_MAX_S = 0.1, 1.0
STRIKE_TOLERANCE, MAX_PASSES = 0.02, 3


def settle_and_strike_off(case, positions, elements: Elements, walls, brim: float,
                          target_mass: float, settle_time: float, sample_height: float,
                          log=None, progress=None, container=None,
                          run_height: float | None = None) -> StruckSample:
    """Settle ``elements`` (at ``positions``) in ``walls`` for ``settle_time`` s and on until
    at rest, remove those whose centre is above ``brim`` (m), and scale the masses of the
    rest to ``target_mass`` (kg, within MASS_SCALE_BOUNDS); then, with ``container`` (a
    callable giving the closed container's walls as the run has them), re-settle the sample
    as the run will simulate it (``make_simulation`` with ``sample_height = run_height``),
    strike off and rescale again, until the factor is within STRIKE_TOLERANCE of 1 or
    MAX_PASSES passes are done. Checkpointed and resumed as the scene's prelude (module
    docstring)."""
    prelude = Prelude(case, PRELUDE)
    saved = prelude.saved_outcome()
    if saved is not None:
        struck = StruckSample.from_outcome(saved)
        if log is not None:
            log(f"resuming after the strike-off (from the checkpoint): {len(struck.positions)} "
                f"elements at rest at t = {struck.settled_at_s:.2f} s, masses × "
                f"{struck.mass_scale_factor:.3f}")
        return struck
    run_height = sample_height if run_height is None else float(run_height)
    # the loop's state: the pass, the sim.run it is in (until), whether the rest watch is
    # on, for how long the fill has been at rest (quiet, s), when the pass ends at the
    # latest (limit, s) and what the passes before found (done); a checkpoint holds it
    resumed = prelude.saved_state()
    watch = resumed or {"pass": 1, "until": float(settle_time), "watching": False,
                        "quiet": 0.0, "limit": MAX_SETTLE_S, "done": []}
    watch.setdefault("pass", 1)               # (a checkpoint written before the passes)
    watch.setdefault("limit", MAX_SETTLE_S)
    watch.setdefault("done", [])
    if watch["pass"] == 1:
        # the pour settles under the mixture's whole weight: with the paste's pressure on,
        # the contacts feel a tenth of it and the film's squeeze damping resists the
        # compaction, so a 3D hopper of grains at s = 6 was still settling at its 4 s cap,
        # and with the film's viscosity at 25 Pa·s it was still in its first pass after
        # 16 min (the field and the film are properties of the sample, not of how it was
        # packed); the later passes, in the run's own simulation, re-settle it with both
        sim = make_simulation(case, positions, elements, walls, sample_height=sample_height,
                              log=log, paste_pressure=False, film_viscosity=False)
    else:
        # resuming in a later pass: its simulation as the pass built it, from the sample
        # the checkpoint holds (the same elements, masses, so the same time step)
        eng = prelude.saved_engine()
        sim = make_simulation(case, eng["state/position"],
                              Elements(eng["state/radius"], eng["state/layer"],
                                       eng["state/mass"]),
                              container(), sample_height=run_height, log=log)
    checkpointing = prelude.start(sim, watch, progress)
    if log is not None and resumed is not None:
        log(f"resuming the settling at t = {sim.time:.3f} s (from the checkpoint)")
    done = watch["done"]
    while True:
        _settle(sim, watch, checkpointing)
        st = sim.state
        z = st.position[:, -1]
        top = float(np.max(z + st.outer_radius))
        if watch["pass"] == 1 and top < brim:
            # nothing to strike off: the masses would be scaled up to ρ·V in a container
            # that is not full, and the slump or discharge measured from a brim never reached
            raise SccDemError(
                f"{case.source}: test.overfill: the settled fill's top "
                f"({top * 1e3:.1f} mm) stands below the brim ({brim * 1e3:.1f} mm) after "
                f"{sim.time:.2f} s (expected above it: pour more)")
        keep = z <= brim
        kept = Elements(st.radius[keep].copy(), st.layer[keep].copy(), st.mass[keep].copy())
        mass = float(np.sum(kept.mass))
        factor = target_mass / mass if mass > 0 else 1.0
        applied = float(np.clip(factor, *MASS_SCALE_BOUNDS))
        kept.mass *= applied
        if log is not None:
            log(f"pass {watch['pass']}: at rest at t = {sim.time:.2f} s; struck off "
                f"{int((~keep).sum())} of {st.n} elements above the brim "
                f"({brim * 1e3:.0f} mm; settled top {top * 1e3:.1f} mm); sample {mass:.4g} kg "
                f"against ρ·V = {target_mass:.4g} kg: masses × {applied:.4f}"
                + ("" if applied == factor else f" (needed {factor:.3f}, outside the bounds)"))
        done.append({"poured": int(st.n), "struck": int((~keep).sum()), "mass": mass,
                     "factor": applied, "top": top, "time": float(sim.time)})
        sample = StruckSample(st.position[keep].copy(), st.velocity[keep].copy(), kept,
                              done[0]["poured"], 0, 0.0, target_mass, 1.0, done[0]["top"],
                              float(sim.time))
        if (container is None or watch["pass"] >= MAX_PASSES
                or (watch["pass"] > 1 and abs(applied - 1.0) <= STRIKE_TOLERANCE)
                or applied != factor):
            break
        # the next pass: the run's simulation of the sample (scaled masses, the stiffness
        # from the container's height), the container still closed
        sim = restart(case, sample, container(), run_height, log)
        watch.update({"pass": watch["pass"] + 1, "until": sim.time + RESETTLE_MIN_S,
                      "watching": False, "quiet": 0.0, "limit": sim.time + RESETTLE_MAX_S})
        checkpointing = prelude.switch(sim, progress)
    total = float(np.prod([d["factor"] for d in done]))
    sample.struck = int(sum(d["struck"] for d in done))
    sample.mass_scale_factor = total
    sample.struck_mass_kg = float(np.sum(sample.elements.mass)) / total
    sample.strike_off_passes = len(done)
    sample.mass_scale_factors = tuple(d["factor"] for d in done)
    sample.struck_per_pass = tuple(d["struck"] for d in done)
    sample.tops_m = tuple(d["top"] for d in done)
    sample.fill_wall_time_s = prelude.wall_time()
    prelude.finish()
    return sample


def _settle(sim, watch: dict, checkpointing) -> None:
    """Run ``sim`` on from ``watch`` (the loop's state) until the fill is at rest (its mean
    speed below REST_SPEED for REST_HOLD_S, sampled every half hold) or the pass's limit."""
    total = float(np.sum(sim.state.mass))
    while True:
        sim.run(until=watch["until"], progress=checkpointing)
        if watch["watching"]:
            at_rest = np.sqrt(2 * sim.state.kinetic_energy() / total) < REST_SPEED
            watch["quiet"] = watch["quiet"] + 0.5 * REST_HOLD_S if at_rest else 0.0
        if not (sim.time < watch["limit"] and watch["quiet"] < REST_HOLD_S):
            break
        watch["watching"] = True
        watch["until"] = sim.time + 0.5 * REST_HOLD_S


def overfill(case, default: float = OVERFILL) -> float:
    """How many times the mix's count a brim-full fill pours: ``test.overfill`` when given,
    else the scene's ``default``."""
    given = getattr(case.test, "overfill", None)
    return float(given) if given is not None else float(default)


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
