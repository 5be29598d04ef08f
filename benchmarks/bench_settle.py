#!/usr/bin/env python3
"""Benchmark 'settle': sccdem beside LAMMPS, LIGGGHTS and Yade on the same scene, in one run.

The scene is ../shared/bench/peers/README.md (20 000 spheres, Hooke law, a box, 20 000 steps of
1e-5 s), as cases/bench_settle.toml. For sccdem the timed part is the stepping loop (set-up and
Numba compilation excluded: one short warm-up run per thread count compiles or loads the
cache first), as the peers' "Loop time". Peers run through ../shared/bench/peers/run_peers.sh
where installed (`apt-get install lammps liggghts yade`), at each of ``--ranks`` MPI ranks
(Yade: OpenMP threads). Runs are sequential, never two at once, and with ``--repeats`` the
codes take turns (interleaved), so a load that comes and goes hits all of them alike; the
machine is shared and noisy, so compare ratios measured in the same invocation.

Prints one line per run: code threads N steps wall_s particle_steps_per_s ratio_to_lammps
(LAMMPS at the same thread count) speedup (to the same code on one thread) mean_z_final
ke_final; then sccdem's kinetic energy at steps 2000–12000 beside the peers'.

``--sizes 10000,50000,200000,1000000`` adds the scaling table: the same scene with the
lattice widened to about that many spheres (50 layers; the box widens with it), ``--size-steps``
timed steps each (from the start: the column falls, so the pair count is low; the rate is an
upper bound of the settled one), sccdem only, at each of ``--threads``, with the engine's
array bytes per element and the resident-memory growth per element.

    .venv/bin/python benchmarks/bench_settle.py                   # sccdem 1, 2 threads + lammps, liggghts 1, 2 ranks
    .venv/bin/python benchmarks/bench_settle.py --codes lammps,liggghts,yade --repeats 2
    .venv/bin/python benchmarks/bench_settle.py --codes "" --sizes 10000,50000,200000,1000000
    .venv/bin/python benchmarks/bench_settle.py --markdown         # tables for docs/performance.md
"""
from __future__ import annotations

import argparse
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT.parent / "shared" / "bench" / "peers"
PEER_EXE = {"lammps": "lmp", "liggghts": "liggghts", "yade": "yade"}
CASE = ROOT / "cases" / "bench_settle.toml"
KE_STEPS = range(2000, 12001, 2000)


def _settle(overrides: list[str], out_dir: Path) -> dict:
    sys.path.insert(0, str(ROOT))
    from scc_dem.case import load_case
    from scc_dem.scenes import scene
    case = load_case(CASE, [f"output.directory={out_dir}"] + overrides)
    return scene("settle").run(case)


def run_sccdem(steps: int, threads: int, out_dir: Path, warm: set) -> dict:
    t = [f"simulation.threads={threads}"]
    if threads not in warm:     # compiles (or loads the cache) so that the timed run measures stepping only
        _settle(t + ["test.steps=20", "output.name=warmup"], out_dir)
        warm.add(threads)
    r = _settle(t + [f"test.steps={steps}"], out_dir)
    return {"code": "sccdem", "threads": threads, "n": r["elements"], "steps": r["steps"],
            "wall_s": r["wall_time_s"], "pss": r["particle_steps_per_s"],
            "mean_z": r["mean_height_m"], "ke": r["kinetic_energy_j"],
            "ke_history": {int(k): v for k, v in r["kinetic_energy_history_j"].items()}}


def run_peer(code: str, steps: int, ranks: int) -> dict | None:
    if shutil.which(PEER_EXE[code]) is None or not (PEERS / "run_peers.sh").exists():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, STEPS=str(steps), REPEATS="1", THREADS=str(ranks), CODES=code,
                   OUTDIR=tmp)
        proc = subprocess.run(["bash", str(PEERS / "run_peers.sh")], env=env, capture_output=True,
                              text=True)
        log_ke = {}
        for log in Path(tmp).glob(f"{code}_t{ranks}_r1.log"):
            text = log.read_text()
            # LAMMPS/LIGGGHTS thermo: step atoms ke_trans ke_rot mean_z
            for m in re.finditer(r"^\s*(\d+)\s+20000\s+(\S+)\s+(\S+)\s+(\S+)\s*$", text, re.M):
                log_ke[int(m.group(1))] = float(m.group(2)) + float(m.group(3))
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) == 8 and parts[0] == code:
            return {"code": code, "threads": int(parts[1]), "n": int(parts[2]), "steps": int(parts[3]),
                    "wall_s": float(parts[4]), "pss": float(parts[5]), "mean_z": float(parts[6]),
                    "ke": float(parts[7]), "ke_history": log_ke}
    print(f"# {code} on {ranks}: run failed\n{proc.stdout}\n{proc.stderr}", file=sys.stderr)
    return None


