#!/usr/bin/env python3
"""When would the slump's rest watch have ended a recorded run, and with what spread?

    .venv/bin/python benchmarks/rest_watch_replay.py runs/slump_N1_3d.h5 [more.h5 …] \\
        [--watch 2.0,0.2 --watch 0.5,0.5]     # speed mm/s, hold s (default: the run's own)

Reads the run file's observables (the spread D, the front diameter and the height at the
axis, every ``output.observable_interval_s``) and feeds them to the same
``measure.DepositRestMonitor`` the scene uses (docs/scenes.md: after the lift, each of the
front's radius, D/2 and the height moving less than speed × hold over the hold), for each
``--watch`` setting; prints, per setting, when the deposit came to rest and D, the front
and the height then, beside the run's end. Then the spread over the run's last seconds
(``--tail``), so a run that ended while still creeping reads as such. Only the deposit's
watch is replayed; the mean-speed watch (``flow_ceased_speed_mm_s`` on √(2·KE/M)) needs
the total mass and is not.

Why: the watch's two settings decide where a viscous deposit's spread is read; this tells,
from one run that went on long enough, what another setting would have read — without
rerunning it (docs/validation.md §2e used it on the t500 probes).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.measure.history import DepositRestMonitor  # noqa: E402


def read_run(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        o = f["observables"]
        out = {name: (o[f"{name}/time"][()], o[f"{name}/value"][()])
               for name in ("spread_diameter", "front_diameter", "deposit_height")}
        case = json.loads(f["parameters/case_resolved"].attrs["json"])
        res = f["results"].attrs if "results" in f else {}
        out["lift_started_at_s"] = float(res["lift_started_at_s"]) if "lift_started_at_s" in res else None
        out["ended_by"] = str(res["ended_by"]) if "ended_by" in res else "(incomplete run)"
    out["test"] = case["test"]
    return out


def replay(run: dict, speed_mm_s: float, hold_s: float):
    """(ceased_at, index of the sample that fired) or None."""
    t, front = run["front_diameter"]
    _, height = run["deposit_height"]
    _, spread = run["spread_diameter"]
    lift_end = run["lift_started_at_s"] + run["test"]["lift_time_s"]
    watch = DepositRestMonitor(speed_mm_s * 1e-3, hold_s, after=lift_end)
    for k in range(len(t)):
        if watch.update(t[k], front[k], height[k], spread[k]):
            return watch.ceased_at, k
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--watch", action="append", default=[],
                    help="SPEED_MM_S,HOLD_S (repeatable; default: the run's own setting)")
    ap.add_argument("--tail", type=float, default=3.0, help="seconds of the run's end to tabulate")
    a = ap.parse_args(argv)
    for path in a.runs:
        run = read_run(path)
        if run["lift_started_at_s"] is None:
            print(f"{path}: no lift recorded (an incomplete run?)")
            continue
        t, spread = run["spread_diameter"]
        _, front = run["front_diameter"]
        _, height = run["deposit_height"]
        lift_end = run["lift_started_at_s"] + run["test"]["lift_time_s"]
        print(f"{path.name}: ended_by {run['ended_by']} at t = {t[-1]:.2f} s "
              f"({t[-1] - lift_end:.2f} s after the cone's removal); D {spread[-1] * 1e3:.0f} mm, "
              f"front {front[-1] * 1e3:.0f} mm, height {height[-1] * 1e3:.1f} mm")
        watches = [tuple(float(x) for x in w.split(",")) for w in a.watch] or [
            (run["test"]["flow_ceased_speed_mm_s"], run["test"]["flow_ceased_hold_s"])]
        for speed, hold in watches:
            hit = replay(run, speed, hold)
            if hit is None:
                print(f"  watch {speed:g} mm/s over {hold:g} s: not at rest by the run's end")
            else:
                ceased, k = hit
                print(f"  watch {speed:g} mm/s over {hold:g} s: at rest from {ceased:.2f} s "
                      f"({ceased - lift_end:.2f} s after the removal; stop at {t[k]:.2f} s): "
                      f"D {spread[k] * 1e3:.0f} mm, front {front[k] * 1e3:.0f} mm, "
                      f"height {height[k] * 1e3:.1f} mm")
        marks = np.arange(max(t[0], t[-1] - a.tail), t[-1] + 1e-9, 0.5)
        idx = sorted({int(min(np.searchsorted(t, m), len(t) - 1)) for m in marks} | {len(t) - 1})
        print("  t (s) / D / front (mm): " + "  ".join(
            f"{t[i]:.1f}: {spread[i] * 1e3:.0f}/{front[i] * 1e3:.0f}" for i in idx))
    return 0


if __name__ == "__main__":
    sys.exit(main())
