"""Accuracy studies: what a cheaper setting costs in accuracy, measured.

``sccdem study CASE --vary simulation.time_step_safety=0.05,0.1,0.2 --seeds 3`` runs a
ladder of settings, each with several seeds, and reports per setting the wall time, the
particle-steps and the error of every headline result against the finest setting, with the
seed scatter beside it, so that an error below the scatter reads as such. docs/accuracy.md
has the method; the steps, each a function:

1. :func:`plan_study` builds the runs — every ladder setting × every seed — as a sweep
   (``sweep.plan_sweep``: every run validated before any starts, each with its own output
   name) and picks the reference: the finest setting (the smallest value of each ladder key,
   the largest for ``simulation.dimension``, or what ``--finest`` says), or, with
   ``extrapolate``, the Richardson extrapolate along one numeric key.
2. ``sweep.run_variants`` runs them (this process, local worker processes, or Dask).
3. :func:`summarise` groups the runs by setting: mean and seed standard deviation of each
   headline result, mean wall time and particle-steps, and the error against the
   reference, with its noise σ_e = √(σ²/n + σ_ref²/n_ref) (the standard error of the
   difference of two means over seeds); ``|error| ≤ 2σ_e`` is flagged "within scatter".
4. :func:`write_csv`, :func:`write_json`, :func:`plot_error_vs_cost` write the report.

Richardson extrapolation (:func:`richardson`): the model Q(h) = Q* + C·h^p, its order p
estimated from three levels (no assumed order), evaluated at the target level (h → 0 for a
time-step safety factor, h = 1 for ``coarse_grain``: the real grain size).
"""
from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import sweep as sw
from .case import load_case, parse_override
from .errors import CaseError

SEED_KEY = "simulation.seed"
#: the results a study compares, by test kind
HEADLINES = {
    "slump": ("spread_diameter_mm", "slump_mm", "t500_s"),
    "vfunnel": ("flow_time_s",),
    "settle": ("mean_height_m",),
}
#: an error within this many σ_e of zero reads as seed scatter (2: about 95 % of the
#: differences two settings with the same true mean show by chance)
SCATTER_FACTOR = 2.0
#: ladder keys whose largest value is the finest (the others: the smallest)
FINER_IS_LARGER = frozenset({"simulation.dimension"})
#: where Richardson extrapolates to, unless told (0 otherwise: h → 0)
EXTRAPOLATION_TARGETS = {"simulation.coarse_grain": 1.0}


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _key(text: str) -> str:
    """The dotted key of ``KEY`` or ``KEY=VALUE`` as the case parser normalises it."""
    name = text.partition("=")[0]
    try:
        keys, _ = parse_override(f"{name}=0")
    except CaseError:
        return name.strip()          # malformed: the case parser reports it later
    return ".".join(keys)


# ----------------------------------------------------------------------------- Richardson


@dataclass(frozen=True)
class Richardson:
    """Q(h) = limit_at_0 + coefficient·h^order through three levels; ``value`` is Q(target);
    ``weights`` (w1, w2): value = w1·Q(h1) + w2·Q(h2) at that order (h1 nearest the target),
    for propagating the seed scatter."""

    levels: tuple[float, float, float]
    order: float
    coefficient: float
    limit_at_0: float
    target: float
    value: float
    weights: tuple[float, float]


def _ratio(p: float, h1: float, h2: float, h3: float) -> float:
    return (h3**p - h2**p) / (h2**p - h1**p)


