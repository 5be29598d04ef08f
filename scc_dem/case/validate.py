"""Case files: TOML → typed, validated case objects; command-line overrides (``--set``).

One declarative table, ``SCHEMA``, lists every key: section, name, type, default, unit,
meaning, allowed values and (for ``[test]``) the test kinds it belongs to. Parsing,
validation, defaults, the resolved case and docs/case-files.md all come from that table
(``python -m scc_dem.case > docs/case-files.md`` regenerates the reference; a test checks
the committed file matches).

Validation collects every problem before it raises one ``CaseError``; each problem is one
line ``FILE: section.key: what is wrong (expected …)``.

Spec fields carry the key names, units included (``cone_height_mm``); ``spec.si(name)``
gives a value in SI units (m, kg/m³, rad, m/s).
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from . import mix as mixcalc
from .errors import CaseError
from .mix import MixResult

SECTIONS = ("mix", "paste", "test", "simulation", "output")
TEST_KINDS = ("slump", "vfunnel", "settle")
SUM_TOLERANCE = 1e-3
TO_SI = {"mm": 1e-3, "g/cm³": 1e3, "deg": math.pi / 180.0, "mm/s": 1e-3}


# ----------------------------------------------------------------------------- the schema


@dataclass(frozen=True)
class Check:
    """An allowed range: ``ok(value)`` and the text shown as ``(expected …)`` and in the docs."""

    expected: str
    ok: Callable[[Any], bool]


POSITIVE = Check("> 0", lambda v: v > 0)
NON_NEGATIVE = Check("≥ 0", lambda v: v >= 0)
FRACTION = Check("0 … 1", lambda v: 0 <= v <= 1)
OPEN_FRACTION = Check("> 0 and < 1", lambda v: 0 < v < 1)
UNIT_FRACTION = Check("> 0 and ≤ 1", lambda v: 0 < v <= 1)
AT_LEAST_ONE = Check("≥ 1", lambda v: v >= 1)
ANGLE = Check("0 … 90", lambda v: 0 <= v <= 90)
NAME = Check("a non-empty name without '/'", lambda v: bool(v) and "/" not in v and "\\" not in v)
NON_EMPTY = Check("a non-empty string", lambda v: bool(v))


@dataclass(frozen=True)
class Key:
    """One case-file key. ``default=None``: optional, or derived as ``default_text`` says."""

    section: str
    name: str
    type: str            # float, int, bool, str, list[float], list[str], table
    default: Any
    unit: str            # "" for dimensionless or not a quantity
    doc: str
    check: Check | None = None   # for lists: each element
    choices: tuple = ()
    kinds: tuple[str, ...] = ()  # [test] keys: the kinds they belong to
    default_text: str | None = None

    @property
    def dotted(self) -> str:
        return f"{self.section}.{self.name}"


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

SLUMP, VFUNNEL, SETTLE = ("slump",), ("vfunnel",), ("settle",)

SCHEMA: tuple[Key, ...] = (
    # ---- [mix]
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
    # ---- [paste]
    Key("paste", "characteristic_stress_pa", "float", 22.0, "Pa",
        "Cs, the paste's characteristic stress (controlled-deformation tensile test); "
        "default: paste N3 of Table 2 (N1–N4: 37, 29, 22, 11 Pa)", NON_NEGATIVE),
    Key("paste", "density_g_cm3", "float", None, "g/cm³",
        "paste density ρ_p; when given it is used instead of the recipe's", POSITIVE,
        default_text="from the recipe"),
    Key("paste", "recipe", "table", DEFAULT_RECIPE, "",
        "paste components, see [paste.recipe] below", default_text="Table 2"),
    Key("paste", "bond_alpha_0", "float", 1.0, "",
        "α_0 in F_B0 = α_0·Cs·πR*², the force when the paste is squeezed out and the cores "
        "are about to touch; 1 until the calibration issue fixes it", NON_NEGATIVE),
    Key("paste", "bond_alpha_1", "float", 1.0, "",
        "α_1 in F_B1 = α_1·Cs·πR*², the peak bridge cohesion; 1 until calibrated",
        NON_NEGATIVE),
    Key("paste", "bridge_contact_angle_deg", "float", 0.0, "deg",
        "contact angle θ in Lian's rupture distance S_rup = h + (1 + θ/2)·V_b^(1/3) "
        "(θ in rad there); 0 = fully wetting paste", ANGLE),
    Key("paste", "plastic_viscosity_pa_s", "float", None, "Pa·s",
        "plastic viscosity of the paste; when given, the zone B/C damping follows from it "
        "instead of from simulation.restitution", POSITIVE,
        default_text="— (damping from restitution)"),
    Key("paste", "cohesion_ramp_fraction", "float", 0.0, "",
        "fraction of h over which the snap-in cohesion of newly touching layers ramps in; "
        "0 = the jump 0 → −F_B1 of capillary-bridge models", FRACTION),
    # ---- [test]
    Key("test", "kind", "str", "slump", "",
        "which test to simulate; a key of another kind is an error", choices=TEST_KINDS),
    Key("test", "cone_bottom_diameter_mm", "float", 200.0, "mm",
        "Abrams cone bottom diameter D0 (EN 12350-8)", POSITIVE, kinds=SLUMP),
    Key("test", "cone_top_diameter_mm", "float", 100.0, "mm", "Abrams cone top diameter",
        POSITIVE, kinds=SLUMP),
    Key("test", "cone_height_mm", "float", 300.0, "mm", "cone height H0 (EN 12350-8)",
        POSITIVE, kinds=SLUMP),
    Key("test", "lift_time_s", "float", 2.0, "s",
        "time to lift the cone; EN 12350-8 asks for 1–3 s", POSITIVE, kinds=SLUMP),
    Key("test", "base_plate_size_mm", "float", 900.0, "mm",
        "side of the square base plate (EN 12350-8: at least 900 mm)", POSITIVE, kinds=SLUMP),
    Key("test", "fill_settle_time_s", "float", 0.5, "s",
        "settling under gravity with the cone in place after filling, before the lift",
        NON_NEGATIVE, kinds=SLUMP),
    Key("test", "flow_ceased_speed_mm_s", "float", 2.0, "mm/s",
        "flow has ceased when the mean element speed, from the kinetic energy, stays below "
        "this …", POSITIVE, kinds=SLUMP),
    Key("test", "flow_ceased_hold_s", "float", 0.2, "s", "… for this long", NON_NEGATIVE,
        kinds=SLUMP),
    Key("test", "max_time_s", "float", 10.0, "s",
        "stop the slump run here if the flow has not ceased (ended_by = max_time)", POSITIVE,
        kinds=SLUMP),
    Key("test", "top_width_mm", "float", 515.0, "mm",
        "V-funnel width at the top (EN 12350-9: 515 × 75 mm)", POSITIVE, kinds=VFUNNEL),
    Key("test", "outlet_width_mm", "float", 65.0, "mm",
        "width of the outlet (EN 12350-9: 65 × 75 mm), less than the top width", POSITIVE,
        kinds=VFUNNEL),
    Key("test", "taper_height_mm", "float", 450.0, "mm",
        "height of the tapering part (EN 12350-9: 450 mm)", POSITIVE, kinds=VFUNNEL),
    Key("test", "outlet_height_mm", "float", 150.0, "mm",
        "height of the straight outlet below the taper, down to the gate (EN 12350-9: 150 mm)",
        POSITIVE, kinds=VFUNNEL),
    Key("test", "depth_mm", "float", 75.0, "mm", "funnel depth (out of the plane in 2D)",
        POSITIVE, kinds=VFUNNEL),
    Key("test", "fill_height_mm", "float", None, "mm",
        "fill height above the gate", POSITIVE, kinds=VFUNNEL,
        default_text="whole funnel (outlet + taper height)"),
    Key("test", "rest_time_s", "float", 1.0, "s",
        "rest after filling before the gate opens (settling under gravity)", NON_NEGATIVE,
        kinds=VFUNNEL),
    Key("test", "gate_opens", "bool", True, "",
        "false keeps the gate shut (a control run: nothing may leave)", kinds=VFUNNEL),
    Key("test", "empty_mass_fraction", "float", 0.005, "",
        "the funnel counts as empty when less than this fraction of the mass is left above "
        "the gate (a few stray elements on the walls do not hold up the flow time)",
        OPEN_FRACTION, kinds=VFUNNEL),
    Key("test", "blocked_after_s", "float", 1.0, "s",
        "the discharge counts as stopped (blocked) when no mass leaves for this long",
        POSITIVE, kinds=VFUNNEL),
    Key("test", "max_time_s", "float", 30.0, "s",
        "stop the V-funnel run here; VF2 ends at 25 s, so 30 s still classifies", POSITIVE,
        kinds=VFUNNEL),
    Key("test", "lattice_nx", "int", 20, "", "lattice sites along x (peer benchmark: 20)",
        AT_LEAST_ONE, kinds=SETTLE),
    Key("test", "lattice_ny", "int", 20, "", "lattice sites along y", AT_LEAST_ONE,
        kinds=SETTLE),
    Key("test", "lattice_nz", "int", 50, "", "lattice layers along z", AT_LEAST_ONE,
        kinds=SETTLE),
    Key("test", "lattice_spacing_mm", "float", 1.7, "mm",
        "lattice spacing a, at least grain diameter + 2·jitter so nothing starts overlapping",
        POSITIVE, kinds=SETTLE),
    Key("test", "grain_diameter_mm", "float", 1.55, "mm", "diameter of the monodisperse spheres",
        POSITIVE, kinds=SETTLE),
    Key("test", "grain_density_kg_m3", "float", 2560.0, "kg/m³", "grain density", POSITIVE,
        kinds=SETTLE),
    Key("test", "jitter_mm", "float", 0.05, "mm",
        "x, y jitter drawn uniformly from ±this at each site (without it the columns stack)",
        NON_NEGATIVE, kinds=SETTLE),
    Key("test", "jitter_seed", "int", 12345, "", "seed of numpy's default_rng for the jitter",
        NON_NEGATIVE, kinds=SETTLE),
    Key("test", "first_layer_height_mm", "float", 1.0, "mm",
        "height of the lowest layer's centres, above the grain radius", POSITIVE, kinds=SETTLE),
    Key("test", "box_size_mm", "float", 34.0, "mm",
        "side L of the square box (walls at 0 and L in x and y, floor at z = 0, no lid)",
        POSITIVE, kinds=SETTLE),
    Key("test", "steps", "int", 20000, "", "time steps of the timed run", AT_LEAST_ONE,
        kinds=SETTLE),
    # ---- [simulation]
    Key("simulation", "dimension", "int", 2, "",
        "2 = the paper's PFC2D idealisation (discs moving in the x–z plane), 3 = spheres",
        choices=(2, 3)),
    Key("simulation", "contact_law", "str", "two_phase", "",
        "`two_phase` = the paper's four-zone grain–paste law, `hooke` = linear "
        "spring–dashpot (the peer benchmark)", choices=("two_phase", "hooke")),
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
        "Verlet skin as a fraction of the largest element diameter", POSITIVE),
    Key("simulation", "max_overlap_fraction", "float", 0.25, "",
        "stop the run when a core overlap exceeds this fraction of R (instability guard)",
        UNIT_FRACTION),
    Key("simulation", "threads", "int", 1, "",
        "threads of the pair force pass; > 1 splits it into that many chunks run in parallel. "
        "Results are reproducible for a given value (they differ from the serial ones by "
        "round-off); 1 because sweeps run one process per core", AT_LEAST_ONE),
    Key("simulation", "hooke_normal_stiffness_n_m", "float", 2000.0, "N/m",
        "k_n of the Hooke law (the peer benchmark's 2000)", POSITIVE),
    Key("simulation", "hooke_friction", "float", 0.5, "", "μ of the Hooke law", NON_NEGATIVE),
    Key("simulation", "hooke_restitution", "float", 0.3, "", "e of the Hooke law",
        UNIT_FRACTION),
    # ---- [output]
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
)

SECTION_DOCS = {
    "mix": "The aggregate and the volume proportions (PHYSICS §1).",
    "paste": "The paste: its consistency Cs, its density and the grain–paste contact "
             "parameters.",
    "test": "Which test is simulated, and its apparatus and schedule.",
    "simulation": "Model and numerical settings.",
    "output": "What is written, and where.",
}


def _keys_of(section: str) -> dict[str, list[Key]]:
    out: dict[str, list[Key]] = {}
    for k in SCHEMA:
        if k.section == section:
            out.setdefault(k.name, []).append(k)
    return out


KEYS = {s: _keys_of(s) for s in SECTIONS}


def schema_key(section: str, name: str, kind: str | None = None) -> Key:
    """The schema entry of ``section.name`` (for [test], the one of ``kind``)."""
    entries = KEYS[section][name]
    for k in entries:
        if not k.kinds or kind in k.kinds:
            return k
    return entries[0]


# ----------------------------------------------------------------------------- typed objects


class _Spec:
    _section = ""

    def si(self, name: str):
        """The value of key ``name`` in SI units (mm → m, g/cm³ → kg/m³, deg → rad, …)."""
        value = getattr(self, name)
        factor = TO_SI.get(KEYS[self._section][name][0].unit, 1.0)
        if value is None or factor == 1.0:
            return value
        if isinstance(value, tuple):
            return tuple(v * factor for v in value)
        return value * factor

    def as_dict(self) -> dict:
        """Every key with its effective value (tuples as lists), in schema order."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class MixSpec(_Spec):
    """[mix]; the field names are the keys (docs/case-files.md)."""

    _section = "mix"
    aggregate_min_diameter_mm: float
    aggregate_max_diameter_mm: float
    grading: str
    class_diameters_mm: tuple[float, ...] | None
    class_volume_fractions: tuple[float, ...] | None
    specific_density_g_cm3: float
    bulk_density_g_cm3: float
    aggregate_volume_fraction: float
    paste_volume_fraction: float
    air_volume_fraction: float
    grading_bins: int


