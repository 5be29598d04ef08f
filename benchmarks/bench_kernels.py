#!/usr/bin/env python3
"""The engine's kernels on a real state (issue 10): the neighbour build, the history
transfer and the pair pass of the default law, on a frame of a run file.

    .venv/bin/python benchmarks/bench_kernels.py runs/slump_N3_3d.h5                 # last frame
    .venv/bin/python benchmarks/bench_kernels.py runs/slump_N3_3d.h5 --frames 0,40,-1

A/B between two checkouts: run it from each (``cd OTHER && python benchmarks/bench_kernels.py
RUN.h5``) alternately, in one sitting; the script times the kernels of the checkout it lives
in and prints checksums (list, transfer, forces) that must agree between builds that claim
the same result.

Per frame: elements N, listed pairs M, the build of the half list (best of ``--repeat``),
the history transfer with ``--bridged`` of the pairs carrying a state (what a deposit has),
and the pair pass of ``two_phase_bingham`` at the default coefficients with every pair that
touches bridged (after three passes), per step and per listed pair. The contact parameters
(stiffness, masses from the run file, the paste layer) are the run's; the walls are left out.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.contact.params import LAW_BINGHAM, rupture_distance, two_phase_params  # noqa: E402
from scc_dem.engine import forces as F  # noqa: E402
from scc_dem.engine import neighbors as NB  # noqa: E402
from scc_dem.output.reader import read_run  # noqa: E402
from scc_dem.paste.coefficients import LAW_DEFAULTS  # noqa: E402


def best_of(fn, repeat: int, inner: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        best = min(best, (time.perf_counter() - t0) / inner)
    return best


def frame_state(run: dict, k: int):
    f = run["frame"](k)
    pos = np.ascontiguousarray(f["position"], float)
    rad = np.ascontiguousarray(f["radius"], float)
    vel = np.ascontiguousarray(f.get("velocity", np.zeros_like(pos)), float)
    return pos, rad, vel


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_file", type=Path)
    ap.add_argument("--frames", default="-1", help="frame indices (negative from the end)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--bridged", type=float, default=0.15,
                    help="share of the pairs with a state for the transfer")
    ap.add_argument("--threads", default="1",
                    help="thread counts for the pair pass, e.g. 1,2 (T > 1: T chunks on T threads)")
    a = ap.parse_args(argv)
    run = read_run(a.run_file)
    frames = len(run["frame_times"])
    layer0 = float(np.atleast_1d(run["paste_layer_thickness"])[0])
    mass_all = np.ascontiguousarray(run["constants"]["mass"], float)
    res = run["results"]
    cs = float(run["case_resolved"]["paste"]["characteristic_stress_pa"])
    d = LAW_DEFAULTS["two_phase_bingham"]
    print(f"{ROOT}: {a.run_file}, {frames} frames, dim {run['dimension']}")
    for k in [int(x) % frames for x in a.frames.split(",")]:
        pos, rad, vel = frame_state(run, k)
        n, dim = pos.shape
        layer = np.full(n, layer0)
        mass = mass_all[:n]
        reach = rupture_distance(2 * layer0, rad.max(), 1.0) + 0.2 * (rad.max() + layer0)
        cell = 2 * rad.max() + reach
        s, j = NB.build_neighbor_list(pos, rad, reach, cell)
        m = len(j)
        t_build = best_of(lambda: NB.build_neighbor_list(pos, rad, reach, cell), a.repeat, 10)
        rng = np.random.default_rng(1)
        hb = (rng.random(m) < a.bridged).astype(np.int8) * 2
        live = (hb > 0)[:, None]
        ht = rng.random((m, dim)) * live
        hr = rng.random((m, 3 if dim == 3 else 1)) * live
        s2, j2 = NB.build_neighbor_list(pos, rad, reach, cell)
        out = NB.transfer_history(s, j, ht, hr, hb, s2, j2)
        t_tr = best_of(lambda: NB.transfer_history(s, j, ht, hr, hb, s2, j2), a.repeat, 10)
        # the pair pass of the default law
        p = two_phase_params(k_a=float(res.get("grain_stiffness_n_m") or 2.0e4), cs=cs,
                             alpha0=d.alpha0, alpha1=d.alpha1, viscosity=d.viscosity_pa_s,
                             mu_roll=0.1, alpha_yield=d.yield_alpha)
        rdim = 3 if dim == 3 else 1
        omega = np.zeros((n, rdim))
        force, torque = np.zeros((n, dim)), np.zeros((n, rdim))
        pt, pr, pb = np.zeros((m, dim)), np.zeros((m, rdim)), np.zeros(m, np.int8)
        status = np.zeros(4, np.int64)
        e = np.zeros(0, np.int64)
        args = (LAW_BINGHAM, p, float(res.get("time_step_s") or 1e-5), 0.0, 0.0, -9.81,
                pos, vel, omega, rad, layer, mass, force, torque, s, j, pt, pr, pb,
                e, np.zeros((0, 6)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int8),
                np.zeros(1, np.int64), e, np.zeros((n, 0, dim)), np.zeros((n, 0, rdim)),
                np.zeros((n, 0), np.int8), 0.5, status, np.zeros((1, 0, dim)),
                np.zeros((1, 0, rdim)), np.zeros((0, 3)),
                F.balanced_chunks(s, j, pos, rad, layer, 1))
        for _ in range(3):
            F.compute_forces(*args)
        t_pair = best_of(lambda: F.compute_forces(*args), a.repeat, 50)
        by_threads = []
        for t in [int(x) for x in a.threads.split(",") if int(x) > 1]:
            numba.set_num_threads(min(t, numba.config.NUMBA_NUM_THREADS))
            targs = args[:-4] + (np.zeros((t, n, dim)), np.zeros((t, n, rdim)), args[-2],
                                 F.balanced_chunks(s, j, pos, rad, layer, t))
            for _ in range(3):
                F.compute_forces(*targs)
            by_threads.append((t, best_of(lambda: F.compute_forces(*targs), a.repeat, 50)))
            numba.set_num_threads(1)
        print(f"frame {k}: N={n} M={m} ({m / n:.2f} per element), bridged {np.mean(pb > 0):.1%}: "
              f"build {t_build * 1e6:.0f} µs, transfer {t_tr * 1e6:.0f} µs, pair pass "
              f"{t_pair * 1e6:.0f} µs ({t_pair / m * 1e9:.1f} ns per listed pair); checksums "
              f"{int(j2.sum())} {float(out[0].sum()):.9e} {float(np.abs(force).sum()):.9e}")
        for t, tp in by_threads:
            print(f"frame {k}: pair pass at {t} threads ({t} chunks) {tp * 1e6:.0f} µs, "
                  f"{t_pair / tp:.2f}× the serial pass")
    return 0


if __name__ == "__main__":
    sys.exit(main())
