#!/usr/bin/env python3
"""Regenerate docs/performance.md: runs the profile, the settle comparison with its scaling
table and the scene benchmark, one after the other, and writes their markdown tables with
the commands that produced them.

    .venv/bin/python benchmarks/performance_report.py              # everything, ~15–20 min idle
    .venv/bin/python benchmarks/performance_report.py --quick      # short runs: checks the script
    .venv/bin/python benchmarks/performance_report.py --codes lammps,liggghts,yade --out /tmp/p.md

Run it on an idle machine: every figure is a rate, and the load of another process changes
it (the ratios measured in one invocation are more robust than the absolute rates).
"""
from __future__ import annotations

import argparse
import datetime
import os
import json
import platform
import shutil
import subprocess
import tempfile
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable

PROFILES = [
    ("cases/bench_settle.toml", ["test.steps=20000"]),
    ("cases/slump_N3.toml", ["simulation.coarse_grain=1",     # real size, as profiled before
                             "test.strike_off=false", "test.fill_settle_time_s=0.1", "test.lift_time_s=0.1",
                             "test.max_time_s=0.05", "output.frame_interval_s=0.05"]),
    ("cases/slump_N3_3d.toml", ["test.strike_off=false", "test.fill_settle_time_s=0.05", "test.lift_time_s=0.05",
                                "test.max_time_s=0.05", "output.frame_interval_s=0.05"]),
    # the 2D V-funnel at its case's s = 4, without the brim-full fill (whose share of a whole
    # run docs/performance-log.md measures from the runs' own results): the pour, a short rest
    # and the first 0.3 s of discharge
    ("cases/vfunnel_N3.toml", ["test.strike_off=false", "test.rest_time_s=0.3", "test.max_time_s=0.6",
                               "output.frame_interval_s=0.1"]),
]
#: issue 10's targets: (label, measured quantity's key, the bound, "min" = at least, "max" = at most)
TARGETS = [
    ("settle, 1 thread: sccdem / LAMMPS (1 rank)", "s1_lammps1", 2.0, "min"),
    ("settle, 1 thread: sccdem / LIGGGHTS (1 rank)", "s1_liggghts1", 2.0, "min"),
    ("settle, 2 threads: sccdem / LAMMPS (2 ranks)", "s2_lammps2", 1.5, "min"),
    ("settle, 2 threads: sccdem 2 threads / sccdem 1 thread", "s2_s1", 1.8, "min"),
    ("two-phase slump 2D / settle, 1 thread", "slump2d_settle_1", 0.8, "min"),
    ("two-phase slump 3D / settle, 1 thread", "slump3d_settle_1", 0.8, "min"),
    ("settle mean height, sccdem 1 thread / LAMMPS − 1, absolute", "height_1", 0.02, "max"),
    ("settle mean height, sccdem 2 threads / LAMMPS − 1, absolute", "height_2", 0.02, "max"),
]


def _quick(setting: str) -> str:
    key = setting.split("=")[0]
    if key == "test.steps":
        return "test.steps=2000"
    if key == "test.max_time_s" and setting.endswith("=0.6"):     # the funnel: after its rest
        return "test.max_time_s=0.03"
    return f"{key}=0.01" if key.endswith(("_time_s", "interval_s")) else setting


def _mean(rows, value, **match):
    v = [r[value] for r in rows if all(r.get(k) == m for k, m in match.items())]
    return sum(v) / len(v) if v else None


def measured_targets(settle: dict, scene: list) -> dict:
    """The quantities TARGETS names, from bench_settle's and bench_scene's JSON rows (means
    over repeats; None where a code did not run)."""
    rows = settle.get("comparison", [])

    def rate(code, t):
        return _mean(rows, "pss", code=code, threads=t)

    def ratio(a, b):
        return a / b if a and b else None
    q = {"s1_lammps1": ratio(rate("sccdem", 1), rate("lammps", 1)),
         "s1_liggghts1": ratio(rate("sccdem", 1), rate("liggghts", 1)),
         "s2_lammps2": ratio(rate("sccdem", 2), rate("lammps", 2)),
         "s2_s1": ratio(rate("sccdem", 2), rate("sccdem", 1))}
    lam = _mean(rows, "mean_z", code="lammps", threads=1)
    for t in (1, 2):
        z = _mean(rows, "mean_z", code="sccdem", threads=t)
        q[f"height_{t}"] = abs(z / lam - 1.0) if z and lam else None
    for dim in ("2D", "3D"):
        v = [r["ratio_to_settle"] for r in scene if dim in r["scene"] and r["threads"] == 1]
        q[f"slump{dim.lower()}_settle_1"] = sum(v) / len(v) if v else None
    return q


