"""The core sections of a case file — [mix], [paste], [simulation], [output] — and the
``kind`` key of [test]: their key tables and the typed specs they become.

**A new key of one of these sections goes here**: one ``Key`` in the section's table (the
spec class is made from the table, ``schema.spec_class``); ``python -m scc_dem.case >
docs/case-files.md`` then documents it. A key of one test kind
goes in that scene's ``scenes/<kind>/keys.py`` instead. Cross-key checks: ``checks.py``.
"""
from __future__ import annotations

from dataclasses import dataclass

from .. import mix as mixcalc
from .schema import (ANGLE, AT_LEAST_ONE, FRACTION, NAME, NON_EMPTY, NON_NEGATIVE,
                     OPEN_FRACTION, POSITIVE, UNIT_FRACTION, Check, Key, Spec, spec_class)

DEFAULT_RECIPE = {  # the paper's Table 2; the 0.008 remainder taken as superplasticizer
    "cement": {"volume_fraction": 0.365, "density_g_cm3": 3.15},
    "limestone": {"volume_fraction": 0.214, "density_g_cm3": 2.64},
    "water": {"volume_fraction": 0.413, "density_g_cm3": 1.00},
    "superplasticizer": {"volume_fraction": 0.008, "density_g_cm3": 1.07},
}
RECIPE_KEYS = {
    "volume_fraction": Key("paste.recipe.*", "volume_fraction", "float", None, "",
                           "volume of the component per unit paste volume", FRACTION),
    "density_g_cm3": Key("paste.recipe.*", "density_g_cm3", "float", None, "g/cm³",
                         "specific density of the component", POSITIVE),
}

MIX_KEYS: tuple[Key, ...] = (
    Key("mix", "aggregate_min_diameter_mm", "float", 1.4, "mm",
        "smallest grain of a range grading; default: the paper's river aggregate 1.4–1.7 mm",
        POSITIVE),
    Key("mix", "aggregate_max_diameter_mm", "float", 1.7, "mm",
        "largest grain of a range grading (must exceed the smallest)", POSITIVE),
    Key("mix", "grading", "str", "volume-uniform", "",
        "how the grains are distributed: `volume-uniform` = equal aggregate volume in each "
        "diameter interval of the range, `number-uniform` = equal number of grains in each "
        "interval, `classes` = the explicit sizes below. Default volume-uniform: it is the "
        "usual reading of a sieve fraction and reproduces the paper's Table 1 best "
        "(docs/mix.md)", choices=mixcalc.GRADINGS),
    Key("mix", "class_diameters_mm", "list[float]", None, "mm",
        "grain diameter of each size class (only with grading = \"classes\")", POSITIVE,
        default_text="— (needed for classes)"),
    Key("mix", "class_volume_fractions", "list[float]", None, "",
        "share of the aggregate volume in each class, same length as class_diameters_mm, "
        "sum 1 ± 0.001 (only with grading = \"classes\")", FRACTION,
        default_text="— (needed for classes)"),
    Key("mix", "specific_density_g_cm3", "float", 2.56, "g/cm³",
        "specific (particle) density ρ_s of the aggregate (ASTM C127/C128); the paper's 2.56",
        POSITIVE),
    Key("mix", "bulk_density_g_cm3", "float", 1.69, "g/cm³",
        "bulk density ρ_b of the aggregate packed to its optimum (ASTM C29), at most ρ_s; "
        "the paper's 1.69 gives ζ = ρ_b/ρ_s = 0.660", POSITIVE),
    Key("mix", "aggregate_volume_fraction", "float", 0.50, "",
        "V_s, aggregate volume per unit mixture volume; the paper's mix A: 0.50",
        Check("> 0 and ≤ 1", lambda v: 0 < v <= 1)),
    Key("mix", "paste_volume_fraction", "float", 0.50, "",
        "V_pt, total paste volume per unit mixture volume; must exceed the void paste "
        "V_pv = (1/ζ − 1)·V_s or nothing is left to coat the grains; default 0.50 gives the "
        "paper's V_pex ≈ 24 %", FRACTION),
    Key("mix", "air_volume_fraction", "float", 0.0, "",
        "entrapped air per unit mixture volume (massless); "
        "V_s + V_pt + air must be 1 ± 0.001", Check("0 … < 1", lambda v: 0 <= v < 1)),
    Key("mix", "grading_bins", "int", 64, "",
        "diameter intervals a range grading is cut into for the per-class counts and the "
        "sampling (N and δ are computed exactly and do not depend on it)",
        Check("1 … 100000", lambda v: 1 <= v <= 100_000)),
)