def richardson(levels: Sequence[float], values: Sequence[float], target: float = 0.0,
               order_range: tuple[float, float] = (0.05, 12.0)) -> Richardson | None:
    """Extrapolate ``values`` at three ``levels`` (any spacing, > 0, distinct) to ``target``
    with Q(h) = Q0 + C·h^p, the order p estimated from the three (the ratio of successive
    differences, solved by bisection within ``order_range``).

    Returns None when no such p exists: the differences change sign (not in the asymptotic
    range) or are zero, or the ratio asks for an order outside ``order_range``."""
    if len(levels) != 3 or len(values) != 3:
        raise ValueError("Richardson extrapolation needs exactly three levels")
    pairs = sorted(zip(levels, values), key=lambda lv: abs(lv[0] - target))
    (h1, q1), (h2, q2), (h3, q3) = pairs
    if not (min(h1, h2, h3) > 0 and len({h1, h2, h3}) == 3):
        return None
    if not all(math.isfinite(q) for q in (q1, q2, q3)):
        return None
    d12, d23 = q2 - q1, q3 - q2
    if d12 == 0.0 or d23 == 0.0 or (d12 > 0) != (d23 > 0):
        return None
    # order the levels by h for the ratio; nearest-to-target stays h1 for the weights
    (a, qa), (b, qb), (c, qc) = sorted(pairs)
    rho = (qc - qb) / (qb - qa)
    lo, hi = order_range
    g_lo, g_hi = _ratio(lo, a, b, c), _ratio(hi, a, b, c)   # g increases with p
    if not g_lo <= rho <= g_hi:
        return None
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if _ratio(mid, a, b, c) < rho:
            lo = mid
        else:
            hi = mid
        if hi / lo - 1.0 < 1e-13:
            break
    p = math.sqrt(lo * hi)
    coef = (q2 - q1) / (h2**p - h1**p)
    q0 = q1 - coef * h1**p
    w2 = (target**p - h1**p) / (h2**p - h1**p)
    return Richardson((h1, h2, h3), p, coef, q0, target, q0 + coef * target**p,
                      (1.0 - w2, w2))


# ----------------------------------------------------------------------------- the plan


@dataclass(frozen=True)
class StudyPlan:
    """The runs of a study (``sweep``: every setting × every seed, validated), its ladder
    (the varied keys other than the seed), its seeds, the finest setting, the headline
    results, and the extrapolation (key and target) when asked."""

    sweep: sw.SweepPlan
    ladder: tuple[sw.Axis, ...]
    seeds: tuple[int, ...]
    finest: dict[str, Any]
    headlines: tuple[str, ...]
    extrapolate: str | None = None
    target: float | None = None
    kind: str = ""

    @property
    def keys(self) -> list[str]:
        return [a.key for a in self.ladder]

    @property
    def stem(self) -> Path:
        """``<output.directory>/<name>_study`` (the CSV, JSON and PNG add their suffix)."""
        return self.sweep.directory / f"{self.sweep.name}_study"


def plan_study(case_path: str | Path, varies: Sequence[str], sets: Sequence[str] = (),
               seeds: int | None = None, finest: Sequence[str] = (),
               extrapolate: str | None = None) -> StudyPlan:
    """The study of ``case_path`` over ``varies`` (``KEY=V1,V2,…`` texts, each at least two
    values), with ``sets`` applied to all, ``seeds`` seeds per setting (the case's seed and
    the next ones; or vary ``simulation.seed`` instead), ``finest`` (``KEY=VALUE``) naming
    the finest value where the smallest is not, and ``extrapolate`` (``KEY`` or
    ``KEY=TARGET``) asking for Richardson along a numeric ladder key of ≥ 3 values.

    Raises ``CaseError`` with every problem, before anything runs."""
    problems: list[str] = []
    _, axes, found = sw.parse_sets(list(varies))
    problems += [p.replace("--set", "--vary") for p in found]
    for text in varies:
        if len(sw.split_values(text.partition("=")[2])) < 2:
            problems.append(f"--vary {text!r}: a ladder needs at least two values "
                            f"(KEY=V1,V2,…); use --set for one value")
    seed_axes = [a for a in axes if a.key == SEED_KEY]
    ladder = tuple(a for a in axes if a.key != SEED_KEY)
    if seeds is not None and seeds < 1:
        problems.append(f"--seeds: {seeds} is out of range (expected ≥ 1)")
    if seeds is not None and seed_axes:
        problems.append("--seeds and --vary simulation.seed exclude each other; give one")
    if not ladder and not problems:
        problems.append("nothing to study: give at least one --vary KEY=V1,V2,… other than "
                        "the seed")
    if problems:
        raise CaseError(list(dict.fromkeys(problems)))
    base = load_case(case_path, list(sets))
    seed_texts: list[str] = []
    if seed_axes:
        seed_values = tuple(int(v) for v in seed_axes[0].values)
    elif seeds and seeds > 1:
        seed_values = tuple(base.simulation.seed + i for i in range(seeds))
        seed_texts = [f"{SEED_KEY}={','.join(str(s) for s in seed_values)}"]
    else:
        seed_values = (base.simulation.seed,)
    ladder_texts = [t for t in varies if _key(t) != SEED_KEY]
    seed_vary = [t for t in varies if _key(t) == SEED_KEY]
    if seed_texts:      # the case's seed (maybe given by --set) is the first of the list
        sets = [t for t in sets if _key(t) != SEED_KEY]
    plan = sw.plan_sweep(case_path, list(sets) + ladder_texts + seed_vary + seed_texts)

    chosen: dict[str, Any] = {}
    for text in finest:
        key = _key(text)
        axis = next((a for a in ladder if a.key == key), None)
        if axis is None:
            problems.append(f"--finest {text!r}: {key} is not a ladder key")
            continue
        _, value = parse_override(text)
        if value not in axis.values:
            problems.append(f"--finest {text!r}: not one of the ladder's values "
                            f"{', '.join(axis.texts)}")
            continue
        chosen[key] = value
    for a in ladder:
        if a.key in chosen:
            continue
        if not all(_number(v) for v in a.values):
            problems.append(f"--vary {a.key}: values are not numbers; say which is the finest "
                            f"with --finest {a.key}=VALUE")
            continue
        chosen[a.key] = max(a.values) if a.key in FINER_IS_LARGER else min(a.values)
    key, target = None, None
    if extrapolate:
        key = _key(extrapolate)
        axis = next((a for a in ladder if a.key == key), None)
        raw = extrapolate.partition("=")[2].strip()
        if axis is None:
            problems.append(f"--extrapolate {extrapolate!r}: {key} is not a ladder key")
        elif len(axis.values) < 3 or not all(_number(v) and v > 0 for v in axis.values):
            problems.append(f"--extrapolate {key}: needs at least three positive numeric "
                            f"levels (got {', '.join(axis.texts)})")
        try:
            target = float(raw) if raw else EXTRAPOLATION_TARGETS.get(key, 0.0)
        except ValueError:
            problems.append(f"--extrapolate {extrapolate!r}: target {raw!r} is not a number")
    if problems:
        raise CaseError(list(dict.fromkeys(problems)))
    kind = base.test.kind
    return StudyPlan(plan, ladder, seed_values, chosen, HEADLINES.get(kind, ()), key, target,
                     kind)