@dataclass(frozen=True)
class PasteComponent:
    name: str
    volume_fraction: float
    density_g_cm3: float


@dataclass(frozen=True)
class PasteSpec(_Spec):
    """[paste]; ``recipe`` as a tuple of components; density_g_cm3 None = from the recipe."""

    _section = "paste"
    characteristic_stress_pa: float
    density_g_cm3: float | None
    recipe: tuple[PasteComponent, ...]
    bond_alpha_0: float
    bond_alpha_1: float
    bridge_contact_angle_deg: float
    plastic_viscosity_pa_s: float | None
    cohesion_ramp_fraction: float

    def as_dict(self) -> dict:
        out = super().as_dict()
        out["recipe"] = {c.name: {"volume_fraction": c.volume_fraction,
                                  "density_g_cm3": c.density_g_cm3} for c in self.recipe}
        return out


@dataclass(frozen=True)
class TestSpec(_Spec):
    """[test]: ``kind`` and the keys of every kind; only those of ``kind`` were accepted from
    the file, the others hold their defaults and mean nothing. ``fill_height_mm`` is
    resolved (the whole funnel when not given)."""

    __test__ = False  # not a pytest test class
    _section = "test"
    kind: str
    cone_bottom_diameter_mm: float
    cone_top_diameter_mm: float
    cone_height_mm: float
    lift_time_s: float
    base_plate_size_mm: float
    fill_settle_time_s: float
    flow_ceased_speed_mm_s: float
    flow_ceased_hold_s: float
    max_time_s: float
    top_width_mm: float
    outlet_width_mm: float
    taper_height_mm: float
    outlet_height_mm: float
    depth_mm: float
    fill_height_mm: float
    rest_time_s: float
    gate_opens: bool
    empty_mass_fraction: float
    blocked_after_s: float
    lattice_nx: int
    lattice_ny: int
    lattice_nz: int
    lattice_spacing_mm: float
    grain_diameter_mm: float
    grain_density_kg_m3: float
    jitter_mm: float
    jitter_seed: int
    first_layer_height_mm: float
    box_size_mm: float
    steps: int

    def as_dict(self) -> dict:
        """``kind`` and the keys of that kind only."""
        full = super().as_dict()
        return {"kind": self.kind, **{n: full[n] for n, ks in KEYS["test"].items()
                                      if any(self.kind in k.kinds for k in ks)}}