def targets_table(q: dict) -> str:
    lines = ["| target | bound | measured | met |", "|---|---|---|---|"]
    for label, key, bound, kind in TARGETS:
        v = q.get(key)
        shown_bound = (f"≥ {bound:g}" if kind == "min" else f"≤ {bound:.0%}")
        if v is None:
            lines.append(f"| {label} | {shown_bound} | not measured | — |")
            continue
        met = v >= bound if kind == "min" else v <= bound
        val = f"{v:.2f}" if kind == "min" else f"{v:.2%}"
        lines.append(f"| {label} | {shown_bound} | {val} | {'yes' if met else 'no'} |")
    return "\n".join(lines) + "\n"


def run(cmd: list[str]) -> str:
    print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        return f"(failed with exit code {proc.returncode})\n\n```\n{proc.stderr[-3000:]}\n```\n"
    return proc.stdout


def shown(cmd: list[str]) -> str:
    return " ".join(["python" if c == PY else c for c in cmd])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"))
    ap.add_argument("--codes", default="lammps,liggghts")
    ap.add_argument("--sizes", default="10000,50000,200000,1000000")
    ap.add_argument("--quick", action="store_true", help="short runs (checks the script)")
    ap.add_argument("--repeats", type=int, default=1, help="bench_settle's interleaved rounds")
    ap.add_argument("--note", default="", help="a sentence on the conditions (what else ran, "
                    "what was stopped), printed under the header")
    args = ap.parse_args(argv)
    q = args.quick
    steps = "2000" if q else "20000"
    parts = []
    parts.append("# Performance\n")
    parts.append(
        "Generated by `benchmarks/performance_report.py` (do not edit by hand; rerun it). "
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{datetime.date.today().isoformat()}; load average at the start "
        f"{os.getloadavg()[0]:.2f}. Figures are rates of the stepping loop (set-up and "
        "compilation excluded) as particle-steps per second = elements × steps / wall s. "
        "The history of these figures — each change, what it measured, what was tried and not "
        "kept — is docs/performance-log.md.\n")
    if args.note:
        parts.append(args.note.strip() + "\n")
    parts.append("## Where the time goes\n")
    parts.append(
        "`benchmarks/profile_step.py`: every 4th chunk of steps runs through a Python copy of "
        "`integrate.advance` that times each phase (same kernels, same result); the rest "
        "run compiled. The slump runs are shortened (a brief pour, lift and flow).\n")
    for case, sets in PROFILES:
        if q:   # short: 2000 settle steps, 0.01 s of each slump phase and between frames
            sets = [_quick(s) for s in sets]
        cmd = [PY, "benchmarks/profile_step.py", case, "--markdown"] + \
            [x for s in sets for x in ("--set", s)]
        parts.append(f"`{shown(cmd)}`\n")
        parts.append(run(cmd))
    parts.append("\n## Settle: sccdem beside LAMMPS and LIGGGHTS\n")
    tmp = Path(tempfile.mkdtemp(prefix="perf_report_"))
    settle_json, scene_json = tmp / "settle.json", tmp / "scene.json"
    cmd = [PY, "benchmarks/bench_settle.py", "--markdown", "--codes", args.codes, "--steps", steps,
           "--sizes", "10000,50000" if q else args.sizes, "--size-steps", "100" if q else "500",
           "--repeats", str(args.repeats)]
    parts.append(f"`{shown(cmd)}`\n")
    parts.append(
        "ratio_to_lammps: to LAMMPS at the same number of threads (MPI ranks); speedup: to the "
        "same code on one thread. The scaling table runs the first `--size-steps` steps of the "
        "scene widened to that many spheres (the column still falling, few contacts: an upper "
        "bound of the settled rate); array bytes are the engine's arrays per element, RSS the "
        "resident-memory growth per element (allocator slack included).\n")
    parts.append(run(cmd + ["--json", str(settle_json)]))
    parts.append("\n## The two-phase slump beside the settle scene\n")
    cmd = [PY, "benchmarks/bench_scene.py", "--markdown"]
    if q:
        cmd += ["--fill", "0.01", "--lift", "0.01", "--flow", "0.01", "--settle-steps", "1000"]
    parts.append(f"`{shown(cmd)}`\n")
    parts.append(run(cmd + ["--json", str(scene_json)]))
    settle = json.loads(settle_json.read_text()) if settle_json.exists() else {}
    scene = json.loads(scene_json.read_text()) if scene_json.exists() else []
    shutil.rmtree(tmp, ignore_errors=True)
    # the verdict first: issue 10's targets from the tables below, measured in this run
    verdict = ["## Issue 10's targets, measured in this run\n",
               "From the tables below (means over `--repeats`; the slump's ratio is bench_scene's, "
               "its settle run in the same invocation).\n", targets_table(measured_targets(settle, scene))]
    parts[2:2] = verdict
    Path(args.out).write_text("\n".join(parts))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
