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
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scc_dem.measure.history import DepositRestMonitor  # noqa: E402
from scc_dem.output.reader import read_run  # noqa: E402


def deposit_series(path: Path):
    """(time, front diameter, height, spread D) arrays, m, the lift's start and end (s, None
    without a recorded lift), why the run ended and its [test] section, from a run file
    (``output.reader.read_run``: complete, interrupted or still being written)."""
    run = read_run(path)
    obs, res, test = run["observables"], run["results"], run["case_resolved"]["test"]
    t = obs["front_diameter"]["time"]
    series = (t, obs["front_diameter"]["value"], obs["deposit_height"]["value"],
              obs["spread_diameter"]["value"])
    start = res.get("lift_started_at_s")
    end = None if start is None else float(start) + test["lift_time_s"]
    return series, end, res.get("ended_by", "(incomplete run)"), test


def replay(series, lift_end: float, speed_mm_s: float, hold_s: float):
    """(ceased_at, index of the sample that fired) or None."""
    t, front, height, spread = series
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
        series, lift_end, ended_by, test = deposit_series(path)
        if lift_end is None:
            print(f"{path}: no lift recorded (an incomplete run?)")
            continue
        t, front, height, spread = series
        print(f"{path.name}: ended_by {ended_by} at t = {t[-1]:.2f} s "
              f"({t[-1] - lift_end:.2f} s after the cone's removal); D {spread[-1] * 1e3:.0f} mm, "
              f"front {front[-1] * 1e3:.0f} mm, height {height[-1] * 1e3:.1f} mm")
        watches = [tuple(float(x) for x in w.split(",")) for w in a.watch] or [
            (test["flow_ceased_speed_mm_s"], test["flow_ceased_hold_s"])]
        for speed, hold in watches:
            hit = replay(series, lift_end, speed, hold)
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
