"""The model as simulations (package doc, step 2): every point × row × test × seed, one
batch through the sweep machinery (``sweep.run_variants``: this process, local workers or
Dask)."""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..case import load_case
from ..errors import CaseError
from .inputs import FLOW_CASE_COLUMN, SEED_KEY, TARGETS, Parameter, Row

#: What every calibration run writes unless a --set says otherwise: no JSON beside the run
#: file (the fit reads the result object the run returns), no plots. The frame interval is
#: left as the case has it: it sets where the run's chunks of steps end, hence when a
#: requested stop takes effect, so it changes the final spread slightly (slump_small:
#: 244.6 mm without frames, 244.9 mm with 0.1 s frames); the fit is for the case as
#: ``sccdem run`` runs it. ``--set output.frame_interval_s=0`` saves the disk space.
RUN_DEFAULTS = ("output.json_file=false", "output.plots=false")


@dataclass(frozen=True)
class _Run:
    point: int
    row: int
    target_kind: str
    seed: int


class SimulationModel:
    """The model as simulations: ``model(points, rows)`` runs every point × row × needed
    test (slump for D, V-funnel for t_v) × seed through ``sweep.run_variants`` in one batch
    and returns the seed-mean of each target (``TARGET_std`` beside it with several seeds).

    ``case``: the base case (its kind: slump, or vfunnel when only t_v is measured);
    ``flow_case``: the base V-funnel case for t_v (default: ``case`` if it is a V-funnel);
    ``sets``: ``--set`` texts for every run; ``seeds``: seeds per run (the case's seed, or
    the row's ``simulation.seed`` column, and the next ones); ``jobs`` / ``scheduler``: as ``sccdem sweep``. Run files go to
    ``<output.directory>/<name>_calibrate_runs/`` (RUN_DEFAULTS: no JSON, no plots).
    Building it validates every run at both ends of every bound: CaseError with every
    problem, before anything runs."""

    def __init__(self, case: str | Path, parameters: Sequence[Parameter], rows: Sequence[Row],
                 *, flow_case: str | Path | None = None, sets: Sequence[str] = (),
                 seeds: int = 1, jobs: int = 1, scheduler: Any = None, on_done=None):
        self.case, self.flow_case = Path(case), Path(flow_case) if flow_case else None
        self.parameters, self.sets = list(parameters), list(sets)
        self.jobs, self.scheduler, self.on_done = jobs, scheduler, on_done
        self.batches = 0
        problems: list[str] = []
        if seeds < 1:
            raise CaseError([f"--seeds: {seeds} is out of range (expected ≥ 1)"])
        fitted = {k for p in self.parameters for k in p.keys}
        try:
            base = load_case(self.case, self.sets)
        except CaseError as err:
            raise CaseError(err.problems) from None
        self.name = base.output.name
        self.directory = Path(base.output.directory)
        self.base_kind = base.test.kind
        if self.flow_case is None and base.test.kind == "vfunnel":
            self.flow_case = self.case
        self.n_seeds = seeds
        self.seeds = tuple(base.simulation.seed + i for i in range(seeds))
        run_dir = self.directory / f"{self.name}_calibrate_runs"
        self.run_dir = run_dir
        self._row_cs: dict[int, float | None] = {}
        for row in rows:
            clash = fitted & set(row.inputs)
            if clash:
                problems.append(f"row {row.index + 1} ({row.label}): sets {', '.join(sorted(clash))}, "
                                f"which is fitted; drop the column or the --fit")
            for target in row.measured:
                path, kind = self._case_of(row, target)
                if path is None:
                    problems.append(f"row {row.index + 1} ({row.label}): {target} needs a "
                                    f"{kind} case (--flow-case FILE or a {FLOW_CASE_COLUMN} "
                                    f"column)")
                    continue
                for corner in ("lo", "hi"):
                    point = {p.name: getattr(p, corner) for p in self.parameters}
                    try:
                        c = load_case(path, self._overrides(row, point,
                                                            self.row_seeds(row)[0], "check"))
                    except CaseError as err:
                        problems += err.problems
                        continue
                    if c.test.kind != kind:
                        problems.append(f"{path}: row {row.index + 1} ({row.label}) measures "
                                        f"{target}, which a {kind} case gives (this one is "
                                        f"{c.test.kind})")
                    if corner == "lo" and (kind == "slump" or row.index not in self._row_cs):
                        self._row_cs[row.index] = c.paste.characteristic_stress_pa
        if problems:
            raise CaseError(list(dict.fromkeys(problems)))
        self.rows = list(rows)

    def row_seeds(self, row: Row) -> tuple[int, ...]:
        """The seeds of a row's runs: from its ``simulation.seed`` column if it has one,
        else from the case's (or --set's) seed; ``seeds`` consecutive ones."""
        first = row.inputs.get(SEED_KEY)
        if not isinstance(first, int) or isinstance(first, bool):
            return self.seeds
        return tuple(first + i for i in range(self.n_seeds))

    def row_cs(self, row: Row) -> float | None:
        """The Cs of the row's slump case (the fitted value if Cs is fitted), Pa."""
        return self._row_cs.get(row.index, row.cs)

    def _case_of(self, row: Row, target: str) -> tuple[Path | None, str]:
        kind = TARGETS[target]
        if kind == "slump":
            return (row.case or (self.case if self.base_kind != "vfunnel" else None)), kind
        return (row.flow_case or self.flow_case), kind

    def _overrides(self, row: Row, point: dict[str, float], seed: int, name: str) -> list[str]:
        over = list(RUN_DEFAULTS) + self.sets + list(row.overrides)
        for p in self.parameters:
            over += [f"{k}={point[p.name]!r}" for k in p.keys]
        over += [f"{SEED_KEY}={seed}", f"output.name={json.dumps(name)}",
                 f"output.directory={json.dumps(str(self.run_dir))}"]
        return over

    def __call__(self, points: Sequence[dict[str, float]], rows: Sequence[Row]):
        from .. import sweep as sw

        batch = self.batches
        self.batches += 1
        variants, runs = [], []
        for i, point in enumerate(points):
            for row in rows:
                for target in TARGETS:
                    if target not in row.measured:
                        continue
                    path, kind = self._case_of(row, target)
                    for seed in self.row_seeds(row):
                        name = (f"{self.name}__b{batch}p{i}_row{row.index + 1}"
                                f"{'_flow' if kind == 'vfunnel' else ''}_seed{seed}")
                        case = load_case(path, self._overrides(row, point, seed, name))
                        values = {**point, "row": row.index + 1, SEED_KEY: seed}
                        variants.append(sw.Variant(len(variants), name, values, case))
                        runs.append(_Run(i, row.index, target, seed))
        outcomes = sw.run_variants(variants, jobs=self.jobs, scheduler=self.scheduler,
                                   on_done=self.on_done)
        collected: dict[tuple[int, int, str], list] = {}
        errors: dict[tuple[int, int], list[str]] = {}
        for run, o in zip(runs, outcomes):
            vals = collected.setdefault((run.point, run.row, run.target_kind), [])
            if o.ok:
                v = (o.result or {}).get(run.target_kind)
                vals.append(v if isinstance(v, (int, float)) and not isinstance(v, bool)
                            else None)
            else:
                vals.append(None)
                errors.setdefault((run.point, run.row), []).append(
                    f"{o.variant.name}: {(o.error.splitlines() or [''])[0]}")
        out = []
        for i in range(len(points)):
            per_row = []
            for row in rows:
                sim: dict[str, Any] = {}
                for target in TARGETS:
                    if target not in row.measured:
                        continue
                    vals = collected.get((i, row.index, target), [])
                    good = [v for v in vals if v is not None and math.isfinite(v)]
                    # a seed without a value (blocked, failed) makes the row's value None
                    sim[target] = float(np.mean(good)) if good and len(good) == len(vals) else None
                    if len(good) > 1:
                        sim[f"{target}_std"] = float(np.std(good, ddof=1))
                if (i, row.index) in errors:
                    sim["error"] = "; ".join(errors[(i, row.index)])
                per_row.append(sim)
            out.append(per_row)
        return out
