#!/usr/bin/env python3
"""The yield stress a network of sliding paste contacts carries, and the contacts a run's
frame actually holds (docs/validation.md §3, "What a bonded network's strength should be").

    .venv/bin/python benchmarks/network_strength.py                      # the closed form only
    .venv/bin/python benchmarks/network_strength.py RUN.h5 [RUN.h5 …] [--frame -1]

The closed form (Rothenburg & Bathurst's stress of an assembly, σ_ij = (N_c/V)·⟨l_i f_j⟩, with
every contact sliding at the Bingham law's F_y = α_y·Cs·πR*², R* = d_c/4, branch length d_o
and the tangential force along the shearing's projection onto the contact plane):

    τ0 = c1 · (3/16) · z · φ_c · (d_o/d_c) · α_y · Cs,   c1 = ⟨|P_n·D·n|⟩ over isotropic normals

(D the unit simple shear, P_n the projection onto the plane normal to n; c1 is computed here
by a seeded Monte Carlo mean, 0.297). z: sliding contacts per element; φ_c: the cores' volume
fraction; d_o/d_c: outer over core diameter.

On a run file's frame it counts the pairs whose paste layers touch (core gap below δ_i + δ_j:
zones A and B of the law) and those within the largest rupture distance (zone C as well — a
bridge may hold there, or may have broken: the run file does not keep the bridge states), as
contacts per element z, and prints the τ0 the closed form gives for each count beside the
Roussel–Coussot τ0 of the run's spread (for a slump run).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.contact.params import rupture_distance  # noqa: E402
from scc_dem.engine.neighbors import build_neighbor_list  # noqa: E402
from scc_dem.output.reader import read_run  # noqa: E402
from scc_dem.references import pancake_yield_stress_3d  # noqa: E402



def sliding_projection_mean(samples: int = 400_000, seed: int = 0) -> float:
    """c1 = ⟨|P_n·D·n|⟩ for D = (e_x e_z + e_z e_x)/2 over isotropic unit normals n."""
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(samples, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    dn = np.zeros_like(n)
    dn[:, 0], dn[:, 2] = 0.5 * n[:, 2], 0.5 * n[:, 0]
    tangential = dn - np.sum(n * dn, axis=1)[:, None] * n
    return float(np.mean(np.linalg.norm(tangential, axis=1)))


def network_yield_stress(z: float, phi_c: float, outer_over_core: float, alpha_y: float,
                         cs: float, c1: float) -> float:
    """τ0 (Pa) of a network with z sliding paste contacts per element (the closed form)."""
    return c1 * 3.0 / 16.0 * z * phi_c * outer_over_core * alpha_y * cs


def contacts_per_element(pos: np.ndarray, radius: np.ndarray, delta: float,
                         rupture_factor: float) -> tuple[float, float]:
    """(z with the layers touching, z within the largest rupture distance) of one frame."""
    reach = rupture_distance(2.0 * delta, 0.5 * float(radius.max()), rupture_factor)
    start, nb = build_neighbor_list(pos, radius, reach, 2.0 * float(radius.max()) + reach)
    rows = np.repeat(np.arange(len(radius)), np.diff(start))
    gap = np.linalg.norm(pos[rows] - pos[nb], axis=1) - radius[rows] - radius[nb]
    n = len(radius)
    return 2.0 * np.count_nonzero(gap < 2.0 * delta) / n, 2.0 * np.count_nonzero(gap < reach) / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="*", type=Path)
    ap.add_argument("--frame", type=int, default=-1)
    ap.add_argument("--phi-core", type=float, default=0.50, help="φ_c (mix A: V_s = 0.50)")
    ap.add_argument("--outer-over-core", type=float, default=1.142,
                    help="d_o/d_c (mix A: (1.535 + 2·0.109)/1.535 mm)")
    ap.add_argument("--alpha-y", type=float, default=30.0, help="the law's α_y (default 30)")
    a = ap.parse_args(argv)
    c1 = sliding_projection_mean()
    per_cs = network_yield_stress(1.0, a.phi_core, a.outer_over_core, a.alpha_y, 1.0, c1)
    print(f"c1 = {c1:.4f}; τ0 = {per_cs:.3f}·z·Cs (φ_c {a.phi_core:g}, d_o/d_c "
          f"{a.outer_over_core:g}, α_y {a.alpha_y:g}): z = 6 → {6 * per_cs:.2f}·Cs")
    if not a.runs:
        return 0
    print("| run | N | Cs (Pa) | z, layers touching | z, within rupture | τ0 of those (Pa) "
          "| τ0 of D, Roussel–Coussot (Pa) |")
    print("|---|---|---|---|---|---|---|")
    for path in a.runs:
        run = read_run(path)
        fr = run["frame"](a.frame)
        pos, radius = np.asarray(fr["position"], float), np.asarray(fr["radius"], float)
        delta = run["paste_layer_thickness"] or 0.0
        case = run["case_resolved"]
        cs = float(case.get("paste", {}).get("characteristic_stress_pa", float("nan")))
        angle = float(case.get("paste", {}).get("bridge_contact_angle_deg", 0.0) or 0.0)
        rf = 1.0 + 0.5 * math.radians(angle)        # as contact.params.two_phase_params
        if pos.shape[1] == 2:
            print(f"| {path.name} | 2D: the closed form is for 3D |||||")
            continue
        z_touch, z_reach = contacts_per_element(pos, radius, delta, rf)
        res = run["results"]
        tau_rc = None
        test = case.get("test", {})
        if res.get("spread_diameter_mm") and res.get("reference_mass_kg") and "cone_height_mm" in test:
            # the cone's volume (a frustum) and the sample's density from its mass, as
            # benchmarks/validation.py does for the standard cone
            rb, rt = 0.5e-3 * test["cone_bottom_diameter_mm"], 0.5e-3 * test["cone_top_diameter_mm"]
            volume = math.pi * 1e-3 * test["cone_height_mm"] / 3.0 * (rb * rb + rb * rt + rt * rt)
            tau_rc = pancake_yield_stress_3d(res["spread_diameter_mm"] * 1e-3,
                                             res["reference_mass_kg"] / volume, 9.81, volume)
        print(f"| {path.name} | {len(radius)} | {cs:g} | {z_touch:.2f} | {z_reach:.2f} | "
              f"{network_yield_stress(z_touch, a.phi_core, a.outer_over_core, a.alpha_y, cs, c1):.0f}"
              f" / {network_yield_stress(z_reach, a.phi_core, a.outer_over_core, a.alpha_y, cs, c1):.0f}"
              f" | {'—' if tau_rc is None else f'{tau_rc:.1f}'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
