#!/usr/bin/env python3
"""Benchmark 'settle': sccdem beside LAMMPS, LIGGGHTS and Yade on the same scene, in one run.

The scene is ../shared/bench/peers/README.md (20 000 spheres, Hooke law, a box, 20 000 steps of
1e-5 s), as cases/bench_settle.toml. For sccdem the timed part is the stepping loop (set-up and
Numba compilation excluded: one short warm-up run compiles or loads the cache first), as the
peers' "Loop time". Peers run through ../shared/bench/peers/run_peers.sh where installed
(`apt-get install lammps liggghts yade`). Runs are sequential, never two at once; the machine is
shared and noisy, so compare ratios measured in the same invocation.

Prints one line per code: code threads N steps wall_s particle_steps_per_s ratio_to_lammps
mean_z_final ke_final, then sccdem's kinetic energy at steps 2000–10000 beside LAMMPS's.

    .venv/bin/python benchmarks/bench_settle.py                 # sccdem + every installed peer
    .venv/bin/python benchmarks/bench_settle.py --codes lammps --steps 20000 --repeats 2
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT.parent / "shared" / "bench" / "peers"
PEER_EXE = {"lammps": "lmp", "liggghts": "liggghts", "yade": "yade"}


def run_sccdem(steps: int, out_dir: Path) -> dict:
    sys.path.insert(0, str(ROOT))
    from scc_dem.case import load_case
    from scc_dem.scenes import scene
    settle = scene("settle")
    base = [f"output.directory={out_dir}"]
    # warm-up: compiles (or loads the cache) so that the timed run measures stepping only
    warm = load_case(ROOT / "cases" / "bench_settle.toml", base + ["test.steps=20", "output.name=warmup"])
    settle.run(warm)
    case = load_case(ROOT / "cases" / "bench_settle.toml", base + [f"test.steps={steps}"])
    return settle.run(case)


def run_peer(code: str, steps: int) -> dict | None:
    if shutil.which(PEER_EXE[code]) is None or not (PEERS / "run_peers.sh").exists():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, STEPS=str(steps), REPEATS="1", THREADS="1", CODES=code, OUTDIR=tmp)
        proc = subprocess.run(["bash", str(PEERS / "run_peers.sh")], env=env, capture_output=True, text=True)
        log_ke = {}
        for log in Path(tmp).glob(f"{code}_t1_r1.log"):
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
    print(f"# {code}: run failed\n{proc.stdout}\n{proc.stderr}", file=sys.stderr)
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--codes", default="lammps,liggghts,yade", help="peers to run where installed")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            r = run_sccdem(args.steps, Path(tmp))
            rows.append({"code": "sccdem", "threads": 1, "n": r["elements"], "steps": r["steps"],
                         "wall_s": r["wall_time_s"], "pss": r["particle_steps_per_s"],
                         "mean_z": r["mean_height_m"], "ke": r["kinetic_energy_j"],
                         "ke_history": {int(k): v for k, v in r["kinetic_energy_history_j"].items()}})
            for code in [c for c in args.codes.split(",") if c]:
                peer = run_peer(code, args.steps)
                if peer is None:
                    print(f"# {code}: not installed (apt-get install {code}) or failed; skipped", file=sys.stderr)
                else:
                    rows.append(peer)
    lammps = [r["pss"] for r in rows if r["code"] == "lammps"]
    ref = sum(lammps) / len(lammps) if lammps else None
    print("# code threads N steps wall_s particle_steps_per_s ratio_to_lammps mean_z_final ke_final")
    for r in rows:
        ratio = f"{r['pss'] / ref:.3f}" if ref else "n/a"
        print(f"{r['code']} {r['threads']} {r['n']} {r['steps']} {r['wall_s']:.3f} {r['pss']:.4e} "
              f"{ratio} {r['mean_z']:.6e} {r['ke']:.4e}")
    print("# kinetic energy (J) at step: " + " ".join(str(s) for s in range(2000, 12001, 2000)))
    for r in rows:
        h = r["ke_history"]
        print(f"# {r['code']:8s} " + " ".join(f"{h[s]:.3e}" if s in h else "-" for s in range(2000, 12001, 2000)))
    mz = {r["code"]: r["mean_z"] for r in rows}
    if "lammps" in mz:
        print(f"# mean height sccdem/lammps - 1 = {mz['sccdem'] / mz['lammps'] - 1:+.3%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
