"""The figures of docs/validation.md (issue 8 item 8), from the ledger of the runs behind them.

The ledger, ``benchmarks/data/validation_runs.csv``, holds one row per run at the defaults —
slump (D, D/D0, H_s/H0, t500), V-funnel (t_v light and mass) and the gravity-loaded
rheometer (τ at its rates, the plane's effective stress) — with the commit and command or
section it came from. Rows are added from the runs' own result files:

    python benchmarks/validation_figures.py --add runs/n2/slump_N2_3d_s3.json ...

(a row with the same test, dimension, coarse graining, paste and seed is replaced). Runs
whose result files were lost with a machine were transcribed from the tables of
docs/validation.md; their ``source`` says so and names the section. Then

    python benchmarks/validation_figures.py --out docs/img

draws, as mean ± standard deviation over the seeds of each paste:
- ``validation_figures_slump.png``: D/D0 and H_s/H0 against Cs, 2D and 3D (the paper's
  Figures 9 and 10);
- ``validation_figures_vfunnel.png``: t_v against Cs, 2D and 3D, the 3–25 s band shaded;
- ``validation_figures_analytic.png``: the simulated 3D D against the Roussel–Coussot D of
  the τ the gravity-loaded rheometer measures for the same paste (PHYSICS §7), ±10 % lines;
and prints the tables beside them (``--markdown``).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
LEDGER = HERE / "data" / "validation_runs.csv"
PASTES = {"N1": 37.0, "N2": 29.0, "N3": 22.0, "N4": 11.0}
CS_TO_PASTE = {v: k for k, v in PASTES.items()}
COLUMNS = ["test", "dim", "coarse_grain", "paste", "cs_pa", "seed", "threads", "D_mm",
           "d_max_mm", "d_perp_mm", "D_over_D0", "Hs_over_H0", "t500_s", "tv_s", "tv_mass_s",
           "tau_pa", "sigma_pa", "rate_per_s", "ended_by", "elements", "source"]
KEY = ("test", "dim", "coarse_grain", "paste", "seed", "rate_per_s")
CONE_VOLUME_M3 = math.pi * 0.3 / 3.0 * (0.1**2 + 0.1 * 0.05 + 0.05**2)   # 5.50 L
G = 9.81


def read_ledger(path: Path = LEDGER) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [dict(r) for r in csv.DictReader(f)]


def write_ledger(rows: list[dict], path: Path = LEDGER) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = sorted(rows, key=lambda r: (r["test"], int(r["dim"]), r["paste"], int(r["seed"] or 0),
                                       float(r.get("rate_per_s") or 0)))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c, "") for c in COLUMNS})


def _num(x):
    return "" if x is None else (f"{x:.6g}" if isinstance(x, float) else str(x))


def rows_of_result(res: dict, source: str) -> list[dict]:
    """Ledger rows of one run's result object (a slump, V-funnel or gravity-loaded
    rheometer run); [] for anything else."""
    cs = float(res["case_resolved"]["paste"]["characteristic_stress_pa"]) \
        if "case_resolved" in res else None
    kind = res.get("kind")
    base = {"dim": res.get("dimension"), "coarse_grain": _num(float(res.get("coarse_grain", 1.0))),
            "seed": res.get("seed"), "threads": res.get("threads", 1),
            "ended_by": res.get("ended_by"), "elements": res.get("elements"), "source": source}
    if cs is None:
        cs = res.get("_cs")
    base["cs_pa"] = _num(cs)
    base["paste"] = CS_TO_PASTE.get(cs, f"Cs{cs:g}" if cs is not None else "")
    if kind == "slump":
        return [dict(base, test="slump", D_mm=_num(res["spread_diameter_mm"]),
                     d_max_mm=_num(res.get("spread_diameter_max_mm")),
                     d_perp_mm=_num(res.get("spread_diameter_perpendicular_mm")),
                     D_over_D0=_num(res.get("relative_spread")),
                     Hs_over_H0=_num(res.get("relative_slump")), t500_s=_num(res.get("t500_s")))]
    if kind == "vfunnel":
        return [dict(base, test="vfunnel", tv_s=_num(res.get("flow_time_s")),
                     tv_mass_s=_num(res.get("flow_time_mass_s")))]
    if kind == "rheometer" and res.get("loading") == "gravity":
        return [dict(base, test="rheometer_gravity", tau_pa=_num(q["shear_stress_pa"]),
                     sigma_pa=_num(q["normal_stress_pa"]),
                     rate_per_s=_num(q["shear_rate_per_s"]))
                for q in res["flow_curve"] if not q.get("preshear")]
    return []


def add(paths: list[str], source: str | None) -> None:
    rows = read_ledger()
    for p in paths:
        res = json.loads(Path(p).read_text())
        if "case_resolved" not in res:
            # the printed result object lacks the resolved case: read Cs from the run file
            res["_cs"] = _cs_of_run(res)
        new = rows_of_result(res, source or f"{p} ({res.get('case')})")
        if not new:
            print(f"{p}: not a slump, V-funnel or gravity-loaded rheometer result; skipped",
                  file=sys.stderr)
        for n in new:
            rows = [r for r in rows if tuple(str(r.get(k, "")) for k in KEY)
                    != tuple(str(n.get(k, "")) for k in KEY)]
            rows.append(n)
    write_ledger(rows)


def _cs_of_run(res: dict):
    """Cs of a printed result: from its run file's resolved case (``read_run``)."""
    sys.path.insert(0, str(HERE.parent))
    from scc_dem.output import read_run
    resolved = read_run(res["output"])["case_resolved"]
    if isinstance(resolved, str):
        resolved = json.loads(resolved)
    return float(resolved["paste"]["characteristic_stress_pa"])


