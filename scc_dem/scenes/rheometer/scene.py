"""The virtual rheometer run: fill the box, consolidate at each normal stress, shear at each
rate, fit.

1. Fill: the mix's element count for the box's volume of sample (``filling``), without
   gravity — the piston, not the weight, loads the sample, so the stress is the same at
   every height.
2. Consolidate in a box of one piece under the servo-controlled piston at the first
   normal stress; then the box splits at the middle of the consolidated height.
3. For each normal stress σ (consolidation_time_s at σ, then settle_time_s) and each rate
   γ̇ (nominal, V = γ̇·H with H the sample height): the upper half moves by
   shear_travel_diameters at V — back and forth on alternate stages — and the shear stress
   τ = F_x(upper half + piston)/A and the normal stress are averaged over the end of the
   travel.
4. Fits (``fit_flow_curve``): at each σ the Bingham line τ = τ0(σ) + η_app·γ̇; across σ,
   on the quasi-static strength τ_s(σ) (τ at the lowest rate), τ_s = c + μ_eff·σ and the
   exponent n = d ln τ_s / d ln σ (0: a yield-stress fluid, 1: purely frictional).
   docs/rheometer.md gives the method and its references.

Checkpoints and ``--resume``: steps 1–2 up to the split are the scene's prelude
(``scenes.prelude``; its outcome, the consolidated packing, goes into the run's
checkpoints), step 3 is ``protocol.ShearProtocol``, whose state says which ``sim.run`` it
is in; either resumes from a checkpoint to the flow curve of the uninterrupted run, bit for
bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...case import Case
from ...contact.bingham import paste_area
from ...engine import Simulation
from ...results import base_results
from ..common import element_count, make_simulation, out_of_plane_thickness, sample_elements
from ..filling import fill_container
from ..prelude import Prelude, PreludeOutcome
from ..recording import Recorder
from .geometry import ShearBox
from .protocol import CONSOLIDATED, CONSOLIDATED_HOLD_S, ShearProtocol, consolidate, \
    new_consolidation
from .schedule import PistonServo, wall_rows

KIND = "rheometer"
SERVO_EVERY_STEPS = 20
#: Gap between the box's halves, in smallest outer radii (geometry.ShearBox.shear_walls): without
#: it elements are cut between the rims (core overlaps beyond the guard in 3D).
RING_GAP = 0.5
#: Height whose weight sets the grain stiffness (grain_stiffness): the Abrams cone's, m.
SLUMP_COLUMN_M = 0.300
#: Piston speed limit, in √(σ_min/ρ) (the speed whose momentum flux equals the stress).
PISTON_SPEED_FACTOR = 0.05
#: (CONSOLIDATED, CONSOLIDATED_HOLD_S, when the sample counts as consolidated: protocol.py)
__all__ = ["CONSOLIDATED", "CONSOLIDATED_HOLD_S", "KIND", "end_time", "fit_flow_curve",
           "run", "yield_stress_at"]
#: Extra settling under gravity after the fill's free-fall time, s.
SETTLE_EXTRA_S = 0.1
#: n = d ln τ0 / d ln σ below this: a yield-stress fluid; above FRICTIONAL: frictional.
YIELD_STRESS_FLUID, FRICTIONAL = 0.25, 0.75


class _Container:
    """The shear box as ``filling.fill_container`` sees it (height: the sample's)."""

    def __init__(self, box: ShearBox, height: float):
        self.box, self.height = box, height

    def inside(self, margin, top):
        return self.box.inside(margin, top)

    def bounds(self, top):
        return self.box.bounds(top)

    def hopper_section(self, margin):
        w = self.box.width - 2 * margin
        return w if self.box.dimension == 2 else math.pi * w * w / 4.0


def mean_outer_diameter(case: Case) -> float:
    s = float(case.simulation.coarse_grain)
    mr = case.mix_result
    return 2.0 * s * (mr.mean_core_radius_m + mr.paste_layer_thickness_m)


def fit_flow_curve(points: list[dict]) -> dict:
    """Bingham line per normal stress, and the pressure dependence of τ0 (module docstring).
    ``points``: dicts with normal_stress_target_pa, shear_rate_per_s, shear_stress_pa (a
    point marked ``preshear`` is left out: it measures the sample's peak, not its flow)."""
    by_p: dict[float, list] = {}
    for q in points:
        if q.get("preshear"):
            continue
        by_p.setdefault(q["normal_stress_target_pa"], []).append(q)
    lines = []
    for p, qs in by_p.items():
        rates = np.array([q["shear_rate_per_s"] for q in qs])
        tau = np.array([q["shear_stress_pa"] for q in qs])
        if len(set(rates.tolist())) >= 2:
            eta, tau0 = np.polyfit(rates, tau, 1)
        else:
            eta, tau0 = float("nan"), float(tau.mean())
        sigma = float(np.mean([q["normal_stress_pa"] for q in qs]))
        lines.append({"normal_stress_target_pa": p, "normal_stress_pa": sigma,
                      "yield_stress_pa": float(tau0), "plastic_viscosity_pa_s": float(eta)})
    # the pressure dependence is judged on the quasi-static strength, the stress at the
    # lowest rate at each σ: the Bingham intercept is an extrapolation that rate and inertia
    # effects at the higher rates can push anywhere (even below zero)
    for line, qs in zip(lines, by_p.values()):
        slow = min(qs, key=lambda q: q["shear_rate_per_s"])
        line["quasi_static_strength_pa"] = float(slow["shear_stress_pa"])
        line["quasi_static_rate_per_s"] = float(slow["shear_rate_per_s"])
    out = {"bingham": lines}
    if len(lines) >= 2:
        sig = np.array([b["normal_stress_pa"] for b in lines])
        t0 = np.array([b["quasi_static_strength_pa"] for b in lines])
        mu, c = np.polyfit(sig, t0, 1)
        out["friction_coefficient"] = float(mu)
        out["cohesion_pa"] = float(c)
        lo, hi = int(np.argmin(sig)), int(np.argmax(sig))
        if sig[lo] <= 0.0 or sig[hi] <= sig[lo]:
            # the piston never loaded the sample at some stress (or two stresses came out
            # equal): no pressure dependence can be judged from these points
            out["pressure_exponent"] = None
            out["behaviour"] = (f"normal stress not reached (measured {sig.min():.3g} to "
                                f"{sig.max():.3g} Pa): no pressure dependence judged")
        elif t0[lo] > 0 and t0[hi] > 0:
            n = math.log(t0[hi] / t0[lo]) / math.log(sig[hi] / sig[lo])
            out["pressure_exponent"] = float(n)
            out["behaviour"] = ("yield-stress fluid" if n < YIELD_STRESS_FLUID else
                                "frictional" if n > FRICTIONAL else "frictional–viscoplastic")
        else:
            out["pressure_exponent"] = None
            out["behaviour"] = "no strength measured"
    return out


def yield_stress_at(fit: dict, sigma: float) -> float:
    """The quasi-static strength at the normal stress ``sigma`` (Pa), from the fit's line
    τ_s = c + μ_eff·σ (or the one value measured)."""
    if "cohesion_pa" in fit:
        return fit["cohesion_pa"] + fit["friction_coefficient"] * sigma
    return fit["bingham"][0]["quasi_static_strength_pa"]


@dataclass
class BoxFill:
    """The shear box's sample as poured: sizes (m), the elements and where they fell."""
    d_out: float            # mean outer element diameter
    width: float            # box width (3D: ring diameter)
    area: float             # cross-section (2D: width × disc thickness)
    n: int
    elements: object        # common.Elements
    positions: np.ndarray
    fill_top: float         # the poured sample's top
    box: ShearBox           # walls 2 largest outer radii above it


def filled_box(case: Case) -> BoxFill:
    """The mix's element count for the box's volume of sample (``sample_height_diameters``),
    poured (``filling``) from the case's seed: the piston's and the gravity-loaded box's
    common start."""
    test, dim = case.test, case.simulation.dimension
    rng = np.random.default_rng(case.simulation.seed)
    d_out = mean_outer_diameter(case)
    width = test.box_width_diameters * d_out
    height = test.sample_height_diameters * d_out
    thickness = out_of_plane_thickness(case) if dim == 2 else None
    probe = ShearBox(dim, width, height)
    area = probe.area(thickness)
    n = element_count(case, area * height if dim == 3 else width * height)
    elements = sample_elements(case, n, rng)
    positions, fill_top = fill_container(_Container(probe, height), elements, rng, dim, "close")
    top = fill_top + 2.0 * float(elements.outer_radius.max())
    return BoxFill(d_out, width, area, n, elements, positions, fill_top, ShearBox(dim, width, top))


def run(case: Case, log=None, progress=None) -> dict:
    """Run the rheometer; returns the result object (flow curve, fits, behaviour)."""
    if case.test.loading == "gravity":
        from .gravity import run as run_gravity_loaded
        return run_gravity_loaded(case, log, progress)
    test, dim = case.test, case.simulation.dimension
    fill = filled_box(case)
    d_out, width, area, n = fill.d_out, fill.width, fill.area, fill.n
    elements, positions, fill_top, top, box = (fill.elements, fill.positions, fill.fill_top,
                                               fill.box.top, fill.box)
    sigma_max = max(test.normal_stresses_pa)
    rho = case.mix_result.mixture_density_kg_m3
    # k_A: the slump's rule (the weight of the Abrams cone's 300 mm column), so that the cell
    # measures the material the slump simulates; σ_max when that is larger
    g = case.simulation.gravity_m_s2 if case.simulation.gravity_m_s2 > 0 else 9.81
    stiff_height = max(SLUMP_COLUMN_M, sigma_max / (rho * g))
    # the piston moves slowly enough that the momentum it sets moving (ρv²) stays a small
    # part of the stress it is to hold
    max_speed = PISTON_SPEED_FACTOR * math.sqrt(min(test.normal_stresses_pa) / rho)
    # elements of one layer against the piston (its share of contacts, for the servo's gain)
    layer = (width / d_out) if dim == 2 else area / d_out ** 2
    mass = float(np.sum(elements.mass))
    budget = sigma_max * area * top + mass * max_speed ** 2

    def new_servo(sim):
        servo = PistonServo(test.normal_stresses_pa[0], area, max_speed, SERVO_EVERY_STEPS,
                            layer_count=layer, stiffness=paste_stiffness(sim),
                            damping=paste_damping(sim))
        servo.attach(sim)
        return servo

    # --- the prelude: the fill settles under gravity in a box of one piece, then the piston
    # consolidates it, without gravity, at the first normal stress
    consolidated = _consolidated(case, box, positions, elements, fill_top, stiff_height,
                                 budget, new_servo, log, progress)
    piston_z = float(consolidated.values["piston_height_m"])
    if log:
        log(f"consolidated at {consolidated.values['normal_stress_pa']:.0f} Pa: sample height "
            f"{piston_z * 1e3:.1f} mm ({piston_z / d_out:.1f} diameters), {n} elements")

    # --- the split box, from the consolidated state: the flow curve (protocol.py)
    sim = _split(case, consolidated.arrays["position"], consolidated.arrays["velocity"], box,
                 piston_z, elements, stiff_height, budget)
    servo = new_servo(sim)
    recorder = Recorder(case, sim, KIND, (0.0,) * dim, box.bounds(top)[1],
                        observables=lambda s: {"normal_stress_pa": servo.normal_stress or 0.0})
    recorder.prelude = consolidated          # the run's checkpoints hold the packing
    protocol = ShearProtocol(test, servo, lambda s: _piston_height(s, box),
                             lambda speed: budget + mass * speed ** 2, d_out, area, log=log)
    protocol.attach(sim)
    points, wall = recorder.run_protocol(sim, protocol.run, progress)

    fit = fit_flow_curve(points)
    res = base_results(case, KIND, sim, wall, "protocol_done", recorder, case.simulation.seed)
    res.update({
        "box_width_m": width, "sample_height_m": piston_z, "sample_area_m2": area,
        "bulk_density_kg_m3": mass / (area * piston_z),
        "mixture_density_kg_m3": rho,
        "flow_curve": points, **fit,
    })
    recorder.finish(res)
    return res


#: The prelude's name in the checkpoints.
PRELUDE = "consolidation"


def _consolidated(case, box: ShearBox, positions, elements, fill_top: float,
                  stiff_height: float, budget: float, new_servo, log, progress):
    """The prelude (``scenes.prelude``: checkpointed and resumed like the run): the fill
    settles under gravity in the box of one piece, then the servo consolidates it without
    gravity at the first normal stress. Its outcome (a ``PreludeOutcome``): the packing
    (position, velocity), ``piston_height_m`` and ``normal_stress_pa``."""
    prelude = Prelude(case, PRELUDE)
    saved = prelude.saved_outcome(log, "the consolidation")
    if saved is not None:
        return saved
    g = case.simulation.gravity_m_s2 if case.simulation.gravity_m_s2 > 0 else 9.81
    sim = make_simulation(case, positions, elements, box.consolidation_walls(box.top),
                          sample_height=stiff_height, log=log)
    # the loop's state: the step ("settle", then "consolidate") and its sim.run (until)
    resumed = prelude.saved_state()
    at = resumed or {"step": "settle", "until": math.sqrt(2.0 * fill_top / g) + SETTLE_EXTRA_S}
    servo = None
    if at["step"] == "consolidate":         # resumed there: as the settling left it
        _no_gravity(sim, budget)
        servo = new_servo(sim)
    checkpointing = prelude.start(sim, at, progress)
    if log and resumed is not None:
        log(f"resuming the {at['step']} step at t = {sim.time:.3f} s (from the checkpoint)")
    if at["step"] == "settle":
        sim.run(until=at["until"], progress=checkpointing)
        _no_gravity(sim, budget)
        _piston_onto_sample(sim, box)
        servo = new_servo(sim)
        at.update(step="consolidate", **new_consolidation(sim))
    consolidate(sim, servo, case.test.consolidation_time_s, checkpointing, at)
    prelude.finish()
    st, given = sim.state, sim.given_order()
    # in the order of the scene's elements, which the next simulation is built from
    return PreludeOutcome(PRELUDE, {"position": st.position[given],
                                    "velocity": st.velocity[given]},
                          {"piston_height_m": _piston_height(sim, box),
                           "normal_stress_pa": servo.normal_stress})


def paste_stiffness(sim: Simulation) -> float | None:
    """Zone-B stiffness (F_B0 + F_B1)/h of a mean element's contact with a wall (R* = R,
    h = δ), N/m (None: no paste, e.g. the Hooke law), for the servo's gain. The wall's, not
    a pair's (R* = R/2, h = 2δ): the piston meets the sample through wall contacts, 2× (2D)
    and 8× (3D) stiffer than a pair's — with the pair's the gain was that much too high and
    the servo swung the stress by ±3 kPa about a 30 Pa target."""
    p, st = sim.params, sim.state
    r_star = float(np.mean(st.radius))
    h = float(np.mean(st.layer))
    area = paste_area(p, r_star, 2.0 * r_star)      # as the kernel's wall contact
    k = (p.alpha0 + p.alpha1) * p.cs * area / h if h > 0 else 0.0
    return k if k > 0 else None


def paste_damping(sim: Simulation) -> float:
    """The film's normal dashpot 6πηR*²/h of a mean element's contact with a wall (R* = R,
    h = δ), N·s/m (0 without a paste viscosity), for the servo's gain: the piston's force
    answers its speed through it at once. At η = 5 Pa·s it is what the servo met first — a
    gain set from the springs alone made the piston's film force swing by ±3.5 kPa about a
    30 Pa target (each speed change the servo made came back as c·Δv)."""
    p, st = sim.params, sim.state
    if p.viscosity <= 0.0:
        return 0.0
    r_star = float(np.mean(st.radius))
    h = float(np.mean(st.layer))
    # as contact.bingham evaluates it, in 2D too (the squeeze film keeps the 3D form there)
    return 6.0 * math.pi * p.viscosity * r_star ** 2 / h if h > 0 else 0.0


def _piston_height(sim: Simulation, box: ShearBox) -> float:
    """Height of the piston face above the floor, m: the sample's height."""
    return box.top + float(sim.walls.displacement("piston")[2])


def _piston_onto_sample(sim: Simulation, box: ShearBox) -> None:
    """Lower the piston onto the settled sample's highest element top, so the servo starts
    in contact instead of spending its consolidation closing the gap at v_max (a few mm/s
    at the deposit's 30 Pa: 1.2 mm took ~0.2 s of the 1 s allowed)."""
    st = sim.state
    top = float(np.max(st.position[:, -1] + st.outer_radius))
    sim.walls.offset[wall_rows(sim.walls, ("piston",)), 2] = min(0.0, top - box.top)
    sim.walls.version += 1


def _no_gravity(sim: Simulation, budget: float) -> None:
    """The piston loads the sample; the weight would add a stress gradient. The energy guard
    allows the work the piston and the box may do on purpose (``budget``, J)."""
    sim.gravity3 = np.zeros(3)
    sim.gravity = np.zeros(sim.state.dimension)
    sim.rearm_energy_guard()
    sim.allow_energy(budget)


def _split(case, position, velocity, box: ShearBox, piston_z: float, elements, stiff_height,
           budget):
    """A new simulation in the split box from the consolidated state (positions and
    velocities; the contacts re-form at once, their springs from zero)."""
    sim = make_simulation(case, np.array(position, float), elements,
                          box.shear_walls(0.5 * piston_z, box.top,
                                          gap=RING_GAP * float(elements.outer_radius.min())),
                          sample_height=stiff_height)
    sim.walls.offset[wall_rows(sim.walls, ("piston",))] = (0.0, 0.0, piston_z - box.top)
    sim.walls.version += 1
    sim.state.velocity[:] = velocity
    _no_gravity(sim, budget)
    return sim


def end_time(case: Case) -> float:
    """A rough upper bound of the simulated time, s (for the progress bar)."""
    t = case.test
    rates = t.shear_rates_per_s
    # the gravity-loaded box has one stress: its layer's weight (normal_stresses_pa unused)
    n_p = 1 if t.loading == "gravity" else len(t.normal_stresses_pa)
    travel_time = sum(t.shear_travel_diameters / (r * t.sample_height_diameters) for r in rates)
    travel_time += t.preshear_travel_diameters / (max(rates) * t.sample_height_diameters)
    if t.loading == "gravity":      # the settling, then the stages (no consolidations)
        return t.consolidation_time_s + 0.5 + travel_time
    return (n_p * (t.consolidation_time_s + t.settle_time_s + travel_time)
            + t.consolidation_time_s)