# ----------------------------------------------------------------------------- summary


@dataclass
class SettingRow:
    """One ladder setting over its seeds: ``values`` (ladder key → value), the runs that
    finished (``ok``) of ``runs``, mean wall time and particle-steps per run, and per
    headline ``stats[name]`` = {mean, std, n, error, rel_error, noise, within_scatter}."""

    values: dict[str, Any]
    runs: int
    ok: int
    wall_time_s: float | None
    particle_steps: float | None
    stats: dict[str, dict[str, Any]] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    finest: bool = False


@dataclass
class Study:
    plan: StudyPlan
    rows: list[SettingRow]
    reference: dict[str, Any]     # how the reference was made; notes for the report
    outcomes: list[sw.Outcome]


def _mean_std(xs: Sequence[float]) -> tuple[float | None, float | None]:
    if not xs:
        return None, None
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, None
    return m, math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def _finite(v: Any) -> bool:
    return _number(v) and math.isfinite(v)


def summarise(plan: StudyPlan, outcomes: Sequence[sw.Outcome]) -> Study:
    """Group the runs by ladder setting and compare each with the reference (module doc)."""
    groups: dict[tuple, list[sw.Outcome]] = {}
    for o in outcomes:
        groups.setdefault(tuple(o.variant.values[k] for k in plan.keys), []).append(o)
    rows: list[SettingRow] = []
    for setting, runs in groups.items():
        good = [o.result for o in runs if o.ok and o.result]
        walls = [r["wall_time_s"] for r in good if _finite(r.get("wall_time_s"))]
        psteps = [r["particle_steps_per_s"] * r["wall_time_s"] for r in good
                  if _finite(r.get("particle_steps_per_s")) and _finite(r.get("wall_time_s"))]
        row = SettingRow(dict(zip(plan.keys, setting)), len(runs), len(good),
                         _mean_std(walls)[0], _mean_std(psteps)[0],
                         errors=[o.error for o in runs if not o.ok])
        row.finest = all(row.values[k] == v for k, v in plan.finest.items())
        for name in plan.headlines:
            xs = [r[name] for r in good if _finite(r.get(name))]
            mean, std = _mean_std(xs)
            row.stats[name] = {"mean": mean, "std": std, "n": len(xs)}
        rows.append(row)
    reference = _reference(plan, rows)
    for row in rows:
        for name in plan.headlines:
            st = row.stats[name]
            ref = reference["values"].get(_group_key(plan, row), {}).get(name)
            st.update(error=None, rel_error=None, noise=None, within_scatter=None)
            if st["mean"] is None or ref is None or ref["value"] is None:
                continue
            err = st["mean"] - ref["value"]
            st["error"] = err
            st["rel_error"] = err / abs(ref["value"]) if ref["value"] != 0 else None
            var = ref["variance"]
            if st["std"] is not None and var is not None:
                own = 0.0 if (row.finest and reference["kind"] == "finest") else st["std"] ** 2 / st["n"]
                st["noise"] = math.sqrt(own + var)
                st["within_scatter"] = abs(err) <= SCATTER_FACTOR * st["noise"]
    return Study(plan, rows, reference, list(outcomes))