@dataclass(frozen=True)
class SimulationSpec(_Spec):
    """[simulation]; friction_wall and (2D) out_of_plane_thickness_mm resolved;
    time_step_s and grain_stiffness_n_m None = automatic (the engine decides)."""

    _section = "simulation"
    dimension: int
    contact_law: str
    coarse_grain: float
    seed: int
    gravity_m_s2: float
    time_step_s: float | None
    time_step_safety: float
    force_time_step: bool
    grain_stiffness_n_m: float | None
    overlap_target_fraction: float
    restitution: float
    tangential_stiffness_ratio: float
    friction_core: float
    friction_paste: float
    friction_wall: float
    rolling_friction: float
    out_of_plane_thickness_mm: float | None
    neighbor_skin_fraction: float
    max_overlap_fraction: float
    threads: int
    hooke_normal_stiffness_n_m: float
    hooke_friction: float
    hooke_restitution: float


@dataclass(frozen=True)
class OutputSpec(_Spec):
    """[output]; ``name`` resolved (the case file's stem when not given)."""

    _section = "output"
    directory: str
    name: str
    frame_interval_s: float
    fields: tuple[str, ...]
    observable_interval_s: float
    plots: bool
    snapshot_times_s: tuple[float, ...]
    json_file: bool


SPEC_CLASSES = {"mix": MixSpec, "paste": PasteSpec, "test": TestSpec,
                "simulation": SimulationSpec, "output": OutputSpec}


