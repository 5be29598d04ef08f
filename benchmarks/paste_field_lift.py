#!/usr/bin/env python3
"""How much of a slump deposit's weight the paste's pressure field carries, and how much the
contacts are left with (docs/validation.md §2i).

    .venv/bin/python benchmarks/paste_field_lift.py RUN.h5 [RUN.h5 …] [--frame -1]

On a frame of a slump run file (the last by default: the deposit at rest, the cone gone) the
field is solved as the run solves it (scenes/common.attach_paste_pressure: the same cell, the
plate at z = 0 as the only wall) but to convergence (4 000 SOR sweeps), and the force it puts
on every element (−β·m·g·∇φ) is summed. Printed: the field's total lift against the weight
(β where the discretisation were exact), the same by ring of the deposit, the spread of an
element's lift around β·m·g, and the horizontal push. Cross-check: the plate's load from the
contacts' normal law at rest (zones A–C, no dashpot; k_A is not in the run file, so a core contact counts its F_B0 only) must be the weight less the lift.
"""
from __future__ import annotations

import argparse
import math
import sys
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.contact.params import two_phase_params  # noqa: E402
from scc_dem.contact.two_phase import BRIDGE_INTACT, two_phase_elastic_area  # noqa: E402
from scc_dem.output.reader import read_run  # noqa: E402
from scc_dem.paste.pressure import PastePressure, element_forces  # noqa: E402
from scc_dem.walls import Plane, WallSet  # noqa: E402

G = 9.81


def plate_load(pos, rad, delta, cs, a0, a1):
    """The plate's load from the contacts at rest, N: the two-phase normal law against a wall
    (``contact.two_phase``; R* = R_i, h = δ, A = πR_i², no dashpot), the bridge intact."""
    p = two_phase_params(k_a=0.0, cs=cs, alpha0=a0, alpha1=a1)
    s_n = pos[:, -1] - rad
    return float(sum(two_phase_elastic_area.py_func(p, s, delta, r, math.pi * r * r,
                                                    BRIDGE_INTACT)[0]
                     for s, r in zip(s_n, rad)))


def lift(path: Path, frame: int) -> None:
    run = read_run(path)
    if run["kind"] != "slump" or run["dimension"] != 3:
        raise SystemExit(f"{path}: a 3D slump run file is needed (found {run['dimension']}D {run['kind']})")
    f = run["frame"](frame)
    pos = np.ascontiguousarray(f["position"], float)
    rad = np.asarray(f["radius"], float)
    n = len(rad)
    mass = np.asarray(run["constants"]["mass"], float)[:n]
    delta = float(np.atleast_1d(run["paste_layer_thickness"])[0])
    res, case = run["results"], run["case_resolved"]
    co = res["paste_coefficients"]
    beta = float(co["pressure_share"])
    cell = float(case["simulation"].get("paste_pressure_cell_diameters", 1.5)) * 2.0 * float((rad + delta).max())
    walls = WallSet(3)
    walls.add("plate", Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
    sim = types.SimpleNamespace(state=types.SimpleNamespace(position=pos, n=n, dimension=3), walls=walls)
    op = PastePressure(beta, cell, first_sweeps=4000)
    op.update(sim)
    force = element_forces(pos, op.paste, op.mask, op.head, cell, op.lo, beta * G, mass)
    weight = mass * G
    w = weight.sum()
    up = force[:, 2]
    print(f"{path} (frame {frame}, t = {run['frame_times'][frame]:.2f} s): {n} elements, "
          f"β {beta:.3f}, cell {cell * 1e3:.1f} mm")
    print(f"  field's lift / weight {up.sum() / w:.3f}   contacts' share {1 - up.sum() / w:.3f} "
          f"(exact field: {1 - beta:.3f})")
    cs = float(case["paste"]["characteristic_stress_pa"])
    cores = int((pos[:, 2] - rad < 0.0).sum())
    load = plate_load(pos, rad, delta, cs, float(co["bond_alpha_0"]), float(co["bond_alpha_1"]))
    print(f"  plate's load from the contacts at rest / weight {load / w:.3f}"
          + (f" (without the cores' k_A term of {cores} core contacts)" if cores else ""))
    r = np.hypot(pos[:, 0] - pos[:, 0].mean(), pos[:, 1] - pos[:, 1].mean())
    share = up / weight
    for lo, hi in [(0, 100), (100, 200), (200, 250), (250, 300), (300, 500)]:
        m = (r >= lo / 1e3) & (r < hi / 1e3)
        if m.any():
            push = np.hypot(force[m, 0], force[m, 1]).sum() / weight[m].sum()
            print(f"  r {lo:3d}–{hi:3d} mm: {m.sum():5d} elements, lift / weight {share[m].mean():.3f}, "
                  f"top {pos[m, 2].max() * 1e3:5.1f} mm, horizontal push / weight {push:.3f}")
    q = np.percentile(share / beta, [1, 10, 50, 90, 99, 100])
    print("  an element's lift / (β·m·g), percentiles 1 10 50 90 99 100: " + " ".join(f"{v:.2f}" for v in q))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--frame", type=int, default=-1)
    a = ap.parse_args(argv)
    for p in a.runs:
        lift(p, a.frame)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