PASTE_KEYS: tuple[Key, ...] = (
    Key("paste", "characteristic_stress_pa", "float", 22.0, "Pa",
        "Cs, the paste's characteristic stress (controlled-deformation tensile test); "
        "default: paste N3 of Table 2 (N1–N4: 37, 29, 22, 11 Pa)", NON_NEGATIVE),
    Key("paste", "density_g_cm3", "float", None, "g/cm³",
        "paste density ρ_p; when given it is used instead of the recipe's", POSITIVE,
        default_text="from the recipe"),
    Key("paste", "recipe", "table", DEFAULT_RECIPE, "",
        "paste components, see [paste.recipe] below", default_text="Table 2"),
    Key("paste", "bond_alpha_0", "float", None, "",
        "α_0 in F_B0 = α_0·Cs·A, the force when the paste is squeezed out and the cores "
        "are about to touch (scc_dem/paste/coefficients.py gives the reasons of the defaults)",
        NON_NEGATIVE, default_text="two_phase_bingham: 1000 (calibrated); two_phase: 1"),
    Key("paste", "bond_alpha_1", "float", None, "",
        "α_1 in F_B1 = α_1·Cs·A, the peak bridge cohesion", NON_NEGATIVE,
        default_text="two_phase_bingham: 30 (calibrated); two_phase: 1"),
    Key("paste", "yield_alpha", "float", None, "",
        "α_y in F_y = α_y·Cs·A, the tangential force at which a paste contact yields whatever "
        "its normal load (law two_phase_bingham; A = πR*² in 3D, thickness-consistent in 2D, "
        "docs/model.md)", NON_NEGATIVE, default_text="30 (calibrated)"),
    Key("paste", "pressure_share", "float", None, "",
        "β, the share of the mixture's weight its paste carries as a pressure field instead "
        "of the grain contacts (Terzaghi's effective stress; docs/model.md §6b); 0 = off, "
        "the contacts carry all of it", Check("0 … 0.99", lambda v: 0 <= v <= 0.99),
        default_text="two_phase_bingham: the mix's paste_weight_share, 1 − V_s(ρ_s − ρ_p)/ρ "
                     "(0.910 for mix A; `sccdem mix` reports it); two_phase: 0"),
    Key("paste", "wall_yield_share", "float", None, "",
        "law two_phase_bingham: the share of the paste's yield force F_y a wall contact has "
        "(the film's viscous drag stays: the paste slides over a viscous layer); 1 = a wall "
        "holds the paste as a grain does, 0 = the paste slips on the wall (the dampened "
        "steel funnel of EN 12350-9; docs/vfunnel.md measures it)", FRACTION,
        default_text="0 in the V-funnel, 1 elsewhere (scc_dem/paste/coefficients.py)"),
    Key("paste", "wall_cohesion_share", "float", None, "",
        "law two_phase_bingham: the share of a bridge's pull a wall contact has (1 = as "
        "between grains, 0 = none)", FRACTION,
        default_text="0 in the V-funnel, 1 elsewhere"),
    Key("paste", "wall_film_share", "float", None, "",
        "law two_phase_bingham: the share of the film's viscous drag η·A/h a wall contact has: "
        "the viscosity of the slip layer between the paste and the wall, as a share of the "
        "paste's (1 = the paste's own; less for a wetter layer, as on the dampened funnel "
        "of EN 12350-9)", FRACTION,
        default_text="0.2 in the V-funnel, 1 elsewhere (scc_dem/paste/coefficients.py)"),
    Key("paste", "bridge_contact_angle_deg", "float", 0.0, "deg",
        "contact angle θ in Lian's rupture distance S_rup = h + (1 + θ/2)·V_b^(1/3) "
        "(θ in rad there); 0 = fully wetting paste", ANGLE),
    Key("paste", "plastic_viscosity_pa_s", "float", None, "Pa·s",
        "plastic viscosity η of the paste; when given, the zone B/C normal damping is the "
        "squeeze film 6πηR*²/h instead of from simulation.restitution; law two_phase_bingham "
        "also shears the film at η·A/h", POSITIVE,
        default_text="two_phase_bingham: 30 Pa·s (calibrated); two_phase: — (damping "
                     "from restitution)"),
    Key("paste", "cohesion_ramp_fraction", "float", 0.0, "",
        "fraction of h over which the snap-in cohesion of newly touching layers ramps in; "
        "0 = the jump 0 → −F_B1 of capillary-bridge models", FRACTION),
)

#: [test] has one key of its own; the others are the chosen scene's (scenes/<kind>/keys.py).
TEST_KIND_KEY = Key("test", "kind", "str", "slump", "",
                    "which test to simulate; a key of another kind is an error")

