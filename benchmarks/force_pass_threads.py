#!/usr/bin/env python3
"""The settle scene's force pass alone (gravity, pairs, walls: ``forces.law_forces``) on the
state a real run left after STEPS steps, at one chunk on one thread and two chunks on two,
alternately, best of 5 × 200 passes each; then how the engine's split by listed pairs shares
the touching pairs between the two chunks (docs/performance-log.md, "Why two threads do not pay
yet"). Run it with this project's other runs stopped.

    .venv/bin/python benchmarks/force_pass_threads.py 16000     # the settled column
    .venv/bin/python benchmarks/force_pass_threads.py 6000      # still falling

The state is the one ``Simulation.run`` passed to its last compiled chunk (captured by
wrapping ``engine.simulation.advance``), with the lists that chunk returned.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.case import load_case  # noqa: E402
from scc_dem.engine import forces as F  # noqa: E402
from scc_dem.engine import simulation as S  # noqa: E402
from scc_dem.runner import run_case  # noqa: E402


def settle_state(steps: int) -> tuple:
    captured = {}
    advance = S.advance

    def capture(*args):
        out = advance(*args)
        captured["args"], captured["out"] = args, out
        return out

    S.advance = capture
    try:
        case = load_case(str(ROOT / "cases/bench_settle.toml"),
                         [f"test.steps={steps}", f"output.directory={tempfile.mkdtemp()}",
                          "output.name=force_pass", "simulation.threads=1"])
        run_case(case, quiet=True)
    finally:
        S.advance = advance
    return captured["args"], captured["out"]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    steps = int(argv[0]) if argv else 16000
    a, out = settle_state(steps)
    (_, law_tag, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, _inertia, force, torque,
     *_lists, _pab, _hs, _reach, _cell, w_type, w_geom, w_offset, w_vel, w_active, _ws, _wi, _wob,
     hw_t, hw_r, hw_b, mof, status, _fb, _tb, w_force, _wimp) = a
    _, _, nb_start, nb_j, hist_t, hist_r, hist_b, w_start, w_idx = out
    n = pos.shape[0]
    print(f"settle after {steps} steps: {n} elements, {len(nb_j)} listed pairs, "
          f"{int((hist_b != 0).sum())} touching")

    def best(chunks: int, reps: int = 200) -> float:
        if chunks == 1:
            fb, tb = np.zeros((1, 0, 3)), np.zeros((1, 0, 3))
        else:
            fb, tb = np.zeros((chunks, n, 3)), np.zeros((chunks, n, 3))
        numba.set_num_threads(chunks)
        ht, hr, hb = hist_t.copy(), hist_r.copy(), hist_b.copy()

        def once():
            F.law_forces(law_tag, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force,
                         torque, nb_start, nb_j, ht, hr, hb, w_type, w_geom, w_offset, w_vel,
                         w_active, w_start, w_idx, hw_t, hw_r, hw_b, mof, status, fb, tb, w_force)
        once()
        t = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(reps):
                once()
            t = min(t, (time.perf_counter() - t0) / reps)
        return t

    for chunks in (1, 2, 1, 2):
        print(f"{chunks} chunk(s) on {chunks} thread(s): {best(chunks) * 1e6:7.0f} µs per force pass")
    bounds = np.searchsorted(nb_start, np.linspace(0.0, float(nb_start[n]), 3)).astype(np.int64)
    for c in range(2):
        k0, k1 = nb_start[bounds[c]], nb_start[min(bounds[c + 1], n)]
        print(f"chunk {c}: rows {bounds[c]}–{bounds[c + 1]}, listed {k1 - k0}, "
              f"touching {int((hist_b[k0:k1] != 0).sum())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