def comparison(args) -> list[dict]:
    rows = []
    warm: set = set()
    codes = [c for c in args.codes.split(",") if c]
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for t in args.threads:
                rows.append(run_sccdem(args.steps, t, Path(tmp), warm))
                print(f"# sccdem {t} thread(s): {rows[-1]['pss']:.3e} particle-steps/s",
                      file=sys.stderr, flush=True)
            for code in codes:
                for t in args.ranks:
                    peer = run_peer(code, args.steps, t)
                    if peer is None:
                        print(f"# {code}: not installed (apt-get install {code}) or failed; "
                              f"skipped", file=sys.stderr)
                        break
                    rows.append(peer)
                    print(f"# {code} {t}: {peer['pss']:.3e} particle-steps/s", file=sys.stderr,
                          flush=True)
    return rows


def _mean(rows, code, threads):
    v = [r["pss"] for r in rows if r["code"] == code and r["threads"] == threads]
    return sum(v) / len(v) if v else None


def _print_row(cells: list[str], markdown: bool, header: bool = False) -> None:
    """One table row, as markdown or space-separated (a header: '#'-led, or with the rule)."""
    if markdown:
        print("| " + " | ".join(cells) + " |")
        if header:
            print("|" + "---|" * len(cells))
    else:
        print(("# " if header else "") + " ".join(cells))


def print_comparison(rows: list[dict], markdown: bool) -> None:
    cols = ["code", "threads", "N", "steps", "wall_s", "particle_steps_per_s", "ratio_to_lammps",
            "speedup", "mean_z_final", "ke_final"]
    _print_row(cols, markdown, header=True)
    for r in rows:
        ref = _mean(rows, "lammps", r["threads"])
        one = _mean(rows, r["code"], 1)
        vals = [r["code"], str(r["threads"]), str(r["n"]), str(r["steps"]), f"{r['wall_s']:.3f}",
                f"{r['pss']:.4e}", f"{r['pss'] / ref:.3f}" if ref else "n/a",
                f"{r['pss'] / one:.3f}" if one else "n/a", f"{r['mean_z']:.6e}", f"{r['ke']:.4e}"]
        _print_row(vals, markdown)
    print()
    print("# kinetic energy (J) at step: " + " ".join(str(s) for s in KE_STEPS))
    seen = set()
    for r in rows:
        key = (r["code"], r["threads"])
        if key in seen:
            continue
        seen.add(key)
        h = r["ke_history"]
        print(f"# {r['code']:8s} {r['threads']} " + " ".join(f"{h[s]:.3e}" if s in h else "-"
                                                          for s in KE_STEPS))
    mz = {(r["code"], r["threads"]): r["mean_z"] for r in rows}
    lam = mz.get(("lammps", 1))
    for t in sorted({r["threads"] for r in rows if r["code"] == "sccdem"}):
        if lam and ("sccdem", t) in mz:
            print(f"# mean height sccdem({t} thread(s))/lammps(1) - 1 = "
                  f"{mz[('sccdem', t)] / lam - 1:+.3%}")
    for t in sorted({r["threads"] for r in rows}):
        s, lmp, lig = _mean(rows, "sccdem", t), _mean(rows, "lammps", t), _mean(rows, "liggghts", t)
        parts = [f"{t} thread(s)/rank(s): sccdem"]
        if s and lmp:
            parts.append(f"{s / lmp:.2f}x LAMMPS")
        if s and lig:
            parts.append(f"{s / lig:.2f}x LIGGGHTS")
        if len(parts) > 1:
            print("# " + " ".join(parts))
    s1, s2 = _mean(rows, "sccdem", 1), _mean(rows, "sccdem", 2)
    if s1 and s2:
        print(f"# sccdem 2 threads / 1 thread = {s2 / s1:.2f}")