@dataclass(frozen=True)
class Case:
    """A validated case. ``given``: the case as the user gave it (file plus --set);
    ``mix_result``: the excess-paste characterization of ``mix`` with ``paste``."""

    path: Path | None
    given: dict
    mix: MixSpec
    paste: PasteSpec
    test: TestSpec
    simulation: SimulationSpec
    output: OutputSpec
    overrides: tuple[str, ...] = ()
    source: str = "<options>"
    mix_result: MixResult | None = dataclasses.field(default=None, repr=False)

    def __post_init__(self):
        if self.mix_result is None:
            object.__setattr__(self, "mix_result", mixcalc.characterize(self.mix, self.paste))

    def resolved(self) -> dict:
        """Every key with its effective value, plus ``derived`` (the mix computation):
        the provenance a run records."""
        out: dict[str, Any] = {"case": self.source, "overrides": list(self.overrides)}
        for name in SECTIONS:
            out[name] = getattr(self, name).as_dict()
        out["derived"] = self.mix_result.to_dict()
        return out


# ----------------------------------------------------------------------------- loading


def load_case(path, overrides=()) -> Case:
    """Read, override, validate: the Case of the TOML file ``path``; CaseError lists every
    problem found."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise CaseError([f"{source}: cannot read the case file: no such file"]) from None
    except IsADirectoryError:
        raise CaseError([f"{source}: cannot read the case file: it is a directory"]) from None
    except UnicodeDecodeError:
        raise CaseError([f"{source}: not a text file (expected UTF-8 TOML)"]) from None
    except OSError as err:
        raise CaseError([f"{source}: cannot read the case file: {err.strerror}"]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError([f"{source}: {_toml_error_text(err, text)}"]) from None
    return case_from_dict(data, source=source, overrides=overrides, path=path)


def _toml_error_text(err: tomllib.TOMLDecodeError, text: str) -> str:
    msg = str(err)
    m = re.match(r"^(.*) \(at line (\d+), column (\d+)\)$", msg, re.S)
    if m:
        line, col, what = int(m.group(2)), int(m.group(3)), m.group(1)
    else:
        what = re.sub(r" \(at end of document\)$", "", msg)
        lines = text.split("\n")
        line, col = len(lines), len(lines[-1]) + 1
    what = what[:1].lower() + what[1:]
    return f"line {line}, column {col}: malformed TOML: {what}"


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """``"section.key=value"`` → ((section, key, …), value). The value is read as a TOML value
    (``0.36``, ``true``, ``[1.4, 1.7]``, ``"x"``); what is not TOML is taken as a plain
    string (``volume-uniform``). Nested keys (``paste.recipe.cement.volume_fraction``) work."""
    name, sep, raw = text.partition("=")
    keys = tuple(part.strip() for part in name.strip().split("."))
    if not sep or len(keys) < 2 or not all(keys):
        raise CaseError([f"--set {text!r}: expected section.key=value"])
    raw = raw.strip()
    try:
        parsed = tomllib.loads("v = " + raw)
        value = parsed["v"] if len(parsed) == 1 else raw  # "1\nx = 2" is not one value
    except tomllib.TOMLDecodeError:
        value = raw
    return keys, value


def case_from_dict(data: dict, source: str = "<options>", overrides=(), path=None) -> Case:
    """Validate ``data`` (as tomllib returns it), after applying ``overrides``
    (``section.key=value`` strings); problems name ``source``."""
    data = copy.deepcopy(data)
    problems: list[str] = []
    from_set: set[str] = set()
    for text in overrides:
        try:
            keys, value = parse_override(text)
        except CaseError as err:
            problems += err.problems
            continue
        trouble = _apply_override(data, keys, value)
        if trouble:
            problems.append(f"{source} (command line): {trouble}")
        from_set.add(".".join(keys[:2]))
    builder = _Builder(source, path, from_set, problems)
    return builder.build(data, tuple(overrides))


def _apply_override(data: dict, keys: tuple[str, ...], value) -> str | None:
    node = data
    for depth, k in enumerate(keys[:-1]):
        if k not in node:
            default = None
            if depth == 1 and keys[0] in KEYS and k in KEYS[keys[0]]:
                default = KEYS[keys[0]][k][0].default
            node[k] = copy.deepcopy(default) if isinstance(default, dict) else {}
        if not isinstance(node[k], dict):
            return f"{'.'.join(keys[:depth + 1])}: is not a table, cannot set {'.'.join(keys)}"
        node = node[k]
    node[keys[-1]] = value
    return None


# ----------------------------------------------------------------------------- validation

TYPE_WORDS = {"float": "a number", "int": "an integer", "bool": "true or false",
              "str": "a string", "list[float]": "a list of numbers",
              "list[str]": "a list of strings", "table": "a table"}


def _show(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return str(value)


def _close(name: str, candidates) -> str | None:
    close = difflib.get_close_matches(name, [str(c) for c in candidates], n=1, cutoff=0.6)
    return close[0] if close else None


def _suggest(name: str, candidates) -> str:
    close = _close(name, candidates)
    return f" (did you mean '{close}'?)" if close else ""


def _coerce_scalar(value, type_: str):
    """(ok, value) for one scalar of ``type_``; ints are numbers, bools are not."""
    if type_ == "float":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return math.isfinite(value), float(value)
        return False, value
    if type_ == "int":
        return isinstance(value, int) and not isinstance(value, bool), value
    if type_ == "bool":
        return isinstance(value, bool), value
    if type_ == "str":
        return isinstance(value, str), value
    raise AssertionError(type_)


class _Builder:
    """Collects every problem of one case, then builds the specs or raises CaseError."""

    def __init__(self, source: str, path, from_set: set[str], problems: list[str]):
        self.source, self.path, self.from_set, self.problems = source, path, from_set, problems
        self.bad: set[str] = set()  # dotted keys with a problem: cross-checks skip them
        self.given: set[str] = set()

    def problem(self, dotted: str, what: str):
        sec_key = ".".join(dotted.split(".")[:2]).split("[")[0]
        where = f"{self.source} (command line)" if sec_key in self.from_set else self.source
        self.problems.append(f"{where}: {dotted}: {what}")
        self.bad.add(sec_key)

    def value(self, key: Key, raw, dotted: str | None = None):
        """Type-check and range-check ``raw`` for ``key``; problems recorded; value or None."""
        dotted = dotted or key.dotted
        if key.type.startswith("list["):
            if not isinstance(raw, list):
                self.problem(dotted, f"expected {TYPE_WORDS[key.type]}, got {_show(raw)}")
                return None
            items = []
            for i, item in enumerate(raw):
                v = self._scalar(key, item, f"{dotted}[{i}]", key.type[5:-1])
                items.append(v)
            return None if dotted in self.bad else tuple(items)
        return self._scalar(key, raw, dotted, key.type)

    def _scalar(self, key: Key, raw, dotted: str, type_: str):
        ok, v = _coerce_scalar(raw, type_)
        if not ok:
            finite = type_ == "float" and isinstance(raw, float)
            word = "a finite number" if finite else TYPE_WORDS[type_]
            self.problem(dotted, f"expected {word}, got {_show(raw)}")
            return None
        if key.choices and v not in key.choices:
            listed = ", ".join(_show(c) for c in key.choices)
            close = _close(v, key.choices) if isinstance(v, str) else None
            hint = f"; did you mean '{close}'?" if close else ""
            self.problem(dotted, f"{_show(raw)} is not a choice (expected one of {listed}{hint})")
            return None
        if key.check and not key.check.ok(v):
            what = "out of range" if type_ in ("float", "int") else "not allowed"
            self.problem(dotted, f"{_show(raw)} is {what} (expected {key.check.expected})")
            return None
        return v

    # -- sections

    def build(self, data: dict, overrides: tuple[str, ...]) -> Case:
        values: dict[str, dict] = {s: {} for s in SECTIONS}
        for section, table in data.items():
            if section not in SECTIONS:
                hint = _suggest(section, SECTIONS) or f" (expected one of {', '.join(SECTIONS)})"
                self.problem(section, f"unknown section{hint}")
            elif not isinstance(table, dict):
                self.problem(section, f"expected a table [{section}], got {_show(table)}")
        kind = self._test_kind(data)
        for section in SECTIONS:
            table = data.get(section, {})
            # a section that is not a table was reported; its keys take their defaults
            self._section(section, table if isinstance(table, dict) else {}, values[section],
                          kind)
        if kind is None:
            kind = "slump"  # only to finish the checks; a problem is already recorded
        self._cross_checks(values, kind)
        if self.problems:
            raise CaseError(self.problems)
        mix = MixSpec(**values["mix"])
        paste = PasteSpec(**values["paste"])
        mix_result = mixcalc.characterize(mix, paste)
        sim = values["simulation"]
        if sim["friction_wall"] is None:
            sim["friction_wall"] = sim["friction_paste"]
        if sim["out_of_plane_thickness_mm"] is None and sim["dimension"] == 2:
            sim["out_of_plane_thickness_mm"] = (4.0 / 3.0 * sim["coarse_grain"]
                                                * mix_result.mean_core_radius_m * 1e3)
        test = values["test"]
        if test["fill_height_mm"] is None:
            test["fill_height_mm"] = test["taper_height_mm"] + test["outlet_height_mm"]
        if values["output"]["name"] is None:
            values["output"]["name"] = self.path.stem if self.path else "case"
        return Case(path=self.path, given=data, mix=mix, paste=paste,
                    test=TestSpec(**test), simulation=SimulationSpec(**sim),
                    output=OutputSpec(**values["output"]), overrides=overrides,
                    source=self.source, mix_result=mix_result)

    def _test_kind(self, data) -> str | None:
        table = data.get("test", {})
        raw = table.get("kind", "slump") if isinstance(table, dict) else "slump"
        ok = _coerce_scalar(raw, "str")[0] and raw in TEST_KINDS
        return raw if ok else None

    def _section(self, section: str, table: dict, out: dict, kind: str | None):
        known = KEYS[section]
        for name, raw in table.items():
            dotted = f"{section}.{name}"
            if name not in known:
                self.problem(dotted, f"unknown key{_suggest(name, known)}")
                continue
            key = schema_key(section, name, kind)
            if section == "test" and key.kinds and kind is not None and kind not in key.kinds:
                owners = ", ".join(k for e in known[name] for k in e.kinds)
                self.problem(dotted, f"not a key of test kind '{kind}' (it belongs to: {owners})")
                continue
            self.given.add(dotted)
            if key.type == "table":
                out[name] = self._recipe(raw, dotted)
            else:
                out[name] = self.value(key, raw, dotted)
        for name in known:
            if name not in out:
                key = schema_key(section, name, kind)
                default = key.default
                if key.type == "table":
                    out[name] = self._recipe(default, f"{section}.{name}")
                else:
                    out[name] = default

    def _recipe(self, raw, dotted: str):
        if not isinstance(raw, dict):
            self.problem(dotted, f"expected a table of components, got {_show(raw)}")
            return ()
        if not raw:
            self.problem(dotted, "no components (expected at least one "
                                 "{ volume_fraction = …, density_g_cm3 = … })")
        parts = []
        for name, comp in raw.items():
            where = f"{dotted}.{name}"
            if not isinstance(comp, dict):
                self.problem(where, "expected a table { volume_fraction = …, density_g_cm3 = … }, "
                                f"got {_show(comp)}")
                continue
            got, meant = {}, set()
            for k, v in comp.items():
                if k not in RECIPE_KEYS:
                    meant.add(_close(k, RECIPE_KEYS))
                    self.problem(f"{where}.{k}", f"unknown key{_suggest(k, RECIPE_KEYS)}")
                else:
                    got[k] = self.value(RECIPE_KEYS[k], v, f"{where}.{k}")
            for k, key in RECIPE_KEYS.items():
                if k not in comp and k not in meant:
                    self.problem(f"{where}.{k}", f"missing (expected a number "
                                                 f"{key.check.expected}: {key.doc})")
            if all(got.get(k) is not None for k in RECIPE_KEYS):
                parts.append(PasteComponent(name, got["volume_fraction"], got["density_g_cm3"]))
        return tuple(parts)

    # -- checks across keys

    def _ok(self, *dotted: str) -> bool:
        return not any(d in self.bad for d in dotted)

    def _pick(self, *dotted: str) -> str:
        """The key a cross-key problem names: the first set on the command line, else the
        first given in the file, else the first."""
        for pool in (self.from_set, self.given):
            for d in dotted:
                if d in pool:
                    return d
        return dotted[0]

    def _cross_checks(self, v: dict, kind: str):
        m = v["mix"]
        f = ("mix.aggregate_volume_fraction", "mix.paste_volume_fraction",
             "mix.air_volume_fraction")
        if self._ok(*f):
            total = m["aggregate_volume_fraction"] + m["paste_volume_fraction"] \
                + m["air_volume_fraction"]
            if abs(total - 1.0) > SUM_TOLERANCE:
                self.problem(self._pick(f[1], f[0], f[2]), f"aggregate {m['aggregate_volume_fraction']:g} + paste "
                                    f"{m['paste_volume_fraction']:g} + air "
                                    f"{m['air_volume_fraction']:g} = {total:.4g} "
                                    f"(expected a sum of 1 ± {SUM_TOLERANCE:g})")
        dens = ("mix.specific_density_g_cm3", "mix.bulk_density_g_cm3")
        dens_ok = self._ok(*dens)
        if dens_ok and m["bulk_density_g_cm3"] > m["specific_density_g_cm3"]:
            dens_ok = False
            self.problem(dens[1], f"{m['bulk_density_g_cm3']:g} is above the specific density "
                                  f"{m['specific_density_g_cm3']:g} (expected bulk ≤ specific "
                                  "density: the packing density ζ = ρ_b/ρ_s cannot exceed 1)")
        if dens_ok and self._ok(*f):
            zeta = mixcalc.packing_density(m["bulk_density_g_cm3"], m["specific_density_g_cm3"])
            v_pv = mixcalc.void_paste_fraction(zeta, m["aggregate_volume_fraction"])
            if m["paste_volume_fraction"] - v_pv <= 0.0:
                self.problem("mix.paste_volume_fraction", mixcalc.no_excess_paste_message(
                    m["paste_volume_fraction"], v_pv).split(": ", 1)[1])
        self._grading_checks(m)
        recipe = v["paste"]["recipe"]
        if self._ok("paste.recipe") and recipe:
            total = sum(c.volume_fraction for c in recipe)
            if abs(total - 1.0) > SUM_TOLERANCE:
                self.problem("paste.recipe", f"volume fractions add up to {total:.4g} "
                                             f"(expected a sum of 1 ± {SUM_TOLERANCE:g})")
        self._test_checks(v["test"], kind)
        s = v["simulation"]
        if s["force_time_step"] and s["time_step_s"] is None and \
                self._ok("simulation.time_step_s"):
            self.problem("simulation.force_time_step",
                         "true without a time step (expected simulation.time_step_s as well)")

    def _grading_checks(self, m: dict):
        classes = ("mix.class_diameters_mm", "mix.class_volume_fractions")
        if not self._ok("mix.grading"):
            return
        if m["grading"] == "classes":
            for d in ("mix.aggregate_min_diameter_mm", "mix.aggregate_max_diameter_mm"):
                if d in self.given:
                    self.problem(d, "not used with grading = \"classes\" (expected "
                                    "class_diameters_mm, or a range grading)")
            for d in classes:
                if m[d.split(".")[1]] is None and self._ok(d):
                    self.problem(d, "missing (expected a list, needed with grading = \"classes\")")
            if not self._ok(*classes) or None in (m["class_diameters_mm"],
                                                  m["class_volume_fractions"]):
                return
            nd, nf = len(m["class_diameters_mm"]), len(m["class_volume_fractions"])
            if nd == 0:
                self.problem(classes[0], "empty (expected at least one class)")
            elif nd != nf:
                self.problem(classes[1], f"{nf} fractions for {nd} diameters (expected one "
                                         "volume fraction per class diameter)")
            else:
                total = sum(m["class_volume_fractions"])
                if abs(total - 1.0) > SUM_TOLERANCE:
                    self.problem(classes[1], f"fractions add up to {total:.4g} "
                                             f"(expected a sum of 1 ± {SUM_TOLERANCE:g})")
        else:
            for d in classes:
                if d in self.given:
                    self.problem(d, f"only used with grading = \"classes\" (grading is "
                                    f"'{m['grading']}')")
            r = ("mix.aggregate_min_diameter_mm", "mix.aggregate_max_diameter_mm")
            lo, hi = m["aggregate_min_diameter_mm"], m["aggregate_max_diameter_mm"]
            if self._ok(*r) and lo >= hi:
                self.problem(self._pick(r[1], r[0]),
                             f"minimum {lo:g} mm is not below the maximum {hi:g} mm (expected "
                             "min < max; a single size is grading = \"classes\")")

    def _test_checks(self, t: dict, kind: str):
        def ok(*names):
            return self._ok(*(f"test.{n}" for n in names))

        if kind == "slump" and ok("base_plate_size_mm", "cone_bottom_diameter_mm") \
                and t["base_plate_size_mm"] <= t["cone_bottom_diameter_mm"]:
            self.problem("test.base_plate_size_mm", "the cone does not fit on the plate "
                                                    "(expected more than cone_bottom_diameter_mm)")
        if kind == "vfunnel":
            if ok("outlet_width_mm", "top_width_mm") and t["outlet_width_mm"] >= t["top_width_mm"]:
                self.problem("test.outlet_width_mm", "not narrower than the top (expected "
                                                     "less than top_width_mm)")
            full = None
            if ok("fill_height_mm", "taper_height_mm", "outlet_height_mm"):
                full = t["taper_height_mm"] + t["outlet_height_mm"]
            if full is not None and t["fill_height_mm"] is not None \
                    and t["fill_height_mm"] > full:
                self.problem("test.fill_height_mm", f"{t['fill_height_mm']:g} is above the "
                                                    f"funnel (expected ≤ {full:g} mm)")
        if kind == "settle" and ok("lattice_spacing_mm", "grain_diameter_mm", "jitter_mm",
                                   "first_layer_height_mm", "box_size_mm", "lattice_nx",
                                   "lattice_ny"):
            a, d, j = t["lattice_spacing_mm"], t["grain_diameter_mm"], t["jitter_mm"]
            if d + 2 * j > a:
                self.problem("test.lattice_spacing_mm", f"{a:g} lets neighbours overlap "
                                                        f"(expected ≥ grain diameter + 2·jitter"
                                                        f" = {d + 2 * j:g} mm)")
            if t["first_layer_height_mm"] < d / 2:
                self.problem("test.first_layer_height_mm", "the lowest grains would cut the "
                                                           f"floor (expected ≥ {d / 2:g} mm)")
            need = (max(t["lattice_nx"], t["lattice_ny"]) - 0.5) * a + d / 2 + j
            if t["box_size_mm"] < need:
                self.problem("test.box_size_mm", f"{t['box_size_mm']:g} is too small for the "
                                                 f"lattice (expected ≥ {need:g} mm)")


# ----------------------------------------------------------------------------- reference docs

_DOC_INTRO = """\
# Case files

