"""The summary of a study: the runs grouped by ladder setting, mean and seed scatter of each
headline, and the error against the reference (the finest setting or the Richardson
extrapolate) with its noise (step 3 of the study, see ``scc_dem.study``)."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from .. import sweep as sw
from .plan import SCATTER_FACTOR, StudyPlan, _number
from .richardson import richardson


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


def run_wall_time(result: dict, fill_known: bool) -> float | None:
    """A run's cost in wall seconds: the recorded run (``wall_time_s``) plus the brim-full
    fill's settling before it (``fill_wall_time_s``; None: the scene had none). When some
    run of the study reports the fill's time (``fill_known``), a run made before results
    carried that key gives None — its whole cost is not known, and counting only its
    recorded part would make it look cheap."""
    wall = result.get("wall_time_s")
    if not _finite(wall):
        return None
    if "fill_wall_time_s" not in result:
        return None if fill_known else wall
    fill = result["fill_wall_time_s"]
    return wall + fill if _finite(fill) else wall


def summarise(plan: StudyPlan, outcomes: Sequence[sw.Outcome]) -> Study:
    """Group the runs by ladder setting and compare each with the reference (module doc)."""
    groups: dict[tuple, list[sw.Outcome]] = {}
    for o in outcomes:
        groups.setdefault(tuple(o.variant.values[k] for k in plan.keys), []).append(o)
    fill_known = any(o.ok and o.result and "fill_wall_time_s" in o.result for o in outcomes)
    rows: list[SettingRow] = []
    for setting, runs in groups.items():
        good = [o.result for o in runs if o.ok and o.result]
        walls = [w for w in (run_wall_time(r, fill_known) for r in good) if w is not None]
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
