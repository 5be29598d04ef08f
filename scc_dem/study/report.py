"""The report of a study: the per-setting table, CSV, JSON and the error-against-cost plot
(step 4 of the study, see ``scc_dem.study``)."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .. import sweep as sw
from .plan import SCATTER_FACTOR
from .summary import Study


def table_rows(study: Study) -> list[dict]:
    """One flat dict per setting: ladder keys, seeds, ok, wall_time_s, particle_steps, then
    per headline NAME, NAME_std, NAME_error, NAME_rel_error, NAME_noise,
    NAME_within_scatter, then finest and errors — the CSV's and the JSON's rows."""
    out = []
    for r in study.rows:
        row = dict(r.values)
        row.update(seeds=r.runs, ok=r.ok, wall_time_s=r.wall_time_s,
                   particle_steps=r.particle_steps)
        for name in study.plan.headlines:
            st = r.stats[name]
            row[name] = st["mean"]
            for part in ("std", "error", "rel_error", "noise", "within_scatter"):
                row[f"{name}_{part}"] = st[part]
        row["finest"] = r.finest
        row["errors"] = "; ".join(e.splitlines()[0] for e in r.errors) or None
        out.append(row)
    return out


def write_csv(study: Study, path: str | Path) -> Path:
    """The per-setting table as CSV (written to a temporary file and renamed)."""
    import csv

    path = Path(path)
    rows = table_rows(study)
    columns = list(rows[0]) if rows else study.plan.keys
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in rows:
            w.writerow([sw._cell(row.get(c)) for c in columns])
    os.replace(tmp, path)
    return path


def to_json(study: Study) -> dict:
    """The whole report: plan, reference (how it was made), per-setting rows, every run."""
    p = study.plan
    ref = {k: v for k, v in study.reference.items() if k != "values"}
    ref["values"] = [{"group": list(g), **vals} for g, vals in study.reference["values"].items()]
    return {"case": p.sweep.source, "kind": p.kind, "ladder": {a.key: list(a.values) for a in p.ladder},
            "seeds": list(p.seeds), "finest": p.finest, "headlines": list(p.headlines),
            "reference": ref, "rows": table_rows(study),
            "runs": sw.rows(p.sweep, study.outcomes)}


def write_json(study: Study, path: str | Path) -> Path:
    from ..output.hdf5 import to_jsonable

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(to_jsonable(to_json(study)), indent=2, ensure_ascii=False) + "\n")
    os.replace(tmp, path)
    return path


def setting_label(values: dict[str, Any]) -> str:
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in values.items())


def plot_error_vs_cost(study: Study, path: str | Path) -> Path | None:
    """|relative error| of each headline against the mean wall time per run, log–log, one
    series per headline (points labelled with their setting), and dashed beside it the
    relative seed noise 2σ_e: a point below its dashed line is within the seed scatter. The
    finest setting's wall time is a dotted vertical line. None when no error is known."""
    series = {}
    for name in study.plan.headlines:
        pts = []
        for r in study.rows:
            s = r.stats[name]
            if not r.wall_time_s or s["rel_error"] in (None, 0.0):
                continue
            ref = abs(s["mean"] - s["error"])
            noise = SCATTER_FACTOR * s["noise"] / ref if s["noise"] is not None and ref else None
            pts.append((r.wall_time_s, abs(s["rel_error"]), noise, setting_label(r.values)))
        if pts:
            series[name] = sorted(pts)
    if not series:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    labelled = set()
    for name, pts in series.items():
        x = [q[0] for q in pts]
        line, = ax.plot(x, [q[1] for q in pts], marker="o", label=name)
        noisy = [(q[0], q[2]) for q in pts if q[2]]
        if noisy:
            ax.plot([q[0] for q in noisy], [q[1] for q in noisy], ls="--", marker="v",
                    mfc="none", color=line.get_color(), alpha=0.7,
                    label=f"{name}: 2σ_e (seed scatter)")
        for q in pts:
            if q[3] not in labelled:
                labelled.add(q[3])
                ax.annotate(q[3], (q[0], q[1]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
    finest = [r.wall_time_s for r in study.rows if r.finest and r.wall_time_s]
    if finest:
        ax.axvline(finest[0], ls=":", color="grey", label="finest setting's wall time")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time per run (s)")
    ax.set_ylabel("|relative error| against the " +
                  ("finest setting" if study.reference["kind"] == "finest" else "extrapolate"))
    ax.set_title(f"{Path(study.plan.sweep.source).name}: error against cost "
                 f"({len(study.plan.seeds)} seed{'s' if len(study.plan.seeds) > 1 else ''})",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
