#!/usr/bin/env python3
"""The accuracy ladders of docs/accuracy.md (issue 9 item 2): ``sccdem study`` on the N3 slump
(3D and 2D) and the N3 V-funnel, each ladder's table, plot and the recommended setting
written into docs/accuracy.md between its ``ladders`` markers.

    .venv/bin/python benchmarks/accuracy_ladders.py                       # run what is missing, report
    .venv/bin/python benchmarks/accuracy_ladders.py --only slump_3d_cg --jobs 2
    .venv/bin/python benchmarks/accuracy_ladders.py --report-only         # no runs: report the complete ladders
    .venv/bin/python benchmarks/accuracy_ladders.py --list                # the ladders and how many runs are done

Every ladder runs through ``sccdem study … --reuse`` into ``runs/accuracy/<ladder>/``: the
runs already finished there are read, an interrupted one continues from its checkpoint, so a
ladder of many hours can be run over several sittings. A ladder with runs missing is listed
as such under ``--report-only`` and left out of the tables.

The recommendation (issue 9's goal): the cheapest setting whose spread is within 2 % of the
finest's (or of the Richardson extrapolate; or within the seed scatter) at no more than 1/10
of the finest's wall time. Where the finest is out of reach (``--extrapolate``), its wall
time is estimated from the ladder's own: wall ∝ h^−q fitted through the levels that ran.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DOC = ROOT / "docs" / "accuracy.md"
IMG = ROOT / "docs" / "img"
BEGIN, END = "<!-- ladders:begin -->", "<!-- ladders:end -->"
TOLERANCE = 0.02         # issue 9: within 2 % of the finest spread …
COST_SHARE = 0.1         # … at no more than 1/10 of its wall time

#: name → (case, --vary texts, --set texts, seeds, --extrapolate key or None, what it asks)
LADDERS = {
    "slump_3d_cg": ("cases/slump_N3_3d.toml", ["simulation.coarse_grain=12,9,6"], [], 3,
                    "simulation.coarse_grain",
                    "3D N3 slump, grain coarsening s (the case's default s = 6), extrapolated "
                    "to the real grain size s = 1 (≈ 1.4 M elements: out of reach)"),
    "slump_3d_dt": ("cases/slump_N3_3d.toml", ["simulation.time_step_safety=0.05,0.1,0.2,0.4"],
                    ["simulation.coarse_grain=12"], 3, None,
                    "3D N3 slump at s = 12, time-step safety factor f (default 0.1)"),
    "slump_3d_stiffness": ("cases/slump_N3_3d.toml",
                           ["simulation.overlap_target_fraction=0.003,0.01,0.03"],
                           ["simulation.coarse_grain=12"], 3, None,
                           "3D N3 slump at s = 12, grain stiffness through the target core "
                           "overlap (default 0.01: the stiffer, the smaller the step)"),
    # s = 1, the 2D case's real grains, is out of reach at the yield-stress defaults: an
    # s = 4 run takes 2.2–2.4 M steps (15–16 s simulated: fill, lift, flow until it ceased)
    # over ~1 090 discs, 10 min on one core; s = 1 is 16× the discs at a quarter of the
    # step, ≈ 64× that, 11 h (docs/accuracy.md) — so, as the V-funnel's, this ladder
    # coarsens upwards and extrapolates
    "slump_2d_cg": ("cases/slump_N3.toml", ["simulation.coarse_grain=8,6,4"], [], 3,
                    "simulation.coarse_grain",
                    "2D N3 slump, grain coarsening s (the case's default s = 4, from this "
                    "ladder; real grains, s = 1, are out of reach at the yield-stress "
                    "defaults), extrapolated to s = 1"),
    "vfunnel_2d_cg": ("cases/vfunnel_N3.toml", ["simulation.coarse_grain=8,6,4"], [], 3,
                      "simulation.coarse_grain",
                      "2D N3 V-funnel, grain coarsening s (the case's default s = 4), "
                      "extrapolated to s = 1"),
}


RUNS = [ROOT / "runs" / "accuracy"]     # --runs


def directory(name: str) -> Path:
    return RUNS[0] / name


def study_args(name: str) -> list[str]:
    case, vary, sets, seeds, extrapolate, _ = LADDERS[name]
    args = [case]
    for v in vary:
        args += ["--vary", v]
    for s in sets + [f"output.directory={directory(name)}", "output.plots=false"]:
        args += ["--set", s]
    args += ["--seeds", str(seeds)]
    if extrapolate:
        args += ["--extrapolate", extrapolate]
    return args


def plan(name: str):
    """The ladder's study plan (every run's case), its runs in ``directory(name)``."""
    from scc_dem.study.plan import plan_study
    case, vary, sets, seeds, extrapolate, _ = LADDERS[name]
    return plan_study(ROOT / case, vary, sets + [f"output.directory={directory(name)}"], seeds,
                      (), extrapolate)


def progress(name: str) -> tuple[int, int]:
    """(runs finished, runs in the ladder), from the run files in its directory."""
    variants = plan(name).sweep.variants
    done = sum((directory(name) / f"{v.name}.h5").exists() for v in variants)
    return done, len(variants)


def _case_key(resolved: dict) -> str:
    """A run's answer depends on every section of its resolved case but [output]."""
    from scc_dem.sweep.reuse import NOT_COMPARED, normalised_case
    return json.dumps({k: v for k, v in normalised_case(resolved).items() if k not in NOT_COMPARED},
                      sort_keys=True)


