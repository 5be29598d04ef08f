#!/usr/bin/env python3
"""The automatic time step of a case against the paste's viscosity (docs/model.md §7).

    .venv/bin/python benchmarks/time_step_table.py cases/slump_N1_3d.toml --viscosities 5,25,50 \\
        [--set KEY=VALUE …] [--elements 2000] [--seed 1]

For each viscosity: dt_crit (s), the contact that bounds it (its k, N/m, and damping ratio ζ),
and the step at the case's safety factor, with the film on (the run's law) and off (the pour,
which settles without the film's viscosity). The elements are ``--elements`` cores drawn
from the case's grading as the scenes draw them (``scenes.common.sample_elements``) — the
bound depends on the sizes present, not on how they are placed. Prints no timing: it is what
a run's step will be, and so what its cost grows with.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.case.load import load_case  # noqa: E402
from scc_dem.engine.timestep import choose_time_step  # noqa: E402
from scc_dem.scenes.common import contact_parameters, sample_elements  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case")
    ap.add_argument("--viscosities", default="5,25,50", help="Pa·s, comma-separated")
    ap.add_argument("--set", action="append", default=[], help="extra case overrides")
    ap.add_argument("--elements", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    print(f"{'η (Pa·s)':>9} {'film':>5} {'dt_crit (s)':>12} {'k (N/m)':>9} {'ζ':>6} {'dt (s)':>10}")
    for eta in (float(v) for v in a.viscosities.split(",")):
        case = load_case(a.case, [*a.set, f"paste.plastic_viscosity_pa_s={eta:g}"])
        elements = sample_elements(case, a.elements, np.random.default_rng(a.seed))
        for film in (True, False):
            law, p = contact_parameters(case, elements, 0.3, film)
            ts = choose_time_step(law, p, elements.radius, elements.layer, elements.mass,
                                  safety=case.simulation.time_step_safety)
            print(f"{eta:9g} {'on' if film else 'off':>5} {ts.critical:12.3e} {ts.stiffness:9.3g} "
                  f"{ts.damping_ratio:6.3g} {ts.dt:10.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
