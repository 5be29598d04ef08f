"""Validation against the paper's trends and the analytic spread (issue 8 items 2–5, 8).

Runs (or, with --reuse, reads the JSON results already in --out) the rheometer and the slump
for the pastes N1–N4 at the given settings, then prints and writes:
- the rheometer table: τ0 at each normal stress, μ_eff, cohesion, pressure exponent;
- the slump table: D, D/D0, H_s/H0, t500, ended_by, with the Roussel–Coussot diameter from
  the rheometer's τ0 at the deposit's mean normal stress (ρ·g·h_final/2) beside D;
- plots of D/D0 and H_s/H0 against Cs (the paper's Figures 9 and 10), and D against the
  Roussel–Coussot D.

    python benchmarks/validation.py --dim 3 --coarse-grain 6 --out runs/validation
    python benchmarks/validation.py --dim 2 --coarse-grain 2 --seeds 1,2,3 --out runs/val2d

Each run is one `sccdem run` subprocess, so the figures are exactly what a user gets.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

PASTES = {"N1": 37.0, "N2": 29.0, "N3": 22.0, "N4": 11.0}
CONE_VOLUME_M3 = math.pi * 0.3 / 3.0 * (0.1**2 + 0.1 * 0.05 + 0.05**2)   # 5.50 L


def roussel_coussot_diameter(tau0: float, rho: float, volume: float = CONE_VOLUME_M3,
                             g: float = 9.81) -> float:
    """D (m) of a yield-stress pancake of volume Ω: τ0 = 225 ρ g Ω² / (128 π² R⁵) (PHYSICS §7)."""
    r5 = 225.0 * rho * g * volume**2 / (128.0 * math.pi**2 * tau0)
    return 2.0 * r5 ** 0.2


def run(case: str, sets: list[str], out: Path, name: str, reuse: bool) -> dict:
    path = out / f"{name}.json"
    if reuse and path.exists():
        return json.loads(path.read_text())
    cmd = [sys.executable, "-m", "scc_dem", "run", case, "--json", "--quiet", "--overwrite",
           "--set", f"output.directory={out}", "--set", f"output.name={name}",
           "--set", "output.plots=false", *[a for s in sets for a in ("--set", s)]]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        print(f"{name}: exit {res.returncode}: {res.stderr.strip()[-400:]}", file=sys.stderr)
        return {"failed": res.stderr.strip()[-400:]}
    return json.loads(res.stdout)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=3)
    ap.add_argument("--coarse-grain", type=float, default=6.0)
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--pastes", default="N1,N2,N3,N4")
    ap.add_argument("--set", action="append", default=[], help="extra case overrides")
    ap.add_argument("--out", type=Path, default=Path("runs/validation"))
    ap.add_argument("--reuse", action="store_true", help="read results already in --out")
    ap.add_argument("--no-rheometer", action="store_true")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    base = [f"simulation.dimension={a.dim}", f"simulation.coarse_grain={a.coarse_grain:g}",
            *a.set]
    seeds = [int(s) for s in a.seeds.split(",")]
    share = next((float(x.split("=", 1)[1]) for x in a.set
                  if x.startswith("paste.pressure_share=")), 0.0)
    rows = []
    for p in a.pastes.split(","):
        cs = PASTES[p]
        rheo = None
        if not a.no_rheometer:
            rheo = run("cases/rheometer_N3.toml", base + [f"paste.characteristic_stress_pa={cs:g}",
                                                          "test.shear_rates_per_s=[1.0,3.0]"],
                       a.out, f"rheo_{p}_{a.dim}d", a.reuse)
        for seed in seeds:
            r = run(f"cases/slump_{p}_3d.toml" if a.dim == 3 else f"cases/slump_{p}.toml",
                    base + [f"simulation.seed={seed}"], a.out, f"slump_{p}_{a.dim}d_s{seed}", a.reuse)
            rows.append((p, cs, seed, r, rheo))
    lines = [f"| paste | Cs (Pa) | seed | D (mm) | D/D0 | H_s/H0 | t500 (s) | ended_by | "
             f"τ0 at σ_dep (Pa) | D_RC (mm) | D/D_RC − 1 |", "|" + "---|" * 11]
    for p, cs, seed, r, rheo in rows:
        if "failed" in r:
            lines.append(f"| {p} | {cs:g} | {seed} | failed: {r['failed'][:60]} |")
            continue
        d = r["spread_diameter_mm"]
        tau, d_rc = None, None
        if rheo and "failed" not in rheo and "cohesion_pa" in rheo:
            from scc_dem.scenes.rheometer.scene import yield_stress_at
            rho = rheo["mixture_density_kg_m3"]
            # the contacts' (effective) share of the deposit's mean normal stress: with the
            # paste's pressure on (paste.pressure_share β) they carry (1 − β) of it
            sigma = (1.0 - share) * rho * 9.81 * r["final_height_mm"] * 1e-3 / 2.0
            tau = yield_stress_at(rheo, sigma)
            if tau > 0:
                d_rc = roussel_coussot_diameter(tau, rho) * 1e3
        t500 = r.get("t500_s")
        lines.append(
            f"| {p} | {cs:g} | {seed} | {d:.0f} | {r['relative_spread']:.2f} | "
            f"{r['relative_slump']:.3f} | {t500 if t500 is None else f'{t500:.2f}'} | "
            f"{r['ended_by']} | {'—' if tau is None else f'{tau:.1f}'} | "
            f"{'—' if d_rc is None else f'{d_rc:.0f}'} | "
            f"{'—' if d_rc is None else f'{d / d_rc - 1:+.2f}'} |")
    rl = ["| paste | τ0 per σ (Pa at Pa) | μ_eff | c (Pa) | n | behaviour |", "|---|---|---|---|---|---|"]
    for p in a.pastes.split(","):
        rh = next((x[4] for x in rows if x[0] == p), None)
        if rh and "failed" not in rh:
            per = ", ".join(f"{b['yield_stress_pa']:.0f} at {b['normal_stress_pa']:.0f}"
                            for b in rh["bingham"])
            rl.append(f"| {p} | {per} | {rh.get('friction_coefficient', float('nan')):.3f} | "
                      f"{rh.get('cohesion_pa', float('nan')):.1f} | {rh.get('pressure_exponent')} | "
                      f"{rh.get('behaviour')} |")
    text = "\n".join(["Rheometer:", *rl, "", "Slump:", *lines])
    print(text)
    (a.out / "validation.md").write_text(text + "\n")
    _plots(rows, a.out, a.dim)
    return 0


def _plots(rows, out: Path, dim: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [(cs, r) for _, cs, _, r, _ in rows if "failed" not in r]
    if not ok:
        return
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    ax[0].plot([c for c, _ in ok], [r["relative_spread"] for _, r in ok], "o")
    ax[0].set_xlabel("Cs (Pa)"), ax[0].set_ylabel("D/D0"), ax[0].set_title(f"{dim}D: relative spread")
    ax[1].plot([c for c, _ in ok], [r["relative_slump"] for _, r in ok], "s")
    ax[1].set_xlabel("Cs (Pa)"), ax[1].set_ylabel("H_s/H0"), ax[1].set_title(f"{dim}D: relative slump")
    fig.tight_layout()
    fig.savefig(out / f"spread_slump_vs_cs_{dim}d.png", dpi=120)


if __name__ == "__main__":
    raise SystemExit(main())