def roussel_coussot_diameter(tau0: float, rho: float, volume: float = CONE_VOLUME_M3) -> float:
    """D (m) of a yield-stress pancake of volume Ω: τ0 = 225 ρ g Ω² / (128 π² R⁵)."""
    return 2.0 * (225.0 * rho * G * volume**2 / (128.0 * math.pi**2 * tau0)) ** 0.2


def _stats(rows, col):
    v = [float(r[col]) for r in rows if r.get(col) not in ("", None)]
    if not v:
        return None, None, 0
    return statistics.mean(v), (statistics.stdev(v) if len(v) > 1 else 0.0), len(v)


def grouped(rows, test, dim):
    out = {}
    for p in PASTES:
        g = [r for r in rows if r["test"] == test and int(r["dim"]) == dim and r["paste"] == p]
        if g:
            out[p] = g
    return out


def _fmt(m, s, n, spec=".3g"):
    if m is None:
        return "—"
    return f"{m:{spec}} ± {s:.2g} ({n})" if n > 1 else f"{m:{spec}} (1)"


def tables(rows, rho: float) -> str:
    lines = []
    for dim in (3, 2):
        g = grouped(rows, "slump", dim)
        if not g:
            continue
        lines += [f"Slump, {dim}D (mean ± sd (runs)):", "",
                  "| paste | Cs (Pa) | s | D (mm) | D/D0 | H_s/H0 | t500 (s) |", "|---|---|---|---|---|---|---|"]
        for p, rr in g.items():
            s = ", ".join(sorted({r["coarse_grain"] for r in rr}))
            lines.append(f"| {p} | {PASTES[p]:g} | {s} | {_fmt(*_stats(rr, 'D_mm'), '.0f')} | "
                         f"{_fmt(*_stats(rr, 'D_over_D0'))} | {_fmt(*_stats(rr, 'Hs_over_H0'))} | "
                         f"{_fmt(*_stats(rr, 't500_s'))} |")
        lines.append("")
    for dim in (2, 3):
        g = grouped(rows, "vfunnel", dim)
        if not g:
            continue
        lines += [f"V-funnel, {dim}D:", "", "| paste | Cs (Pa) | s | t_v (s) | t_v by mass (s) |",
                  "|---|---|---|---|---|"]
        for p, rr in g.items():
            s = ", ".join(sorted({r["coarse_grain"] for r in rr}))
            lines.append(f"| {p} | {PASTES[p]:g} | {s} | {_fmt(*_stats(rr, 'tv_s'))} | "
                         f"{_fmt(*_stats(rr, 'tv_mass_s'))} |")
        lines.append("")
    an = analytic(rows, rho)
    if an:
        lines += ["Simulated 3D D against Roussel–Coussot's D of the gravity-loaded rheometer's τ "
                  f"(ρ = {rho:.0f} kg/m³, Ω = 5.50 L):", "",
                  "| paste | Cs (Pa) | γ̇ (1/s) | σ' (Pa) | τ (Pa) | D_RC (mm) | D simulated (mm) | D/D_RC − 1 |",
                  "|---|---|---|---|---|---|---|---|"]
        for a in an:
            lines.append(f"| {a['paste']} | {PASTES[a['paste']]:g} | {a['rate']:g} | {a['sigma']:.0f} | "
                         f"{a['tau']:.1f} | {a['d_rc']:.0f} | {a['d']:.0f} ± {a['d_sd']:.0f} | "
                         f"{a['d'] / a['d_rc'] - 1:+.1%} |")
        lines.append("")
    return "\n".join(lines)


