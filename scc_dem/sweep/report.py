"""A sweep's results: the table (one row per variant), its CSV file, JSON records and the
plot against the swept value (package docstring, step 3)."""
from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import SccDemError
from .plan import SweepPlan
from .run import Outcome

SCALARS = (str, int, float, bool, type(None))


def result_columns(outcomes: Sequence[Outcome]) -> list[str]:
    """Every scalar result key over the outcomes, in the order first seen (lists and nested
    objects, e.g. a history, are left to the JSON and HDF5 files)."""
    keys: dict[str, None] = {}
    for o in outcomes:
        for k, v in (o.result or {}).items():
            if isinstance(v, SCALARS):
                keys.setdefault(k, None)
    return list(keys)


def rows(plan: SweepPlan, outcomes: Sequence[Outcome]) -> list[dict]:
    """One flat dict per variant: swept keys (dotted), scalar result keys, ``name``,
    ``error`` (None when it ran) — the CSV's rows and ``plot_sweep``'s input."""
    cols = result_columns(outcomes)
    out = []
    for o in outcomes:
        row = dict(o.variant.values)
        for k in cols:
            row[k] = (o.result or {}).get(k)
        row["name"] = o.variant.name
        row["error"] = o.error
        out.append(row)
    return out


def json_records(outcomes: Sequence[Outcome]) -> list[dict]:
    """What ``--json`` prints: per variant ``sweep`` (key → value), ``name``, the whole result
    object, and ``error`` (None when it ran)."""
    return [{"sweep": dict(o.variant.values), "name": o.variant.name, **(o.result or {}),
             "error": o.error} for o in outcomes]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value, ensure_ascii=False)
    return str(value)


def write_csv(plan: SweepPlan, outcomes: Sequence[Outcome], path: str | Path) -> Path:
    """Write the sweep's CSV (columns: swept keys, scalar result keys, name, error); floats in
    full precision (``repr``), booleans as true/false, missing values empty. Written to a
    temporary file and renamed, so a reader never sees half a table."""
    import csv

    path = Path(path)
    columns = plan.keys + result_columns(outcomes) + ["name", "error"]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows(plan, outcomes):
            writer.writerow([_cell(row.get(c)) for c in columns])
    os.replace(tmp, path)
    return path


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def plot_sweep_if_useful(plan: SweepPlan, outcomes: Sequence[Outcome],
                         out_path: str | Path) -> Path | None:
    """D/D0 and H_s/H0 against the swept value (``plots.plot_sweep``) when exactly one key
    is swept, its values are numbers, and some result has relative_spread or
    relative_slump; else None."""
    if len(plan.axes) != 1 or not all(_number(v) for v in plan.axes[0].values):
        return None
    if not any(o.result and (o.result.get("relative_spread") is not None
                             or o.result.get("relative_slump") is not None) for o in outcomes):
        return None
    from ..plots import plot_sweep
    return plot_sweep(rows(plan, outcomes), plan.keys[0], out_path)


def check_csv_path(path: Path) -> None:
    """Refuse, before anything runs, a CSV path that names a folder."""
    if path.is_dir():
        raise SccDemError(f"--csv {path}: is a folder (expected a file name)")