<!-- Generated from the schema in scc_dem/case.py by `python -m scc_dem.case >
docs/case-files.md`; a test fails when this file and the code differ. Edit the schema. -->

A case is one TOML file with up to five sections: `[mix]`, `[paste]`, `[test]`,
`[simulation]`, `[output]`. Every key below has a default (or is optional), so an empty
file is a valid case: the paper's mix A with paste N3 in the 2D slump test. Units are part
of the key names (`_mm`, `_g_cm3`, `_pa`, `_s`); values are plain numbers. Integers are
accepted where a number is expected; `true`/`false` are not numbers.

```toml
[mix]
aggregate_min_diameter_mm = 1.4
aggregate_max_diameter_mm = 1.7
grading = "volume-uniform"

[paste]
characteristic_stress_pa = 22

[test]
kind = "slump"
```

`sccdem check CASE` validates a file and prints the resolved case (every key with its
effective value and where it came from) and the derived mix quantities. Every problem is
reported at once, one line each, as `FILE: section.key: what is wrong (expected …)`, and
the command exits with code 2:

```
cases/x.toml: mix.aggregate_max_diameter: unknown key (did you mean 'aggregate_max_diameter_mm'?)
cases/x.toml: paste.characteristic_stress_pa: expected a number, got 'abc'
cases/x.toml: test.lift_time_s: not a key of test kind 'vfunnel' (it belongs to: slump)
cases/x.toml: line 3, column 7: malformed TOML: expected newline or end of document after a \
statement
```