def analytic(rows, rho: float) -> list[dict]:
    """Per paste and rheometer rate: D_RC from τ, beside the 3D slump's mean D."""
    out = []
    slump = grouped(rows, "slump", 3)
    for p, rr in grouped(rows, "rheometer_gravity", 3).items():
        if p not in slump:
            continue
        d, d_sd, _ = _stats(slump[p], "D_mm")
        for r in sorted(rr, key=lambda r: float(r["rate_per_s"])):
            tau = float(r["tau_pa"])
            if tau <= 0:
                continue
            out.append({"paste": p, "rate": float(r["rate_per_s"]), "tau": tau,
                        "sigma": float(r["sigma_pa"]), "d": d, "d_sd": d_sd,
                        "d_rc": roussel_coussot_diameter(tau, rho) * 1e3})
    return out


def plots(rows, out: Path, rho: float) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    made = []
    style = {3: ("o-", "3D, s = 6"), 2: ("s--", "2D, s = 4")}
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    for dim in (3, 2):
        g = grouped(rows, "slump", dim)
        if not g:
            continue
        cs = [PASTES[p] for p in g]
        for k, col in enumerate(("D_over_D0", "Hs_over_H0")):
            st = [_stats(rr, col) for rr in g.values()]
            ax[k].errorbar(cs, [m for m, _, _ in st], yerr=[s for _, s, _ in st],
                           fmt=style[dim][0], capsize=3, label=style[dim][1])
    ax[0].set_ylabel("D/D0"), ax[0].set_title("relative spread (paper Fig. 9)")
    ax[1].set_ylabel("H_s/H0"), ax[1].set_title("relative slump (paper Fig. 10)")
    for a in ax:
        a.set_xlabel("Cs (Pa)"), a.legend(fontsize=8)
    fig.tight_layout()
    made.append(out / "validation_figures_slump.png")
    fig.savefig(made[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    any_vf = False
    for dim in (3, 2):
        g = grouped(rows, "vfunnel", dim)
        if not g:
            continue
        any_vf = True
        st = [_stats(rr, "tv_s") for rr in g.values()]
        ax.errorbar([PASTES[p] for p in g], [m for m, _, _ in st], yerr=[s for _, s, _ in st],
                    fmt=style[dim][0][0], capsize=3,
                    label=f"{dim}D, s = {sorted({r['coarse_grain'] for rr in g.values() for r in rr})[0]}")
    if any_vf:
        ax.axhspan(3, 25, color="0.92", zorder=0, label="3–25 s (item 4)")
        ax.set_xlabel("Cs (Pa)"), ax.set_ylabel("t_v (s)"), ax.set_ylim(0, 30)
        ax.set_title("V-funnel time (light through the outlet)"), ax.legend(fontsize=8)
        fig.tight_layout()
        made.append(out / "validation_figures_vfunnel.png")
        fig.savefig(made[-1], dpi=120)
    plt.close(fig)

    an = analytic(rows, rho)
    if an:
        fig, ax = plt.subplots(figsize=(4.8, 4.2))
        for k, rate in enumerate(sorted({a["rate"] for a in an})):
            aa = [a for a in an if a["rate"] == rate]
            offset = (4, -8 - 8 * k)     # the rates' labels apart
            ax.errorbar([a["d_rc"] for a in aa], [a["d"] for a in aa], yerr=[a["d_sd"] for a in aa],
                        fmt="^", capsize=3, label=f"τ at γ̇ = {rate:g} /s")
            for a in aa:
                ax.annotate(a["paste"], (a["d_rc"], a["d"]), fontsize=7,
                            textcoords="offset points", xytext=offset)
        lo = 0.9 * min(min(a["d_rc"] for a in an), min(a["d"] for a in an))
        hi = 1.1 * max(max(a["d_rc"] for a in an), max(a["d"] for a in an))
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.plot([lo, hi], [1.1 * lo, 1.1 * hi], "k:", lw=0.6)
        ax.plot([lo, hi], [0.9 * lo, 0.9 * hi], "k:", lw=0.6, label="±10 %")
        ax.set_xlabel("Roussel–Coussot D of the rheometer's τ (mm)")
        ax.set_ylabel("simulated D, 3D (mm)"), ax.set_title("against the analytic spread")
        ax.legend(fontsize=8)
        fig.tight_layout()
        made.append(out / "validation_figures_analytic.png")
        fig.savefig(made[-1], dpi=120)
        plt.close(fig)
    return made


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--add", nargs="+", default=None, metavar="JSON",
                    help="add (or replace) the rows of these run results in the ledger")
    ap.add_argument("--source", default=None, help="the rows' source (default: the file)")
    ap.add_argument("--out", type=Path, default=None, help="draw the figures into this folder")
    ap.add_argument("--markdown", action="store_true", help="print the tables")
    ap.add_argument("--density", type=float, default=2348.135,
                    help="ρ of the mixture for Roussel–Coussot, kg/m³ (mix A)")
    a = ap.parse_args(argv)
    if a.add:
        add(a.add, a.source)
    rows = read_ledger()
    if a.markdown or not (a.add or a.out):
        print(tables(rows, a.density))
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
        for p in plots(rows, a.out, a.density):
            print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