def _group_key(plan: StudyPlan, row: SettingRow) -> tuple:
    """The setting of the other ladder keys (extrapolation is per such group), or ()."""
    if plan.extrapolate is None:
        return ()
    return tuple(row.values[k] for k in plan.keys if k != plan.extrapolate)


def _reference(plan: StudyPlan, rows: list[SettingRow]) -> dict:
    """The reference value of each headline (with the variance of its mean over seeds):
    the finest setting's mean, or per group of the other keys the Richardson extrapolate
    along ``plan.extrapolate`` from the three levels nearest the target."""
    if plan.extrapolate is None:
        finest = next((r for r in rows if r.finest), None)
        values = {}
        for name in plan.headlines:
            st = finest.stats[name] if finest else {"mean": None, "std": None, "n": 0}
            var = st["std"] ** 2 / st["n"] if st["std"] is not None else None
            values[name] = {"value": st["mean"], "variance": var}
        note = ("error against the finest setting "
                + ", ".join(f"{k}={v}" for k, v in plan.finest.items()))
        if finest is None or finest.ok == 0:
            note += " — which did not run: no errors"
        return {"kind": "finest", "setting": dict(plan.finest), "values": {(): values},
                "note": note, "fits": []}
    key, target = plan.extrapolate, plan.target
    groups: dict[tuple, list[SettingRow]] = {}
    for r in rows:
        groups.setdefault(_group_key(plan, r), []).append(r)
    values, fits, notes = {}, [], []
    for gk, members in groups.items():
        values[gk] = {}
        for name in plan.headlines:
            pts = [(r.values[key], r.stats[name]) for r in members
                   if r.stats[name]["mean"] is not None]
            pts.sort(key=lambda p: abs(p[0] - target))
            fit = richardson([p[0] for p in pts[:3]], [p[1]["mean"] for p in pts[:3]],
                             target) if len(pts) >= 3 else None
            other = dict(zip([k for k in plan.keys if k != key], gk))
            entry = {"group": other, "result": name}
            if fit is None:
                values[gk][name] = {"value": None, "variance": None}
                entry["fit"] = None
                if not pts:
                    continue                    # not measured (t500 in 2D): nothing to say
                notes.append(f"{name}{' ' + str(other) if other else ''}: no Richardson "
                             f"extrapolation (fewer than three levels ran, or they are not "
                             f"in the asymptotic range: differences that change sign or "
                             f"vanish, or an order outside 0.05–12)")
            else:
                by_level = {p[0]: p[1] for p in pts[:3]}
                var = None
                s1, s2 = by_level[fit.levels[0]], by_level[fit.levels[1]]
                if s1["std"] is not None and s2["std"] is not None:
                    w1, w2 = fit.weights
                    var = w1**2 * s1["std"] ** 2 / s1["n"] + w2**2 * s2["std"] ** 2 / s2["n"]
                values[gk][name] = {"value": fit.value, "variance": var}
                entry["fit"] = {"levels": list(fit.levels), "order": fit.order,
                                "value": fit.value, "target": fit.target}
                notes.append(f"{name}{' ' + str(other) if other else ''}: extrapolated to "
                             f"{key} = {target:g} from {', '.join(f'{h:g}' for h in fit.levels)}, "
                             f"estimated order p = {fit.order:.2f}")
            fits.append(entry)
    return {"kind": "richardson", "key": key, "target": target, "values": values,
            "note": "error against the Richardson extrapolate (Q = Q* + C·h^p, p estimated "
                    "from three levels): " + "; ".join(notes), "fits": fits}


# ----------------------------------------------------------------------------- report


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
    from .output.hdf5 import to_jsonable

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
