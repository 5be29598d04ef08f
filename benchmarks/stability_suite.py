"""Stability suite, slow half (issue 9 item 3): the small slump case through ``run_case`` —
the function ``sccdem run`` calls — at extreme settings, each ending in a sound result or in
the engine's stability error (``StabilityError``, exit code 3), never in silent garbage.
The fast half, on tiny scenes built on the engine, is ``tests/test_stability.py``.

    .venv/bin/python benchmarks/stability_suite.py                 # every case, 2D
    .venv/bin/python benchmarks/stability_suite.py --dim 3 --only stiff_x100,cs_1000
    .venv/bin/python benchmarks/stability_suite.py --seeds 3 --max-time 1.5

For each case it prints how the run ended (the result, or the error's first line), the
elements, the time step and its fraction of the critical one, steps, wall time, spread D,
slump H_s, stray elements, whether it ran off the plate, and a verdict:

- ``sound``: finite D and 0 ≤ H_s ≤ H0, not off the plate, the fill at rest when the cone
  was lifted (mean speed below 50 mm/s; stray elements are counted, not judged), and — for the cases
  that should not change the physics (stiffer grains, a smaller time step) — D within
  3 seed standard deviations of the baseline's (the seed scatter is measured on the
  baseline with ``--seeds`` seeds);
- ``stopped``: a StabilityError, with its message — the expected outcome only for
  ``forced_dt``;
- ``GARBAGE``: anything else (non-finite or absurd numbers without an error). The script
  exits with 1 if any case is GARBAGE or an expected stop did not happen.
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.case import load_case  # noqa: E402
from scc_dem.errors import SccDemError, StabilityError  # noqa: E402
from scc_dem.runner import run_case  # noqa: E402

CASE = ROOT / "cases" / "slump_small.toml"
# name → (overrides, expect): expect "same" = D within the seed scatter of the baseline,
# "sound" = a sound result (the physics changes), "stop" = the stability error
CASES = {
    "baseline": ([], "same"),
    "stiff_x10": (["simulation.overlap_target_fraction=0.001"], "same"),
    "stiff_x100": (["simulation.overlap_target_fraction=0.0001"], "same"),
    "stiff_x1000": (["simulation.overlap_target_fraction=0.00001"], "same"),
    "cs_0": (["paste.characteristic_stress_pa=0"], "sound"),
    "cs_1000": (["paste.characteristic_stress_pa=1000"], "sound"),
    # V_pv = (ρ_s/ρ_b − 1)·V_s = 0.5148·V_s: V_s = 0.66 leaves V_pex = 0.0002, δ_pex → 0
    "thin_paste": (["mix.aggregate_volume_fraction=0.66", "mix.paste_volume_fraction=0.34"],
                   "sound"),
    "wide_grading": (["mix.aggregate_min_diameter_mm=0.4", "mix.aggregate_max_diameter_mm=4.0"],
                     "sound"),                                    # R_max/R_min = 10
    "wide_settled": (["mix.aggregate_min_diameter_mm=0.4", "mix.aggregate_max_diameter_mm=4.0",
                      "test.fill_settle_time_s=1.2"], "sound"),    # the same, fill at rest
    "viscous_100": (["paste.plastic_viscosity_pa_s=100"], "sound"),
    "small_dt": (["simulation.time_step_safety=0.02"], "same"),
    "forced_dt": (["simulation.time_step_s=2e-3", "simulation.force_time_step=true"], "stop"),
}


#: a fill moving faster than this when the cone is lifted was not at rest (mm/s)
LIFT_SPEED_LIMIT_MM_S = 50.0


def run_one(overrides, directory, name):
    over = list(overrides) + [f"output.directory={directory}", f"output.name={name}",
                              "output.frame_interval_s=0"]
    t0 = time.perf_counter()
    try:
        case = load_case(CASE, over)
    except SccDemError as err:
        return {"error": f"refused: {str(err).splitlines()[0]}", "kind": "refused",
                "wall": time.perf_counter() - t0}
    try:
        res = run_case(case, quiet=True)
    except StabilityError as err:
        return {"error": str(err).splitlines()[0], "kind": "stopped", "wall": time.perf_counter() - t0}
    except SccDemError as err:
        return {"error": str(err).splitlines()[0], "kind": "refused", "wall": time.perf_counter() - t0}
    res["kind"] = "ran"
    res["wall"] = time.perf_counter() - t0
    return res


def finite(*xs):
    return all(isinstance(x, (int, float)) and math.isfinite(x) for x in xs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dim", type=int, default=2, choices=(2, 3))
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--seeds", type=int, default=3, help="seeds of the baseline (scatter)")
    ap.add_argument("--max-time", type=float, default=None, help="test.max_time_s for all")
    args = ap.parse_args(argv)
    common = [f"simulation.dimension={args.dim}"]
    if args.dim == 3:
        common.append("simulation.coarse_grain=8")
    if args.max_time is not None:
        common.append(f"test.max_time_s={args.max_time}")
    names = [n for n in CASES if not args.only or n in args.only.split(",")]
    out = Path(tempfile.mkdtemp(prefix="sccdem_stability_"))
    print(f"stability suite: {CASE.name}, {args.dim}D, run files in {out}", flush=True)

    spreads = []
    for seed in range(1, args.seeds + 1):
        r = run_one(common + [f"simulation.seed={seed}"], out, f"base_s{seed}")
        if r["kind"] == "ran":
            spreads.append(r["spread_diameter_mm"])
    d_base = statistics.mean(spreads) if spreads else float("nan")
    d_std = statistics.stdev(spreads) if len(spreads) > 1 else float("nan")
    print(f"baseline D over {len(spreads)} seeds: {d_base:.1f} ± {d_std:.1f} mm", flush=True)

    head = (f"{'case':<14} {'ended':<12} {'N':>5} {'dt (s)':>9} {'dt/crit':>7} {'steps':>8} "
            f"{'wall s':>7} {'D mm':>7} {'Hs mm':>7} {'stray':>5} {'off':>4}  verdict")
    print(head)
    print("-" * len(head))
    bad = 0
    for name in names:
        overrides, expect = CASES[name]
        r = run_one(common + overrides, out, name)
        if r["kind"] != "ran":
            verdict = "stopped" if r["kind"] == "stopped" else "refused"
            ok = (expect == "stop" and r["kind"] == "stopped")
            print(f"{name:<14} {r['kind']:<12} {'':>5} {'':>9} {'':>7} {'':>8} {r['wall']:7.1f} "
                  f"{'':>7} {'':>7} {'':>5} {'':>4}  {verdict}{'' if ok else ' (unexpected)'}: "
                  f"{r['error']}")
            bad += 0 if ok or r["kind"] == "stopped" else 1
            continue
        d, hs = r.get("spread_diameter_mm"), r.get("slump_mm")
        sound = (finite(d, hs) and not r.get("ran_off_plate") and 0 <= hs <= 150 and d > 0)
        moving = r.get("mean_speed_at_lift_mm_s") or 0.0
        if not sound:
            verdict, bad = "GARBAGE", bad + 1
        elif moving > LIFT_SPEED_LIMIT_MM_S:
            verdict, bad = (f"GARBAGE: the cone was lifted while the fill still moved at "
                            f"{moving:.0f} mm/s (hopper {r.get('hopper_height_mm', 0):.0f} mm)",
                            bad + 1)
        elif expect == "stop":
            verdict, bad = "sound, but the stability error was expected", bad + 1
        elif expect == "same" and finite(d_std) and abs(d - d_base) > 3 * d_std:
            verdict = f"sound; D off the baseline by {abs(d - d_base) / d_std:.1f} σ"
        else:
            verdict = "sound" + (f" (D {(d - d_base) / d_std:+.1f} σ)" if expect == "same"
                                 and finite(d_std) and d_std > 0 else "")
        frac = r["time_step_s"] / r["critical_time_step_s"]
        print(f"{name:<14} {r['ended_by']:<12} {r['elements']:>5} {r['time_step_s']:9.2e} "
              f"{frac:7.3f} {r['steps']:>8} {r['wall']:7.1f} {d:7.1f} {hs:7.1f} "
              f"{r.get('stray_elements', 0):>5} {str(bool(r.get('ran_off_plate'))):>4}  {verdict}",
              flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