SIMULATION_KEYS: tuple[Key, ...] = (
    Key("simulation", "dimension", "int", 2, "",
        "2 = the paper's PFC2D idealisation (discs moving in the x–z plane), 3 = spheres",
        choices=(2, 3)),
    Key("simulation", "contact_law", "str", "two_phase_bingham", "",
        "`two_phase_bingham` = the four-zone normal law with a yield-stress paste in shear "
        "(paste contacts yield at α_y·Cs·A, friction only between cores), `two_phase` = the "
        "paper's law (Coulomb on every contact), `hooke` = linear spring–dashpot (the peer "
        "benchmark)", choices=("two_phase_bingham", "two_phase", "hooke")),
    Key("simulation", "coarse_grain", "float", 1.0, "",
        "scale-up factor s: core radii and δ times s, contact forces per contact area kept",
        AT_LEAST_ONE),
    Key("simulation", "seed", "int", 1, "", "seed of the random filling and sampling",
        NON_NEGATIVE),
    Key("simulation", "gravity_m_s2", "float", 9.81, "m/s²", "gravitational acceleration",
        NON_NEGATIVE),
    Key("simulation", "time_step_s", "float", None, "s",
        "time step; refused when above the stable limit unless force_time_step", POSITIVE,
        default_text="automatic"),
    Key("simulation", "time_step_safety", "float", 0.1, "",
        "f in dt = f·min 2√(m*/k_max), also held below the damped limit", UNIT_FRACTION),
    Key("simulation", "force_time_step", "bool", False, "",
        "use time_step_s even above the stable limit (needs time_step_s)"),
    Key("simulation", "grain_stiffness_n_m", "float", None, "N/m",
        "zone-A grain stiffness k_A", POSITIVE,
        default_text="automatic (overlap_target_fraction)"),
    Key("simulation", "overlap_target_fraction", "float", 0.01, "",
        "automatic k_A keeps the core overlap under the weight of the full sample height "
        "below this fraction of R", OPEN_FRACTION),
    Key("simulation", "restitution", "float", 0.3, "",
        "restitution coefficient e of a head-on core collision (sets the zone-A dashpot; "
        "zones B, C too unless paste.plastic_viscosity_pa_s)", UNIT_FRACTION),
    Key("simulation", "tangential_stiffness_ratio", "float", 2.0 / 7.0, "",
        "k_t/k_n; 2/7 makes tangential and normal oscillations of a sphere equally fast",
        NON_NEGATIVE),
    Key("simulation", "friction_core", "float", 0.7, "",
        "Coulomb coefficient when the cores touch (zone A); the paper's 0.7", NON_NEGATIVE),
    Key("simulation", "friction_paste", "float", 0.5, "",
        "Coulomb coefficient when only the paste layers touch (zones B, C); the paper's 0.5",
        NON_NEGATIVE),
    Key("simulation", "friction_wall", "float", None, "", "Coulomb coefficient against walls",
        NON_NEGATIVE, default_text="friction_paste"),
    Key("simulation", "rolling_friction", "float", 0.1, "",
        "rolling-resistance coefficient μ_r of paste contacts; without it grains roll out "
        "into a monolayer that never comes to rest (PHYSICS §4)", NON_NEGATIVE),
    Key("simulation", "out_of_plane_thickness_mm", "float", None, "mm",
        "2D only (ignored in 3D): thickness of the discs", POSITIVE,
        default_text="4/3 of the mean core radius × coarse_grain (the cylinder of the "
                     "sphere's volume)"),
    Key("simulation", "neighbor_skin_fraction", "float", 0.1, "",
        "Verlet skin as a fraction of the largest element diameter (where it starts, and "
        "the least it shrinks to)", POSITIVE),
    Key("simulation", "neighbor_skin_max_fraction", "float", 0.4, "",
        "the skin grows up to this fraction of the largest element diameter while the list "
        "is rebuilt every few steps (a pour), and shrinks back where rebuilds are rare "
        "(docs/engine.md, \"The skin\"); equal to neighbor_skin_fraction: a fixed skin",
        POSITIVE),
    Key("simulation", "reorder_every_rebuilds", "int", 20, "",
        "re-sort the elements by cell every this many neighbour-list rebuilds, for memory "
        "locality (docs/engine.md, \"Elements sorted by cell\"); 0: never. The physics is the "
        "same, the round-off not; frames keep the elements' order", NON_NEGATIVE),
    Key("simulation", "max_overlap_fraction", "float", 0.25, "",
        "stop the run when a core overlap exceeds this fraction of R (instability guard)",
        UNIT_FRACTION),
    Key("simulation", "paste_pressure_cell_diameters", "float", 1.5, "",
        "side of the paste-pressure grid's cells, in largest outer element diameters "
        "(docs/model.md §6b): finer resolves a thinner deposit's free surface, but below "
        "~1 a packed cell need not hold an element's centre", Check("≥ 0.5", lambda v: v >= 0.5)),
    Key("simulation", "threads", "int|auto", 1, "",
        "threads of the step; > 1 splits the elements into that many chunks, each owned by "
        "one thread in the force pass, the kicks and the rebuilds (docs/engine.md); \"auto\": "
        "as many as the process may use (the cores it may run on; in a `sweep --jobs` worker "
        "its share of them), recorded in the result as `threads`. Results are reproducible "
        "for a given count (they differ from the serial ones by round-off, so \"auto\" can "
        "give another trajectory on another machine); 1 because sweeps run one process per "
        "core and two threads pay 1.6–1.7× here, not yet the 1.8× that would make \"auto\" "
        "the default", Check("≥ 1, or \"auto\"", lambda v: v == "auto" or v >= 1)),
    Key("simulation", "hooke_normal_stiffness_n_m", "float", 2000.0, "N/m",
        "k_n of the Hooke law (the peer benchmark's 2000)", POSITIVE),
    Key("simulation", "hooke_friction", "float", 0.5, "", "μ of the Hooke law", NON_NEGATIVE),
    Key("simulation", "hooke_restitution", "float", 0.3, "", "e of the Hooke law",
        UNIT_FRACTION),
)