def share_runs(name: str, elsewhere: list[Path]) -> int:
    """Link into this ladder's directory the finished runs of the same case found in the
    other ladders' directories or in ``elsewhere`` (e.g. the validation runs): the 3D
    time-step ladder's f = 0.1 is the coarse-graining ladder's s = 12, the s = 6 seeds are
    the validation's N3 runs. ``sccdem study --reuse`` then checks each linked file's case
    again. Returns how many were linked."""
    from scc_dem.output import read_run
    here = directory(name)
    wanted = {_case_key(v.case.resolved()): v.name for v in plan(name).sweep.variants
              if not (here / f"{v.name}.h5").exists()}
    if not wanted:
        return 0
    found = 0
    dirs = [directory(n) for n in LADDERS if n != name] + list(elsewhere)
    for d in dirs:
        for h5 in sorted(d.glob("*.h5")) if d.is_dir() else []:
            if h5.name.endswith((".partial.h5", ".checkpoint.h5", ".resumed-from.h5")):
                continue
            try:
                key = _case_key(read_run(h5)["case_resolved"])
            except Exception:        # not a run file this code reads: not a candidate
                continue
            target = wanted.pop(key, None)
            if target is None:
                continue
            here.mkdir(parents=True, exist_ok=True)
            (here / f"{target}.h5").symlink_to(h5.resolve())
            js = h5.with_suffix(".json")
            if js.exists():
                (here / f"{target}.json").symlink_to(js.resolve())
            print(f"{name}: {target} is {h5} (the same case)", file=sys.stderr)
            found += 1
    return found


def run_study(name: str, jobs: int) -> dict | None:
    """``sccdem study … --reuse --json``: the report, or None when it failed."""
    cmd = [sys.executable, "-m", "scc_dem", "study", *study_args(name), "--reuse", "--json",
           "--jobs", str(jobs)]
    print(f"{name}: {' '.join(cmd[2:])}", file=sys.stderr, flush=True)
    # the study's progress lines (one per run: reused, ok, failed) go to our stderr as
    # they come; its JSON report is read from stdout
    res = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    if res.returncode not in (0, 1) or not res.stdout.strip():
        print(f"{name}: exit {res.returncode}", file=sys.stderr)
        return None
    return json.loads(res.stdout)


def _g(x, spec: str = ".4g") -> str:
    return "—" if x is None else format(x, spec)


def _err(row: dict, h: str, unit: str, kind: str) -> str:
    if row.get("finest") and kind == "finest":
        return "0 (finest)"
    e, rel = row.get(f"{h}_error"), row.get(f"{h}_rel_error")
    if e is None:
        return "—"
    mark = " ≤2σ" if row.get(f"{h}_within_scatter") else ""
    return f"{e:+.3g}{unit} ({100 * rel:+.1f} %){mark}"


def finest_wall(report: dict) -> tuple[float | None, str]:
    """The finest setting's wall time per run: measured, or (Richardson) estimated from the
    ladder's wall times as wall ∝ h^−q extrapolated to the target."""
    rows, key = report["rows"], next(iter(report["ladder"]))
    ref = report["reference"]
    if ref.get("kind") != "richardson":
        walls = [r["wall_time_s"] for r in rows if r.get("finest")]
        return (walls[0] if walls else None), "measured"
    pts = [(float(r[key]), r["wall_time_s"]) for r in rows if r.get("wall_time_s")]
    if len(pts) < 2:
        return None, "not estimated"
    xs = [math.log(h) for h, _ in pts]
    ys = [math.log(w) for _, w in pts]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    q = -sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    target = float(ref.get("target", 1.0) or 1.0)
    wall = math.exp(my - q * (math.log(target) - mx)) if target > 0 else None
    return wall, f"estimated: wall ∝ {key.rsplit('.', 1)[-1]}^−{q:.2f} through the ladder"


def recommend(report: dict, headline: str) -> str:
    wall_f, how = finest_wall(report)
    key = next(iter(report["ladder"]))
    ok = []
    richardson = report["reference"].get("kind") == "richardson"
    for r in report["rows"]:
        rel = r.get(f"{headline}_rel_error")
        if (r.get("finest") and not richardson) or rel is None or not r.get("wall_time_s"):
            continue
        close = abs(rel) <= TOLERANCE or bool(r.get(f"{headline}_within_scatter"))
        cheap = wall_f is not None and r["wall_time_s"] <= COST_SHARE * wall_f
        ok.append((r["wall_time_s"], r[key], close, cheap, rel))
    if wall_f is None:
        return "no recommendation: the finest setting's wall time is unknown"
    both = sorted(x for x in ok if x[2] and x[3])
    text = f"the finest's wall time per run {wall_f:.4g} s ({how}); "
    if both:
        w, v, _, _, rel = both[0]
        return text + (f"**{key} = {v:g}** is the cheapest setting within 2 % or the seed "
                       f"scatter at ≤ 1/10 of it: {100 * rel:+.1f} % at {w:.4g} s per run")
    close = sorted(x for x in ok if x[2])
    cheap = sorted((abs(x[4]), x) for x in ok if x[3])
    parts = [text + "no setting is both within 2 % and at ≤ 1/10 of it"]
    if close:
        w, v, _, _, rel = close[0]
        parts.append(f"the cheapest within 2 % or the seed scatter: {key} = {v:g} "
                     f"({100 * rel:+.1f} %, {w:.4g} s, {w / wall_f:.2g} of the finest's)")
    if cheap:
        _, (w, v, _, _, rel) = cheap[0]
        parts.append(f"the closest at ≤ 1/10 of it: {key} = {v:g} ({100 * rel:+.1f} %)")
    return "; ".join(parts)