# ---------- scaling with N ----------
def _rss() -> int:
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * resource.getpagesize()
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _array_bytes(sim) -> int:
    import numpy as np
    return sum(v.nbytes for obj in (sim, sim.state) for v in vars(obj).values()
               if isinstance(v, np.ndarray))


def scaling_one(n_target: int, steps: int, threads: int, out_dir: Path) -> dict:
    """The settle scene widened to about ``n_target`` spheres, ``steps`` timed steps."""
    from scc_dem.engine import simulation as S
    side = max(2, round(math.sqrt(n_target / 50)))
    a = 1.7
    sims = []
    orig = S.Simulation.__init__

    def keep(self, *x, **k):
        orig(self, *x, **k)
        sims.append(self)
    over = [f"test.lattice_nx={side}", f"test.lattice_ny={side}", f"test.box_size_mm={side * a}",
            f"simulation.threads={threads}", "output.observable_interval_s=0.01"]
    rss0 = _rss()
    S.Simulation.__init__ = keep
    try:
        r = _settle(over + [f"test.steps={steps}"], out_dir)
    finally:
        S.Simulation.__init__ = orig
    sim = sims[-1]
    n = r["elements"]
    return {"n": n, "threads": threads, "steps": r["steps"], "wall_s": r["wall_time_s"],
            "pss": r["particle_steps_per_s"], "pairs": len(sim._nb_j) / n,
            "array_bytes": _array_bytes(sim) / n, "rss_bytes": (_rss() - rss0) / n}


def scaling(args) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for t in args.threads:     # warm the kernels of this thread count
            _settle([f"simulation.threads={t}", "test.steps=20", "output.name=warmup"], Path(tmp))
        for n in args.sizes:
            for t in args.threads:
                rows.append(scaling_one(n, args.size_steps, t, Path(tmp)))
                print(f"# scaling {rows[-1]['n']} elements, {t} thread(s): "
                      f"{rows[-1]['pss']:.3e}", file=sys.stderr, flush=True)
    return rows


def print_scaling(rows: list[dict], markdown: bool) -> None:
    cols = ["elements", "threads", "steps", "wall_s", "particle_steps_per_s", "listed_pairs_per_el",
            "array_bytes_per_el", "rss_growth_bytes_per_el"]
    _print_row(cols, markdown, header=True)
    for r in rows:
        vals = [str(r["n"]), str(r["threads"]), str(r["steps"]), f"{r['wall_s']:.2f}",
                f"{r['pss']:.3e}", f"{r['pairs']:.2f}", f"{r['array_bytes']:.0f}",
                f"{r['rss_bytes']:.0f}"]
        _print_row(vals, markdown)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--codes", default="lammps,liggghts",
                    help="peers to run where installed (add yade: ~6 min more)")
    ap.add_argument("--threads", default="1,2", help="sccdem's simulation.threads values")
    ap.add_argument("--ranks", default="1,2", help="the peers' MPI ranks (Yade: threads)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--sizes", default="", help="scaling: element counts, e.g. 10000,50000,200000,1000000")
    ap.add_argument("--size-steps", type=int, default=500)
    ap.add_argument("--no-compare", action="store_true", help="only the scaling table")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--json", metavar="FILE", help="also write the rows (comparison, scaling) "
                    "as JSON, for benchmarks/performance_report.py's targets")
    args = ap.parse_args(argv)
    args.threads = [int(t) for t in args.threads.split(",") if t]
    args.ranks = [int(t) for t in args.ranks.split(",") if t]
    args.sizes = [int(float(s)) for s in args.sizes.split(",") if s]
    out = {"comparison": [], "scaling": []}
    if not args.no_compare:
        out["comparison"] = comparison(args)
        print_comparison(out["comparison"], args.markdown)
    if args.sizes:
        print()
        out["scaling"] = scaling(args)
        print_scaling(out["scaling"], args.markdown)
    if args.json:
        import json
        for r in out["comparison"]:
            r["ke_history"] = {str(k): v for k, v in r["ke_history"].items()}
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
