#!/usr/bin/env python3
"""Run a case with the paste-pressure field solved more often or more thoroughly than the
scenes do, to see what its numerics cost (docs/validation.md §2e).

    .venv/bin/python benchmarks/pressure_field_probe.py --every 1 --sweeps 20 -- \\
        run cases/slump_small.toml --json --set simulation.dimension=3 ...

``--every N``: steps between two solves of the field (the scenes' ``PRESSURE_EVERY_STEPS``,
10); ``--sweeps M``: SOR sweeps per solve after the first (``PastePressure``'s 20). Everything
after ``--`` is an ``sccdem`` command line, run in this process with those two settings
patched in. Not a case key on purpose: these are numerical settings under study, not
something a user should tune per case until the study says what they must be.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--" not in argv:
        print("usage: pressure_field_probe.py [--every N] [--sweeps M] -- <sccdem arguments>",
              file=sys.stderr)
        return 2
    k = argv.index("--")
    ap = argparse.ArgumentParser()
    ap.add_argument("--every", type=int, default=None)
    ap.add_argument("--sweeps", type=int, default=None)
    a = ap.parse_args(argv[:k])

    import scc_dem.paste.pressure as pressure
    import scc_dem.scenes.common as common
    if a.every is not None:
        common.PRESSURE_EVERY_STEPS = a.every
    if a.sweeps is not None:
        init = pressure.PastePressure.__init__

        def patched(self, share, cell, every_steps=10, sweeps=20, first_sweeps=400, omega=1.8):
            init(self, share, cell, every_steps=every_steps, sweeps=a.sweeps,
                 first_sweeps=first_sweeps, omega=omega)
        pressure.PastePressure.__init__ = patched

    from scc_dem.cli import app
    sys.argv = ["sccdem"] + argv[k + 1:]
    return app()


if __name__ == "__main__":
    sys.exit(main())
