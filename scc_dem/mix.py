"""Mix characterization by the excess-paste theory (PHYSICS §1; the paper's equations 1–5).

Pure functions from a mix (aggregate grading, densities, volume fractions) and a paste
(recipe or density) to the two-phase element's numbers: packing density ζ, void paste V_pv,
excess paste V_pex, grain counts N_i, paste-layer thickness δ_pex, and the densities.
SI units throughout (m, kg/m³, counts per m³); the case file's mm and g/cm³ are converted
where the specs are read.

A grading is a set of size classes. Explicit classes are used as given. A continuous
min–max range is cut into ``grading_bins`` diameter intervals, and each interval carries the
exact moments ∫ n(D) D^k dD (k = 0…3) of the stated distribution, so N and δ do not depend
on the number of bins; the bins only set how finely the per-class table and the sampling are
resolved (sampling is continuous within each bin).

- volume-uniform: equal aggregate volume in each diameter interval, n(D) ∝ D⁻³;
- number-uniform: equal number of grains in each diameter interval, n(D) = const.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import CaseError


GRADINGS = ("volume-uniform", "number-uniform", "classes")
GRADING_MEANING = {
    "volume-uniform": "equal volume in each diameter interval",
    "number-uniform": "equal number in each diameter interval",
    "classes": "explicit size classes",
}
MM = 1e-3
G_CM3 = 1e3  # kg/m³ per g/cm³


# ----------------------------------------------------------------------------- equations


def packing_density(bulk_density: float, specific_density: float) -> float:
    """ζ = ρ_b / ρ_s (eq. 1); any one density unit for both."""
    return bulk_density / specific_density


def void_paste_fraction(packing: float, aggregate_fraction: float) -> float:
    """V_pv = (1/ζ − 1)·V_s (eq. 2): the paste that fills the voids of the packed aggregate."""
    return (1.0 / packing - 1.0) * aggregate_fraction


def excess_paste_fraction(total_paste_fraction: float, void_paste: float) -> float:
    """V_pex = V_pt − V_pv (eq. 3): the paste left to coat the grains."""
    return total_paste_fraction - void_paste


def no_excess_paste_message(total_paste_fraction: float, void_paste: float) -> str:
    """The one-line problem for V_pex ≤ 0, naming the key the user would change."""
    return (f"mix.paste_volume_fraction: no excess paste, the mixture cannot flow: "
            f"V_pex = V_pt − V_pv = {total_paste_fraction:.4g} − {void_paste:.4g} = "
            f"{total_paste_fraction - void_paste:.4g} "
            f"(expected a paste volume fraction above the void paste {void_paste:.4g})")


def recipe_density(volume_fractions, densities) -> float:
    """Paste density as the volume-weighted mean Σ f_i ρ_i / Σ f_i (units of ``densities``).

    Dividing by Σ f_i makes a recipe whose fractions add up to 1 within rounding give the
    density of exactly one unit of paste volume.
    """
    f = np.asarray(volume_fractions, dtype=float)
    rho = np.asarray(densities, dtype=float)
    return float(np.dot(f, rho) / f.sum())


def class_moments(diameters_m, counts_per_m3) -> np.ndarray:
    """Moments M_k = N_i·D_i^k (k = 0…3) of discrete classes; shape (4, n_classes)."""
    d = np.asarray(diameters_m, dtype=float)
    n = np.asarray(counts_per_m3, dtype=float)
    return np.stack([n * d**k for k in range(4)])


def range_moments(edges_m, kind: str, aggregate_fraction: float) -> np.ndarray:
    """Exact per-bin moments ∫ n(D) D^k dD, k = 0…3, of a continuous grading; shape (4, bins).

    ``edges_m``: (bins + 1,) increasing diameters, m. ``n(D)`` is normalised so that the
    grains fill the aggregate fraction V_s: (π/6)·Σ M_3 = V_s.
    """
    e = np.asarray(edges_m, dtype=float)
    d0, d1 = e[:-1], e[1:]
    a, b = e[0], e[-1]
    if kind == "volume-uniform":  # n(D) = C·D⁻³, (π/6)·C·(b − a) = V_s
        c = aggregate_fraction * 6.0 / (math.pi * (b - a))
        m = [0.5 * (d0**-2 - d1**-2), 1.0 / d0 - 1.0 / d1, np.log(d1 / d0), d1 - d0]
    elif kind == "number-uniform":  # n(D) = C, (π/6)·C·(b⁴ − a⁴)/4 = V_s
        c = aggregate_fraction / (math.pi / 6.0 * (b**4 - a**4) / 4.0)
        m = [(d1 ** (k + 1) - d0 ** (k + 1)) / (k + 1) for k in range(4)]
    else:
        raise ValueError(f"not a range grading: {kind!r}")
    return c * np.stack(m)


def layer_volume(delta_m: float, moments: np.ndarray) -> float:
    """Paste volume in layers of thickness δ around every grain, per unit mixture volume.

    4/3 π Σ N_i ((R_i + δ)³ − R_i³) (eq. 5) written with diameter moments:
    (π/6)·Σ (6δ M_2 + 12δ² M_1 + 8δ³ M_0), exact for classes and for continuous gradings.
    """
    m0, m1, m2 = (float(moments[k].sum()) for k in range(3))
    d = delta_m
    return math.pi / 6.0 * (6.0 * d * m2 + 12.0 * d * d * m1 + 8.0 * d**3 * m0)


def paste_layer_thickness(excess_paste: float, moments: np.ndarray, rtol: float = 1e-13) -> float:
    """δ_pex solving layer_volume(δ) = V_pex (eq. 5), m, by bisection.

    The layer volume is 0 at δ = 0 and strictly increasing, so there is one root; the upper
    bracket doubles from the mean grain diameter until it encloses it.
    """
    if excess_paste <= 0.0:
        raise ValueError("the excess paste must be > 0")
    lo = 0.0
    hi = float(moments[1].sum() / moments[0].sum())  # number-mean diameter
    while layer_volume(hi, moments) < excess_paste:
        lo, hi = hi, 2.0 * hi
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if layer_volume(mid, moments) < excess_paste:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# ----------------------------------------------------------------------------- the result


@dataclass(frozen=True, eq=False)
class MixResult:
    """The excess-paste characterization of one mix. SI units; arrays are read-only.

    ``class_*`` arrays have one entry per size class (the given classes, or the bins of a
    range, with ``class_edges_m`` their (n + 1,) bounds; None for explicit classes).
    """

    grading: str                      # which distribution was used, in words
    grading_kind: str                 # "volume-uniform", "number-uniform" or "classes"
    packing_density: float            # ζ = ρ_b/ρ_s
    void_paste_fraction: float        # V_pv
    excess_paste_fraction: float      # V_pex
    total_paste_fraction: float       # V_pt
    aggregate_fraction: float         # V_s
    air_fraction: float
    class_diameters_m: np.ndarray     # (n,) class diameters or bin centres, m
    class_edges_m: np.ndarray | None  # (n + 1,) bin edges of a range grading, m
    class_volume_fractions: np.ndarray  # (n,) fractions of the aggregate volume, sum 1
    class_counts_per_m3: np.ndarray   # (n,) N_i, grains per m³ of mixture
    moments: np.ndarray               # (4, n) ∫ n(D) D^k dD per class, k = 0…3 (SI)
    total_count_per_m3: float         # ΣN per m³
    paste_layer_thickness_m: float    # δ_pex
    mean_core_radius_m: float         # number-weighted mean grain radius
    specific_density_kg_m3: float     # ρ_s
    bulk_density_kg_m3: float         # ρ_b
    paste_density_kg_m3: float        # ρ_p
    paste_density_source: str         # "recipe" or "given"
    mixture_density_kg_m3: float      # V_s ρ_s + V_pt ρ_p (air massless)

    @property
    def paste_weight_share(self) -> float:
        """β = 1 − V_s(ρ_s − ρ_p)/ρ: the share of the mixture's weight its paste carries as
        pressure when the grains' buoyant weight is all the contacts carry (docs/model.md §6b)."""
        buoyant = self.aggregate_fraction * (self.specific_density_kg_m3 - self.paste_density_kg_m3)
        return min(max(1.0 - buoyant / self.mixture_density_kg_m3, 0.0), 0.99)

    @property
    def total_count_per_litre(self) -> float:
        """ΣN per litre of mixture (the paper's Table 1 unit)."""
        return self.total_count_per_m3 * 1e-3

    @property
    def element_density_kg_m3(self) -> float:
        """Element mass per unit core volume, ρ_s + ρ_p·V_pt/V_s (PHYSICS §2): each element
        carries its grain and its share of all the paste, so the assembly weighs what the
        sample weighs."""
        return (self.specific_density_kg_m3
                + self.paste_density_kg_m3 * self.total_paste_fraction / self.aggregate_fraction)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict: SI values plus mm / µm / g/cm³ / per-litre fields."""
        return {
            "grading": self.grading,
            "grading_kind": self.grading_kind,
            "packing_density": self.packing_density,
            "void_paste_fraction": self.void_paste_fraction,
            "excess_paste_fraction": self.excess_paste_fraction,
            "total_paste_fraction": self.total_paste_fraction,
            "aggregate_fraction": self.aggregate_fraction,
            "air_fraction": self.air_fraction,
            "paste_layer_thickness_m": self.paste_layer_thickness_m,
            "paste_layer_thickness_um": self.paste_layer_thickness_m * 1e6,
            "total_count_per_m3": self.total_count_per_m3,
            "total_count_per_litre": self.total_count_per_litre,
            "mean_core_radius_m": self.mean_core_radius_m,
            "mean_core_diameter_mm": 2e3 * self.mean_core_radius_m,
            "specific_density_kg_m3": self.specific_density_kg_m3,
            "bulk_density_kg_m3": self.bulk_density_kg_m3,
            "paste_density_kg_m3": self.paste_density_kg_m3,
            "paste_density_g_cm3": self.paste_density_kg_m3 / G_CM3,
            "paste_density_source": self.paste_density_source,
            "mixture_density_kg_m3": self.mixture_density_kg_m3,
            "paste_weight_share": self.paste_weight_share,
            "element_density_kg_m3": self.element_density_kg_m3,
            "classes": len(self.class_diameters_m),
            "class_diameters_mm": (self.class_diameters_m / MM).tolist(),
            "class_volume_fractions": self.class_volume_fractions.tolist(),
            "class_counts_per_litre": (self.class_counts_per_m3 * 1e-3).tolist(),
        }


def _read_only(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def characterize(mix, paste) -> MixResult:
    """The excess-paste characterization of ``mix`` with ``paste`` (PHYSICS §1).

    ``mix`` and ``paste``: a ``case.MixSpec`` and ``case.PasteSpec``, or any objects with
    their attributes (the case file's keys and units; ``paste.recipe`` of components with
    ``volume_fraction`` and ``density_g_cm3``) — read by name, so this module needs nothing
    from the case package. Raises CaseError when there is no excess paste (V_pex ≤ 0: the
    mixture cannot flow).
    Inputs are assumed validated (the case package does that, with file and key in each
    message).
    """
    v_s = mix.aggregate_volume_fraction
    v_pt = mix.paste_volume_fraction
    rho_s = mix.specific_density_g_cm3 * G_CM3
    rho_b = mix.bulk_density_g_cm3 * G_CM3
    zeta = packing_density(rho_b, rho_s)
    v_pv = void_paste_fraction(zeta, v_s)
    v_pex = excess_paste_fraction(v_pt, v_pv)
    if v_pex <= 0.0:
        raise CaseError([no_excess_paste_message(v_pt, v_pv)])

    kind = mix.grading
    if kind == "classes":
        d = np.asarray(mix.class_diameters_mm, dtype=float) * MM
        f = np.asarray(mix.class_volume_fractions, dtype=float)
        f = f / f.sum()
        order = np.argsort(d)
        d, f = d[order], f[order]
        counts = v_s * f / (math.pi / 6.0 * d**3)
        moments = class_moments(d, counts)
        edges = None
        sizes = ", ".join(f"{x:g}" for x in mix.class_diameters_mm)
        grading = f"classes: {len(d)} explicit size classes ({sizes} mm)"
    else:
        a, b = mix.aggregate_min_diameter_mm * MM, mix.aggregate_max_diameter_mm * MM
        edges = np.linspace(a, b, mix.grading_bins + 1)
        moments = range_moments(edges, kind, v_s)
        d = 0.5 * (edges[:-1] + edges[1:])
        counts = moments[0]
        f = math.pi / 6.0 * moments[3] / v_s
        grading = (f"{kind} over {mix.aggregate_min_diameter_mm:g}–"
                   f"{mix.aggregate_max_diameter_mm:g} mm ({GRADING_MEANING[kind]}; "
                   f"{mix.grading_bins} bins)")
    delta = paste_layer_thickness(v_pex, moments)
    total = float(moments[0].sum())

    if paste.density_g_cm3 is not None:
        rho_p, source = paste.density_g_cm3 * G_CM3, "given"
    else:
        rho_p = recipe_density([c.volume_fraction for c in paste.recipe],
                               [c.density_g_cm3 for c in paste.recipe]) * G_CM3
        source = "recipe"

    return MixResult(
        grading=grading,
        grading_kind=kind,
        packing_density=zeta,
        void_paste_fraction=v_pv,
        excess_paste_fraction=v_pex,
        total_paste_fraction=v_pt,
        aggregate_fraction=v_s,
        air_fraction=mix.air_volume_fraction,
        class_diameters_m=_read_only(d),
        class_edges_m=None if edges is None else _read_only(edges),
        class_volume_fractions=_read_only(f),
        class_counts_per_m3=_read_only(counts),
        moments=_read_only(moments),
        total_count_per_m3=total,
        paste_layer_thickness_m=delta,
        mean_core_radius_m=0.5 * float(moments[1].sum()) / total,
        specific_density_kg_m3=rho_s,
        bulk_density_kg_m3=rho_b,
        paste_density_kg_m3=rho_p,
        paste_density_source=source,
        mixture_density_kg_m3=v_s * rho_s + v_pt * rho_p,
    )


# ----------------------------------------------------------------------------- for the scenes


def sample_core_diameters(result: MixResult, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` grain diameters, m, drawn from the number distribution of ``result``'s grading.

    Explicit classes give their exact sizes. A range grading picks a bin with probability
    N_k/ΣN and then a diameter within it from the distribution's own density there
    (n ∝ D⁻³ or uniform), so the draw is continuous and, bins aside, exact.
    Scale-up (coarse graining) is the caller's: multiply the result by the factor.
    """
    counts = np.asarray(result.class_counts_per_m3)
    k = rng.choice(len(counts), size=n, p=counts / counts.sum())
    if result.class_edges_m is None:
        return np.asarray(result.class_diameters_m)[k].copy()
    d0 = result.class_edges_m[:-1][k]
    d1 = result.class_edges_m[1:][k]
    u = rng.random(n)
    if result.grading_kind == "volume-uniform":
        # inverse of the in-bin CDF F(D) = (d0⁻² − D⁻²)/(d0⁻² − d1⁻²) of n ∝ D⁻³
        return (d0**-2 - u * (d0**-2 - d1**-2)) ** -0.5
    return d0 + u * (d1 - d0)


def element_mass(core_radius_m, result: MixResult, dimension: int = 3,
                 thickness_m: float | None = None):
    """Mass of a two-phase element, kg: V_core·(ρ_s + ρ_p·V_pt/V_s) (PHYSICS §2).

    V_core is the sphere 4/3 π R³ in 3D and the disc cylinder π R²·t in 2D (``thickness_m``
    = the out-of-plane thickness t, required there). Works on scalars and arrays.
    """
    r = np.asarray(core_radius_m, dtype=float)
    if dimension == 3:
        volume = 4.0 / 3.0 * math.pi * r**3
    elif dimension == 2:
        if thickness_m is None:
            raise ValueError("a 2D element mass needs the out-of-plane thickness")
        volume = math.pi * r**2 * thickness_m
    else:
        raise ValueError(f"dimension must be 2 or 3, got {dimension!r}")
    mass = volume * result.element_density_kg_m3
    return float(mass) if mass.ndim == 0 else mass
