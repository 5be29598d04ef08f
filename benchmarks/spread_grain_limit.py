#!/usr/bin/env python3
"""The slump spread a yield-stress pancake reaches when it cannot be thinner than one grain
(docs/validation.md §2i): why coarse graining compresses the spread's dependence on Cs.

    .venv/bin/python benchmarks/spread_grain_limit.py                       # mix A, N1–N4
    .venv/bin/python benchmarks/spread_grain_limit.py --tau-per-cs 1.2 --coarse-grains 6,5,4

Roussel & Coussot's pancake (PHYSICS §7) has the profile h(r) = √(2τ0(R − r)/(ρg)): at its
edge it thins to nothing. A deposit of elements cannot: its front is at least one element
thick. So take the pancake's profile but end it where h falls to the element's diameter d
(a step of height d at the front; the edge ring of width w = ρgd²/(2τ0) that the continuum
would spread thinner is not there), and find the R that holds the cone's volume Ω:

    Ω = 2π√a [ (2/3)·R·u^(3/2) − (2/5)·u^(5/2) ]  from u = w to u = R,    a = 2τ0/(ρg)

(d = 0 gives Roussel–Coussot's τ0 = 225ρgΩ²/(128π²R⁵) exactly). D = 2(R − w). With τ0 ∝ Cs,
the weaker paste's edge ring is the wider one (w ∝ 1/τ0), so the spread of N4 loses more
than N1's and D(N4) − D(N1) shrinks as s grows. Printed per coarse-graining s: d (the mean
outer diameter of the mix's elements × s, or × ``--thickness-diameters``), the four
spreads and ΔD = D(N4) − D(N1).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.case import load_case  # noqa: E402

G = 9.81
PASTES = {"N1": 37.0, "N2": 29.0, "N3": 22.0, "N4": 11.0}    # Cs, Pa (Table 2)


def truncated_pancake_diameter(tau0: float, rho: float, volume: float, d: float) -> float:
    """D (m) of a Roussel–Coussot pancake of volume ``volume`` (m³) and yield stress ``tau0``
    (Pa) whose front is cut where it is ``d`` (m) thick (module docstring)."""
    a = 2.0 * tau0 / (rho * G)
    w = d * d / a

    def held(r: float) -> float:
        if r <= w:
            return 0.0
        f = lambda u: (2.0 / 3.0) * r * u ** 1.5 - 0.4 * u ** 2.5  # noqa: E731
        return 2.0 * math.pi * math.sqrt(a) * (f(r) - f(w))

    lo, hi = w, w + 10.0
    for _ in range(200):                       # bisection: held() grows with R
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if held(mid) < volume else (lo, mid)
    return 2.0 * (0.5 * (lo + hi) - w)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default=str(ROOT / "cases/slump_N1_3d.toml"),
                    help="a 3D slump case: its mix and cone (default: slump_N1_3d)")
    ap.add_argument("--tau-per-cs", type=float, default=0.97,
                    help="τ0 / Cs of the model's paste (0.97: the slope the 3D spreads gave, §2h)")
    ap.add_argument("--coarse-grains", default="12,9,6,5,4.5,4,3,2,1")
    ap.add_argument("--thickness-diameters", type=float, default=1.0,
                    help="the front's least thickness in mean outer element diameters")
    a = ap.parse_args(argv)
    case = load_case(a.case)
    mix, t = case.mix_result, case.test
    rho = mix.mixture_density_kg_m3
    r0, r1 = 0.5e-3 * t.cone_top_diameter_mm, 0.5e-3 * t.cone_bottom_diameter_mm
    h0 = 1e-3 * t.cone_height_mm
    volume = math.pi * h0 / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)
    outer = 2.0 * (mix.mean_core_radius_m + mix.paste_layer_thickness_m)     # at s = 1
    print(f"{a.case}: ρ = {rho:.0f} kg/m³, Ω = {volume * 1e3:.2f} L, mean outer diameter "
          f"{outer * 1e3:.3f} mm at s = 1; τ0 = {a.tau_per_cs}·Cs; the front at least "
          f"{a.thickness_diameters} outer diameter(s) thick\n")
    print("| s | d (mm) | " + " | ".join(f"D {p} (mm)" for p in PASTES) + " | ΔD N4 − N1 (mm) |")
    print("|---|---|" + "---|" * len(PASTES) + "---|")
    for s in (float(x) for x in a.coarse_grains.split(",")):
        d = a.thickness_diameters * outer * s
        ds = {p: truncated_pancake_diameter(a.tau_per_cs * cs, rho, volume, d)
              for p, cs in PASTES.items()}
        print(f"| {s:g} | {d * 1e3:.1f} | " + " | ".join(f"{v * 1e3:.0f}" for v in ds.values())
              + f" | {1e3 * (ds['N4'] - ds['N1']):.0f} |")
    print(f"| continuum (d = 0) | 0 | " + " | ".join(
        f"{truncated_pancake_diameter(a.tau_per_cs * cs, rho, volume, 0.0) * 1e3:.0f}"
        for cs in PASTES.values()) + " | |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