OUTPUT_KEYS: tuple[Key, ...] = (
    Key("output", "directory", "str", "runs", "", "where run files go", NON_EMPTY),
    Key("output", "name", "str", None, "", "stem of the run's files", NAME,
        default_text="case file stem"),
    Key("output", "frame_interval_s", "float", 0.05, "s",
        "simulated time between trajectory frames; 0 = no frames", NON_NEGATIVE),
    Key("output", "fields", "list[str]", ("position", "velocity", "radius"), "",
        "per-element quantities in each frame",
        choices=("position", "velocity", "angular_velocity", "radius", "force")),
    Key("output", "observable_interval_s", "float", 0.01, "s",
        "simulated time between observable samples (energy, discharged mass, …)", POSITIVE),
    Key("output", "plots", "bool", False, "", "write the standard plots after the run"),
    Key("output", "snapshot_times_s", "list[float]", (), "s",
        "extra frames at these simulated times", NON_NEGATIVE),
    Key("output", "json_file", "bool", True, "",
        "also write the result object as NAME.json next to the HDF5 file"),
    Key("output", "checkpoint_interval_s", "float", 0.0, "s",
        "simulated time between checkpoints (NAME.checkpoint.h5, for `sccdem run --resume`); "
        "0 = by wall-clock time only", NON_NEGATIVE),
    Key("output", "checkpoint_wall_interval_s", "float", 300.0, "s",
        "wall-clock time between checkpoints (also written when the run is interrupted); "
        "0 = none by wall-clock time", NON_NEGATIVE),
)

INITIAL_KEYS: tuple[Key, ...] = (
    Key("initial", "state", "str", None, "",
        "start from this packing instead of the scene's own filling: an sccdem run file "
        "(.h5, its last frame) or a LAMMPS data file (atom_style sphere); positions, and "
        "velocities and core radii where the file has them (path relative to the case "
        "file; docs/output.md)", NON_EMPTY, default_text="— (the scene fills its container)"),
)

SECTION_DOCS = {
    "mix": "The aggregate and the volume proportions (PHYSICS §1).",
    "paste": "The paste: its consistency Cs, its density and the grain–paste contact "
             "parameters.",
    "test": "Which test is simulated, and its apparatus and schedule.",
    "simulation": "Model and numerical settings.",
    "output": "What is written, and where.",
    "initial": "Where the elements start (by default the scene fills its container).",
}


# ----------------------------------------------------------------------------- typed objects


@dataclass(frozen=True)
class PasteComponent:
    name: str
    volume_fraction: float
    density_g_cm3: float


class _PasteSpec(Spec):
    def as_dict(self) -> dict:
        out = super().as_dict()
        out["recipe"] = {c.name: {"volume_fraction": c.volume_fraction,
                                  "density_g_cm3": c.density_g_cm3} for c in self.recipe}
        return out


MixSpec = spec_class("MixSpec", MIX_KEYS, "[mix]; the field names are the keys "
                     "(docs/case-files.md).", __name__)
PasteSpec = spec_class("PasteSpec", PASTE_KEYS, "[paste]; ``recipe`` as a tuple of "
                       "PasteComponent; density_g_cm3 None = from the recipe.", __name__,
                       base=_PasteSpec)
SimulationSpec = spec_class(
    "SimulationSpec", SIMULATION_KEYS, "[simulation]; friction_wall and (2D) "
    "out_of_plane_thickness_mm resolved; time_step_s and grain_stiffness_n_m None = automatic "
    "(the engine decides).", __name__)
InitialSpec = spec_class("InitialSpec", INITIAL_KEYS, "[initial]: the starting packing.",
                         __name__)
OutputSpec = spec_class("OutputSpec", OUTPUT_KEYS, "[output]; ``name`` resolved (the case "
                        "file's stem when not given).", __name__)
