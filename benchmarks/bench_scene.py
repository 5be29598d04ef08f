#!/usr/bin/env python3
"""Benchmark 'scene': the two-phase slump (the runs users wait for) beside the settle scene,
in one run, so the ratio of their rates is measured under the same load.

Runs cases/slump_N3.toml (2D, at real grain size: coarse_grain = 1) and cases/slump_N3_3d.toml (3D, coarse grain 6)
shortened (``--fill``, ``--lift``, ``--flow`` seconds: the pour, the lift and the flow all
happen, briefly; no strike-off, whose settling runs until the fill is at rest), then the settle scene (``--settle-steps``), each at every ``--threads``.
One untimed warm-up per thread count loads the kernels. Prints per run: elements, steps,
the stepping loop's particle-steps/s, wall seconds per simulated second, and the ratio of
the rate to the settle rate at the same thread count (issue 10's target: ≥ 0.8).

Then an estimate of the paper's 3D slump at real grain size (``--real-elements``, 1.4 M)
from the measured 3D rate: steps = ``--real-time`` s simulated / the time step of the 2D
real-size run (the same grains and law), wall = elements × steps / rate; per thread count.

    .venv/bin/python benchmarks/bench_scene.py
    .venv/bin/python benchmarks/bench_scene.py --threads 1 --fill 0.05 --lift 0.1 --flow 0.05 --markdown
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# (case, overrides): the 2D case runs at s = 4 since 2026-12-18; the benchmark keeps real size,
# whose time step the real-grain 3D estimate below uses
SCENES = {"slump 2D (N3, real size)": ("slump_N3.toml", ["simulation.coarse_grain=1"]),
          "slump 3D (N3, coarse grain 6)": ("slump_N3_3d.toml", [])}


def run_case(name: str, overrides: list[str], out: Path) -> dict:
    from scc_dem.case import load_case
    from scc_dem.scenes import scene
    case = load_case(ROOT / "cases" / name, [f"output.directory={out}", "output.frame_interval_s=0",
                                             "output.plots=false"] + overrides)
    return scene(case.test.kind).run(case)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--fill", type=float, default=0.1, help="test.fill_settle_time_s, s")
    ap.add_argument("--lift", type=float, default=0.1, help="test.lift_time_s, s")
    ap.add_argument("--flow", type=float, default=0.05, help="test.max_time_s, s")
    ap.add_argument("--settle-steps", type=int, default=20000)
    ap.add_argument("--dims", default="2,3")
    ap.add_argument("--real-elements", type=float, default=1.4e6)
    ap.add_argument("--real-time", type=float, default=4.0,
                    help="simulated s of the paper's 3D run: fill 1 + lift 2 + flow ~1")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON (scene, threads, "
                    "elements, steps, wall_s, particle_steps_per_s, ratio_to_settle)")
    args = ap.parse_args(argv)
    threads = [int(t) for t in args.threads.split(",") if t]
    dims = {int(d) for d in args.dims.split(",") if d}
    short = ["test.strike_off=false", f"test.fill_settle_time_s={args.fill}", f"test.lift_time_s={args.lift}",
             f"test.max_time_s={args.flow}"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for t in threads:
            th = [f"simulation.threads={t}"]
            run_case("bench_settle.toml", th + ["test.steps=20", "output.name=warm"], out)
            for label, (name, fixed) in SCENES.items():
                if (3 if "3D" in label else 2) not in dims:
                    continue
                r = run_case(name, th + fixed + short, out)
                rows.append({"scene": label, "threads": t, "r": r})
                print(f"# {label}, {t} thread(s): {r['particle_steps_per_s']:.3e}",
                      file=sys.stderr, flush=True)
            r = run_case("bench_settle.toml", th + [f"test.steps={args.settle_steps}"], out)
            rows.append({"scene": "settle (Hooke)", "threads": t, "r": r})
    settle = {row["threads"]: row["r"]["particle_steps_per_s"] for row in rows
              if row["scene"].startswith("settle")}
    cols = ["scene", "threads", "elements", "steps", "time_step_s", "wall_s",
            "particle_steps_per_s", "wall_s_per_simulated_s", "ratio_to_settle"]
    if args.markdown:
        print("| " + " | ".join(cols) + " |")
        print("|" + "---|" * len(cols))
    else:
        print("# " + " | ".join(cols))
    for row in rows:
        r = row["r"]
        pss = r["particle_steps_per_s"]
        vals = [row["scene"], str(row["threads"]), str(r["elements"]), str(r["steps"]),
                f"{r['time_step_s']:.3e}", f"{r['wall_time_s']:.1f}", f"{pss:.3e}",
                f"{r['wall_time_s'] / max(r['simulated_time_s'], 1e-12):.0f}",
                f"{pss / settle[row['threads']]:.2f}"]
        print(("| " + " | ".join(vals) + " |") if args.markdown else " | ".join(vals))
    if args.json:
        import json
        Path(args.json).write_text(json.dumps([
            {"scene": row["scene"], "threads": row["threads"], "elements": row["r"]["elements"],
             "steps": row["r"]["steps"], "wall_s": row["r"]["wall_time_s"],
             "simulated_s": row["r"]["simulated_time_s"],
             "particle_steps_per_s": row["r"]["particle_steps_per_s"],
             "ratio_to_settle": row["r"]["particle_steps_per_s"] / settle[row["threads"]]}
            for row in rows], indent=1))
    dt2 = [row["r"]["time_step_s"] for row in rows if "2D" in row["scene"]]
    for row in rows:
        if "3D" not in row["scene"] or not dt2:
            continue
        steps = args.real_time / dt2[0]
        wall = args.real_elements * steps / row["r"]["particle_steps_per_s"]
        print()
        print(f"Estimate, {row['threads']} thread(s): the paper's 3D slump at real grain size, "
              f"{args.real_elements:.3g} elements × {steps:.3g} steps ({args.real_time:g} s at "
              f"dt = {dt2[0]:.3e} s, the 2D real-size step) at the measured 3D rate "
              f"{row['r']['particle_steps_per_s']:.3e}: {wall / 3600:.0f} h "
              f"({wall / 86400:.1f} days; {wall * row['threads'] / 3600:.0f} core-hours)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