**Overrides.** `--set section.key=value` (repeatable) changes any key from the command
line, after the file is read and before it is validated; the value is read as a TOML value
(`0.36`, `true`, `[1.4, 1.7]`, `"text"`), and anything that is not TOML is taken as a
plain string (`--set mix.grading=number-uniform`). Nested keys work:
`--set paste.recipe.cement.volume_fraction=0.36`. Problems with a key set on the command line
(by `--set` or by an option such as `sccdem mix --bulk-density`) say `FILE (command line)`.

**Sums.** `V_s + V_pt + air`, the class volume fractions and the recipe volume fractions
must each add up to 1 within 0.001.
"""

_TYPE_DOC = {"float": "number", "int": "integer", "bool": "boolean", "str": "string",
             "list[float]": "list of numbers", "list[str]": "list of strings", "table": "table"}


def _toml_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:.10g}" if value != round(value) or abs(value) >= 1e15 else f"{value:.1f}"
    return str(value)


def _doc_row(k: Key) -> str:
    default = k.default_text if k.default_text else f"`{_toml_literal(k.default)}`"
    allowed = k.check.expected if k.check else ""
    if k.choices:
        allowed = ", ".join(_toml_literal(c) for c in k.choices)
    if k.type == "list[float]" and allowed:
        allowed = f"each {allowed}"
    if k.type == "list[str]" and allowed:
        allowed = f"each of {allowed}"
    return (f"| `{k.name}` | {_TYPE_DOC[k.type]} | {default} | {k.unit or '—'} | "
            f"{allowed or '—'} | {k.doc} |")


_HEAD = "| key | type | default | unit | allowed | meaning |\n|---|---|---|---|---|---|"


def case_reference_markdown() -> str:
    """docs/case-files.md: the intro above and one table per section, from ``SCHEMA``."""
    out = [_DOC_INTRO]
    for section in SECTIONS:
        out.append(f"## [{section}]\n\n{SECTION_DOCS[section]}\n")
        if section == "test":
            out.append(_HEAD)
            out.append(_doc_row(schema_key("test", "kind")))
            for kind in TEST_KINDS:
                out.append(f"\n### kind = \"{kind}\"\n\n{_HEAD}")
                out += [_doc_row(k) for k in SCHEMA if kind in k.kinds]
            out.append("")
            continue
        out.append(_HEAD)
        out += [_doc_row(k) for k in SCHEMA if k.section == section]
        out.append("")
        if section == "paste":
            out.append(_recipe_doc())
    return "\n".join(out).rstrip() + "\n"


def _recipe_doc() -> str:
    rows = "\n".join(f"| {name} | {c['volume_fraction']:g} | {c['density_g_cm3']:g} |"
                     for name, c in DEFAULT_RECIPE.items())
    return f"""### [paste.recipe]

One entry per component, each a table with `volume_fraction` (volume per unit paste
volume, 0 … 1) and `density_g_cm3` (> 0, g/cm³); the fractions must add up to 1 ± 0.001.
The paste density is the volume-weighted mean Σ f_i ρ_i / Σ f_i, unless
`paste.density_g_cm3` is given. A `[paste.recipe]` in the file replaces the whole default
recipe; `--set paste.recipe.NAME.KEY=…` changes one entry of the effective recipe.

```toml
[paste.recipe]
cement = {{ volume_fraction = 0.365, density_g_cm3 = 3.15 }}
water = {{ volume_fraction = 0.413, density_g_cm3 = 1.00 }}
```

Default: the paper's Table 2. Its three proportions add up to 0.992; the 0.008 remainder is
taken as the superplasticizer, at an assumed density of 1.07 g/cm³ (typical of
polycarboxylate ether solutions). That gives ρ_p = 2.136 g/cm³ (PHYSICS.md quotes ≈ 2.13 from
the three main components alone).

| component | volume_fraction | density_g_cm3 |
|---|---|---|
{rows}
"""


if __name__ == "__main__":
    print(case_reference_markdown(), end="")