def section(name: str, report: dict) -> list[str]:
    case, vary, sets, seeds, extrapolate, what = LADDERS[name]
    kind = report["kind"]
    heads = [h for h in report["headlines"]
             if any(r.get(h) is not None for r in report["rows"])]
    units = {"spread_diameter_mm": " mm", "slump_mm": " mm", "t500_s": " s", "flow_time_s": " s"}
    key = next(iter(report["ladder"]))
    cmd = "sccdem study " + " ".join(
        f'"{a}"' if " " in a else a for a in study_args(name)) + " --reuse"
    out = [f"### {name}: {what}", "", "```sh", cmd.replace(str(ROOT) + "/", ""), "```", ""]
    ref = report["reference"]
    out.append(f"Reference: {ref.get('note', ref.get('kind'))}.")
    for line in ref.get("lines", []) or []:
        out.append(f"- {line}")
    out.append("")
    cols = [key.rsplit(".", 1)[-1], "runs", "wall s / run", "particle-steps / run"]
    for h in heads:
        cols += [f"{h} (mean ± σ)", "error"]
    out.append("| " + " | ".join(cols) + " |")
    out.append("|" + "---|" * len(cols))
    for r in report["rows"]:
        cells = [_g(r[key], "g"), f"{r['ok']}/{r['seeds']}", _g(r["wall_time_s"], ".4g"),
                 _g(r["particle_steps"], ".3g")]
        for h in heads:
            cells += [f"{_g(r[h])} ± {_g(r.get(f'{h}_std'), '.2g')}",
                      _err(r, h, units.get(h, ""), ref.get("kind"))]
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    png = directory(name) / f"{Path(case).stem}_study.png"
    if png.exists():
        IMG.mkdir(exist_ok=True)
        shutil.copy(png, IMG / f"accuracy_{name}.png")
        out += [f"![|relative error| against wall time, {name}](img/accuracy_{name}.png)", ""]
    head = "flow_time_s" if kind == "vfunnel" else "spread_diameter_mm"
    out += [f"Recommended ({head}): {recommend(report, head)}.", ""]
    return out


def write_doc(blocks: list[str]) -> None:
    text = DOC.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{DOC}: no {BEGIN} … {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    DOC.write_text(head + BEGIN + "\n" + "\n".join(blocks).rstrip() + "\n" + END + tail)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default=",".join(LADDERS), help="comma-separated ladder names")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time (one process each)")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: report the complete ladders, list the others")
    ap.add_argument("--list", action="store_true", help="the ladders and their progress")
    ap.add_argument("--runs", type=Path, default=RUNS[0], metavar="DIR",
                    help="where the ladders' runs go, one folder each (default runs/accuracy)")
    ap.add_argument("--share", action="append", type=Path, default=[], metavar="DIR",
                    help="also take finished runs of the same case from DIR (repeatable)")
    ap.add_argument("--no-doc", action="store_true", help="print, do not write docs/accuracy.md")
    a = ap.parse_args(argv)
    RUNS[0] = a.runs.resolve()
    names = [n for n in a.only.split(",") if n]
    unknown = [n for n in names if n not in LADDERS]
    if unknown:
        ap.error(f"unknown ladder(s) {', '.join(unknown)} (expected: {', '.join(LADDERS)})")
    if a.list:
        for n in LADDERS:
            done, total = progress(n)
            print(f"{n:20s} {done:3d}/{total} runs  {LADDERS[n][5]}")
        return 0
    blocks, missing = [], []
    for n in names:
        share_runs(n, a.share)
        done, total = progress(n)
        if a.report_only and done < total:
            missing.append(f"- {n}: {done} of {total} runs done — {LADDERS[n][5]}")
            continue
        report = run_study(n, a.jobs)
        if report is None:
            missing.append(f"- {n}: the study failed (see stderr)")
            continue
        blocks += section(n, report)
    if missing:
        blocks += ["### Ladders not complete yet", "", *missing, "",
                   "(`benchmarks/accuracy_ladders.py --only NAME` runs what is missing; the "
                   "runs finished so far are kept in `runs/accuracy/NAME/` and reused.)", ""]
    print("\n".join(blocks))
    if not a.no_doc:
        write_doc(blocks)
    return 0


if __name__ == "__main__":
    sys.exit(main())
