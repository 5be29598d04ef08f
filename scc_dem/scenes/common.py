"""What every scene shares to set a run up: elements from the mix, the contact law from the
case, the Simulation. Filling a container is ``filling.py``, the run file ``recording.py``,
the result object ``results.py`` (package level).

A scene package (``slump``, ``vfunnel``, ``settle``) composes these with its own walls,
schedule and measurements; none of it reaches into the engine's internals.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..case import Case
from ..contact import hooke_params, law_id, two_phase_params
from ..engine import Simulation, make_state
from ..engine.simulation import resolve_threads
from ..engine.timestep import choose_time_step
from ..mix import element_mass, sample_core_diameters
from ..paste.coefficients import resolve_paste_coefficients
from ..walls import WallSet


# ----------------------------------------------------------------------------- elements


def scale(case: Case) -> float:
    """The coarse-graining factor s (PHYSICS §2): radii and δ are multiplied by s."""
    return float(case.simulation.coarse_grain)


def out_of_plane_thickness(case: Case) -> float:
    """2D disc thickness t, m (already scaled by s in the resolved case)."""
    return float(case.simulation.si("out_of_plane_thickness_mm"))


def element_count(case: Case, measure: float) -> int:
    """Elements a container holds: ΣN·V in 3D (V in m³), ΣN·t·A in 2D (A in m²), with ΣN per
    m³ of the mix divided by s³ under coarse graining — so the 2D section holds the 3D count
    of a slab of thickness t (docs/model.md)."""
    n_per_m3 = float(case.mix_result.total_count_per_litre) * 1e3 / scale(case) ** 3
    if case.simulation.dimension == 3:
        return int(round(n_per_m3 * measure))
    return int(round(n_per_m3 * out_of_plane_thickness(case) * measure))


@dataclass
class Elements:
    """Core radius (m), paste-layer thickness (m) and mass (kg) of each element."""
    radius: np.ndarray
    layer: np.ndarray
    mass: np.ndarray

    @property
    def outer_radius(self) -> np.ndarray:
        return self.radius + self.layer


def sample_elements(case: Case, count: int, rng: np.random.Generator) -> Elements:
    """``count`` two-phase elements with cores drawn from the case's grading and the paste
    layer δ_pex of ``sccdem mix``, both scaled by s; masses per PHYSICS §2."""
    s = scale(case)
    radius = 0.5 * sample_core_diameters(case.mix_result, count, rng) * s
    layer = np.full(count, case.mix_result.paste_layer_thickness_m * s)
    dim = case.simulation.dimension
    thick = out_of_plane_thickness(case) if dim == 2 else None
    mass = np.atleast_1d(element_mass(radius, case.mix_result, dim, thick))
    return Elements(radius, layer, np.asarray(mass, float))


# ----------------------------------------------------------------------------- contact law


def grain_stiffness(case: Case, elements: Elements, sample_height: float) -> float:
    """k_A, N/m: the given value, or the softest stiffness that keeps the core overlap under
    the weight of the full sample height below ``overlap_target_fraction`` of the smallest
    radius. Load per contact: F = ρ g H (2 R_out,max)² — the vertical stress at the bottom of
    the sample over the footprint of one element (PHYSICS §3: ≈ 2·10⁻² N at the paper's mix).
    The whole weight even with the paste's pressure on: softening k_A by (1 − β) lengthened the
    step only 1.25× (zone B, at α0 = 1000, is then the stiffest contact) and moved the small
    cone's slump from 0.49 to 0.68 of H0."""
    sim = case.simulation
    if sim.grain_stiffness_n_m is not None:
        return float(sim.grain_stiffness_n_m)
    rho = case.mix_result.mixture_density_kg_m3
    f_ref = rho * sim.gravity_m_s2 * sample_height * (2.0 * float(elements.outer_radius.max())) ** 2
    return f_ref / (sim.overlap_target_fraction * float(elements.radius.min()))


def contact_parameters(case: Case, elements: Elements, sample_height: float,
                       film_viscosity: bool = True):
    """(law integer, ContactParams) for the case's contact law. ``film_viscosity=False``
    leaves the paste film's viscosity out (the zone B/C damping then comes from the
    restitution, as with the paper's law): the first settling of a brim-full fill."""
    sim, paste = case.simulation, case.paste
    law = law_id(sim.contact_law)
    if sim.contact_law == "hooke":
        return law, hooke_params(sim.hooke_normal_stiffness_n_m, sim.hooke_restitution,
                                 sim.hooke_friction, kt_ratio=sim.tangential_stiffness_ratio,
                                 mu_wall=sim.hooke_friction)
    bingham = sim.contact_law == "two_phase_bingham"
    co = resolve_paste_coefficients(case)
    thickness = out_of_plane_thickness(case) if bingham and sim.dimension == 2 else 0.0
    return law, two_phase_params(
        k_a=grain_stiffness(case, elements, sample_height), cs=paste.characteristic_stress_pa,
        alpha0=co.alpha0, alpha1=co.alpha1,
        contact_angle_deg=paste.bridge_contact_angle_deg, restitution=sim.restitution,
        viscosity=co.viscosity_pa_s if film_viscosity else 0.0, ramp=paste.cohesion_ramp_fraction,
        kt_ratio=sim.tangential_stiffness_ratio, mu_core=sim.friction_core,
        mu_paste=sim.friction_paste, mu_wall=sim.friction_wall, mu_roll=sim.rolling_friction,
        alpha_yield=co.yield_alpha, thickness_2d=thickness,
        wall_yield_share=co.wall_yield_share, wall_cohesion_share=co.wall_cohesion_share,
        wall_film_share=co.wall_film_share)


def make_simulation(case: Case, positions: np.ndarray, elements: Elements, walls: WallSet,
                    sample_height: float, log: Callable[[str], None] | None = None,
                    paste_pressure: bool = True, film_viscosity: bool = True) -> Simulation:
    """The Simulation of a scene: state, law, automatic (or checked) time step, guards.
    Prints the chosen step and its fraction of the critical step through ``log``.
    ``paste_pressure=False`` leaves the paste's pressure off whatever the case says, and
    ``film_viscosity=False`` the paste film's viscosity (both for the first settling of a
    brim-full fill, scenes/strike_off.py)."""
    sim_spec = case.simulation
    velocity = omega = None
    if getattr(case, "initial", None) is not None and case.initial.state:
        from .initial import initial_state      # [initial] state: a given packing
        positions, elements, velocity, omega = initial_state(case, positions, elements, log)
    state = make_state(positions, elements.radius, elements.layer, mass=elements.mass,
                       velocity=velocity)
    if omega is not None:
        state.angular_velocity[:] = np.asarray(omega, float).reshape(state.angular_velocity.shape)
    law, params = contact_parameters(case, elements, sample_height, film_viscosity)
    ts = choose_time_step(law, params, state.radius, state.layer, state.mass,
                          safety=sim_spec.time_step_safety, requested=sim_spec.time_step_s,
                          force=sim_spec.force_time_step)
    g = sim_spec.gravity_m_s2
    gravity = (0.0, -g) if sim_spec.dimension == 2 else (0.0, 0.0, -g)
    d_max = 2.0 * float(elements.outer_radius.max())
    skin = sim_spec.neighbor_skin_fraction * d_max
    if log is not None:
        log(f"time step {ts.dt:.3e} s = {ts.fraction:.3f} of the critical step {ts.critical:.3e} s "
            f"(k_max {ts.stiffness:.4g} N/m, {state.n} elements, {sim_spec.dimension}D)")
    sim = Simulation(state, walls, law, params, ts, gravity=gravity, skin=skin,
                     max_overlap_fraction=sim_spec.max_overlap_fraction,
                     threads=resolve_threads(sim_spec.threads),
                     skin_max=sim_spec.neighbor_skin_max_fraction * d_max,
                     reorder_every=sim_spec.reorder_every_rebuilds)
    if paste_pressure:
        attach_paste_pressure(case, sim, log)
    return sim


#: steps between two solves of the paste pressure (its field moves with the mass, slowly
#: against a contact's period; docs/model.md §6b)
PRESSURE_EVERY_STEPS = 10


def attach_paste_pressure(case: Case, sim: Simulation, log=None):
    """Attach the paste's pressure field (``paste.pressure_share`` β > 0) to ``sim``; returns
    the operation, or None when it is off (β = 0, or the Hooke benchmark law). Off in the
    rheometer too: its closed cell's piston loads the contacts, so it measures the strength
    against the contacts' (effective) pressure, which is what the slump's contacts carry
    with the field on — (1 − β)·ρ·g·depth (docs/model.md §6b)."""
    share = resolve_paste_coefficients(case).pressure_share
    if share <= 0.0:
        return None
    from ..paste.pressure import PastePressure
    # the grid's cell (simulation.paste_pressure_cell_diameters, in largest outer diameters):
    # fine enough to resolve a spread a few elements thick, coarse enough that a packed cell
    # holds a centre
    cell = (case.simulation.paste_pressure_cell_diameters * 2.0
            * float(np.max(sim.state.outer_radius)))
    op = PastePressure(share, cell, every_steps=PRESSURE_EVERY_STEPS)
    op.attach(sim)
    if log is not None:
        log(f"paste pressure: the paste carries {share:.3f} of the weight (grid {cell * 1e3:.2f} mm, "
            f"every {PRESSURE_EVERY_STEPS} steps)")
    return op

