"""The calibration report (package doc, step 4): the residuals per row (CSV), the whole
search (JSON), measured and simulated D and t_v against Cs (PNG)."""
from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .inputs import CS_COLUMN, CS_KEY, PENALTY, TARGETS, Row
from .search import Fit

def row_table(result: Fit, cs_of: Callable[[Row], float | None] | None = None) -> list[dict]:
    """One dict per measured row at the best point: row, label, its inputs, Cs, and per
    target measured, simulated, residual (unit) and residual/σ — the CSV's rows."""
    cs_key = next((p.name for p in result.parameters if CS_KEY in p.keys), None)
    out = []
    for row, sim in zip(result.rows, result.best.sims):
        d: dict[str, Any] = {"row": row.index + 1, "label": row.label,
                             "case": str(row.case) if row.case else None}
        d.update(row.inputs)
        cs = result.best.point[cs_key] if cs_key else (cs_of(row) if cs_of else row.cs)
        d[CS_COLUMN] = cs
        for target in TARGETS:
            if target not in row.measured:
                continue
            meas, v = row.measured[target], sim.get(target)
            d[f"{target}_measured"] = meas
            d[f"{target}_simulated"] = v
            if f"{target}_std" in sim:
                d[f"{target}_simulated_std"] = sim[f"{target}_std"]
            ok = isinstance(v, (int, float)) and math.isfinite(v)
            d[f"{target}_residual"] = (v - meas) if ok else None
            d[f"{target}_residual_sigma"] = ((v - meas) / result.sigma[target]) if ok else PENALTY
        d["error"] = sim.get("error")
        out.append(d)
    return out


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def write_csv(result: Fit, path: str | Path, cs_of=None) -> Path:
    """The residuals per row at the fit (``row_table``), as CSV (temporary file, renamed)."""
    path = Path(path)
    table = row_table(result, cs_of)
    columns: dict[str, None] = {}
    for d in table:
        for k in d:
            columns.setdefault(k, None)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(list(columns))
        for d in table:
            w.writerow([_cell(d.get(c)) for c in columns])
    os.replace(tmp, path)
    return path


def to_json(result: Fit, cs_of=None, **extra) -> dict:
    """The whole report: the fit (value, standard error, at a bound, bounds, keys), the
    cost and rms residual (σ), σ per target, the method's settings, the rows with their
    residuals, and every point evaluated (stage, cost, simulated values)."""
    return {
        **extra,
        "fit": {p.name: {"value": result.best.point[p.name], "std": result.std[p.name],
                         "at_bound": result.at_bound[p.name], "bounds": [p.lo, p.hi],
                         "keys": list(p.keys)} for p in result.parameters},
        "cost": result.best.cost, "rms_residual_sigma": result.rms,
        "sigma": {t: result.sigma[t] for t in TARGETS}, "message": result.message,
        "settings": result.settings, "rows": row_table(result, cs_of),
        "evaluations": [{"index": e.index, "stage": e.stage, "point": e.point,
                         "cost": e.cost, "sims": e.sims} for e in result.evaluations],
    }


def write_json(result: Fit, path: str | Path, cs_of=None, **extra) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(to_json(result, cs_of, **extra), indent=2, ensure_ascii=False)
                   + "\n")
    os.replace(tmp, path)
    return path


def plot_fit(result: Fit, path: str | Path, cs_of=None, title: str = "") -> Path | None:
    """Measured and simulated D (and t_v, a second panel when measured) against Cs, one
    point per row, the simulated with its seed scatter; None when no row has a Cs."""
    table = [d for d in row_table(result, cs_of) if d.get(CS_COLUMN) is not None]
    targets = [t for t in TARGETS if any(f"{t}_measured" in d for d in table)]
    if not table or not targets:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {"spread_diameter_mm": "spread D (mm)", "flow_time_s": "V-funnel t_v (s)"}
    fig, axes = plt.subplots(1, len(targets), figsize=(5.2 * len(targets), 4.0), squeeze=False)
    for ax, t in zip(axes[0], targets):
        pts = [d for d in table if f"{t}_measured" in d]
        cs = [float(d[CS_COLUMN]) for d in pts]
        ax.plot(cs, [d[f"{t}_measured"] for d in pts], "ks", mfc="none", label="measured")
        sim = [(c, d[f"{t}_simulated"], d.get(f"{t}_simulated_std") or 0.0)
               for c, d in zip(cs, pts) if d[f"{t}_simulated"] is not None]
        if sim:
            ax.errorbar([s[0] for s in sim], [s[1] for s in sim], yerr=[s[2] for s in sim],
                        fmt="o", color="C0", capsize=3, label="simulated at the fit")
        for c, d in zip(cs, pts):
            if d[f"{t}_simulated"] is not None:
                ax.plot([c, c], [d[f"{t}_measured"], d[f"{t}_simulated"]], "-", color="0.6",
                        lw=0.8)
        ax.set_xlabel("characteristic stress Cs (Pa)")
        ax.set_ylabel(labels[t])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fit_text = ", ".join(f"{' = '.join(k.rsplit('.', 1)[-1] for k in p.keys)} = "
                         f"{result.best.point[p.name]:.4g}" for p in result.parameters)
    fig.suptitle(f"{title + ': ' if title else ''}{fit_text} (rms {result.rms:.2f} σ)",
                 fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
