"""Analytic references the simulated tests are compared with — not measurements: the
Roussel–Coussot pancake of a yield-stress fluid (the slump's final spread and profile),
the slump regime of the Abrams cone, and Beverloo's discharge of a dry granular material
through an orifice (the V-funnel's cohesionless limit). Pure functions, SI units.

:func:`pancake_spread_3d`, :func:`pancake_yield_stress_3d`, :func:`pancake_spread_2d`,
:func:`pancake_yield_stress_2d`, :func:`pancake_profile`, :func:`slump_regime`,
:func:`beverloo_mass_flow_rate`.
"""

from __future__ import annotations

import math

import numpy as np


def pancake_yield_stress_3d(spread: float, rho: float, g: float, volume: float) -> float:
    """Yield stress τ0, Pa, of a yield-stress fluid whose axisymmetric pancake of
    ``volume`` Ω (m³) spreads to diameter ``spread`` D (m): τ0 = 225 ρ g Ω² / (128 π² R⁵),
    R = D/2 (Roussel & Coussot 2005, J. Rheol. 49:705, pancake regime: D well above
    the cone's 200 mm, inertia and surface tension neglected)."""
    R = spread / 2.0
    return 225.0 * rho * g * volume**2 / (128.0 * math.pi**2 * R**5)


def pancake_spread_3d(tau0: float, rho: float, g: float, volume: float) -> float:
    """Final spread diameter D, m, of the 3D pancake: the inverse of
    :func:`pancake_yield_stress_3d`, D = 2 (225 ρ g Ω² / (128 π² τ0))^(1/5)."""
    return 2.0 * (225.0 * rho * g * volume**2 / (128.0 * math.pi**2 * tau0)) ** 0.2


def pancake_yield_stress_2d(spread: float, rho: float, g: float, area: float) -> float:
    """Plane-strain analogue: τ0, Pa, of a deposit of cross-section ``area`` A (m²) and
    width ``spread`` 2L, from h(x) = √(2 τ0 (L − |x|)/(ρ g)) whose area is
    A = (4/3) √(2 τ0/(ρ g)) L^(3/2): τ0 = (ρ g / 2) (3 A / (4 L^(3/2)))²."""
    L = spread / 2.0
    return 0.5 * rho * g * (3.0 * area / (4.0 * L**1.5)) ** 2


def pancake_spread_2d(tau0: float, rho: float, g: float, area: float) -> float:
    """Width 2L, m, of the plane-strain pancake of cross-section ``area`` (m²):
    L = (3 A / (4 √(2 τ0/(ρ g))))^(2/3)."""
    return 2.0 * (3.0 * area / (4.0 * math.sqrt(2.0 * tau0 / (rho * g)))) ** (2.0 / 3.0)


def pancake_profile(r, tau0: float, rho: float, g: float, spread: float) -> np.ndarray:
    """Pancake height h, m, at distance ``r`` (m, array) from the centre (3D: radius;
    2D: |x|): h = √(2 τ0 (R − |r|)/(ρ g)) for |r| < R = spread/2, else 0 (Roussel &
    Coussot 2005, from the balance of the yield stress with the hydrostatic gradient)."""
    R = spread / 2.0
    r = np.abs(np.asarray(r, dtype=np.float64))
    return np.sqrt(2.0 * tau0 * np.clip(R - r, 0.0, None) / (rho * g))


def slump_regime(tau0: float, rho: float, g: float, H0: float = 0.3) -> float:
    """Dimensionless slump s' = H_s/H0 of the Abrams cone in the slump regime
    (Schowalter & Christensen 1998; Saak, Jennings & Shah 2004). With
    τ0' = τ0/(ρ g H0), the unyielded height h0' ∈ [0, 1] solves
    τ0' = ((1 + h0')³ − 1)/(6 (1 + h0')²) (found by bisection; the 7 = 2³ − 1 below and
    the cube are the frustum with top radius half the bottom), and
    s' = 1 − h0' − 2 τ0' ln(7/((1 + h0')³ − 1)). τ0' ≥ 7/24 means no slump (0); τ0 → 0
    gives s' → 1. Valid for slumps well below the pancake regime."""
    t = tau0 / (rho * g * H0)
    if t <= 0:
        return 1.0
    if t >= 7.0 / 24.0:
        return 0.0

    def f(h):
        return ((1.0 + h) ** 3 - 1.0) / (6.0 * (1.0 + h) ** 2) - t

    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            hi = mid
        else:
            lo = mid
        if hi - lo < 1e-15:
            break
    h0 = 0.5 * (lo + hi)
    return float(max(1.0 - h0 - 2.0 * t * math.log(7.0 / ((1.0 + h0) ** 3 - 1.0)), 0.0))


def beverloo_mass_flow_rate(bulk_density: float, outlet_width: float, grain_diameter: float,
                            dimension: int = 3, *, outlet_length: float | None = None,
                            g: float = 9.81, C: float | None = None, k: float = 1.5) -> float:
    """Beverloo's law for a dry granular discharge through an orifice (reference only:
    it ignores the paste, so it bounds nothing for SCC; it is the cohesionless limit).

    - 3D circular orifice of diameter D (``outlet_width``): W = C ρ_b √g (D − k d)^(5/2),
      kg/s, C = 0.58, k = 1.5 (Beverloo, Leniger & van de Velde 1961; Nedderman 1992:
      C 0.55–0.65, k 1.3–2.9 with grain shape).
    - 3D rectangular slot b × L (``outlet_width`` b ≤ ``outlet_length`` L):
      W = C ρ_b √g (L − k d)(b − k d)^(3/2), kg/s, C = 1.03 (Myers & Sellers 1971, as
      quoted by Nedderman 1992). The V-funnel outlet (65 × 75 mm) is such a slot.
    - 2D (plane flow through a slit of width b): the same slot law per unit depth,
      W = C ρ_b √g (b − k d)^(3/2), kg/(s·m), C = 1.03; quasi-2D disc experiments
      (Mankoc et al. 2007) fit the 3/2 power with a prefactor of that order.
    ``bulk_density`` ρ_b in kg/m³, lengths in m. Returns 0 when the opening is not
    wider than k d (no steady flow; the law says nothing about clogging)."""
    if dimension not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, got {dimension!r}")
    b = outlet_width - k * grain_diameter
    if b <= 0:
        return 0.0
    if dimension == 3 and outlet_length is None:
        return (0.58 if C is None else C) * bulk_density * math.sqrt(g) * b**2.5
    C = 1.03 if C is None else C
    if dimension == 2:
        return C * bulk_density * math.sqrt(g) * b**1.5
    length = outlet_length - k * grain_diameter
    return C * bulk_density * math.sqrt(g) * max(length, 0.0) * b**1.5
