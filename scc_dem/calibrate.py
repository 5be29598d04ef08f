"""Calibration: fit case coefficients to measured slump-flow (and V-funnel) results.

``sccdem calibrate CASE MEASURED.csv --fit paste.bond_alpha_1 --bounds paste.bond_alpha_1=5:60``
runs the model for the rows of a table of measurements (one mix or paste per row: its Cs, or
a case file, and the measured spread D, optionally the V-funnel time t_v) and searches the
bounded box of the chosen coefficients for the values whose simulated results come closest.
docs/calibrate.md has the method and the reasons; the steps, each a function:

1. :func:`read_measurements` reads the table into :class:`Row` objects (inputs: ``case``,
   ``flow_case``, ``characteristic_stress_pa`` or any ``section.key`` column; targets:
   ``spread_diameter_mm``, ``flow_time_s``), :func:`parse_parameters` the ``--fit`` and
   ``--bounds`` options into :class:`Parameter` objects (one parameter may set several keys
   at once: ``--fit paste.bond_alpha_0,paste.bond_alpha_1``).
2. :class:`SimulationModel` turns a batch of parameter points into runs — every point ×
   every row × every seed — and runs them all at once through the machinery of
   ``sccdem sweep`` (``sweep.run_variants``: this process, ``jobs`` local processes, or a
   Dask scheduler). Every run is validated when the model is built (at both ends of every
   bound), before anything runs.
3. :func:`fit` is the search. It sees the model only as a function
   ``model(points, rows) -> per point, per row, {target: simulated value or None}``, so it is
   tested with cheap stand-in functions (tests/test_calibrate.py), without simulations:

   - **coarse grid**: ``grid`` values per parameter, evenly spaced over the bounds (the
     full product), all in one batch — the simulator is noisy (a slump run is chaotic: a
     small change of a coefficient moves D by ~10–20 mm at random), so a global look over
     the box comes first and is embarrassingly parallel;
   - **local refinement** from the best grid point with ``scipy.optimize.least_squares``
     (trust-region reflective, bounds as box constraints, parameters scaled to [0, 1]),
     its Jacobian by forward differences with a step of ``step`` (default half the grid
     spacing) — large against the simulator's roughness, where a default step of ~1e-8
     would measure only noise — all k + 1 points of a Jacobian in one batch;
   - the answer is the best point evaluated in either stage (a noisy refinement may end
     on a worse point than one it visited).

   Residuals are (simulated − measured)/σ per row and target (σ: ``DEFAULT_SIGMA`` or
   ``--sigma``); a run that failed, a V-funnel that blocked (no t_v) or a t_v that never
   came counts as ``PENALTY`` σ. The standard error of each fitted value is
   √diag((JᵀJ)⁻¹) from the last Jacobian (σ-scaled residuals: the measurement scatter σ
   propagated), None without one.
4. :func:`write_csv`, :func:`write_json`, :func:`plot_fit` write the report: the fit, the
   residual of every row, every point evaluated; measured and simulated D (and t_v)
   against Cs.
"""
from __future__ import annotations

import csv
import itertools
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .case import load_case, parse_override
from .errors import CaseError, SccDemError

#: The measured columns the fit can use, and the test kind that produces each.
TARGETS = {"spread_diameter_mm": "slump", "flow_time_s": "vfunnel"}
#: The default scatter σ of each measurement, in its unit: D: 27 mm, the ASTM C1611
#: single-operator repeatability (PHYSICS.md §7); t_v: 1 s, a choice (set your lab's).
DEFAULT_SIGMA = {"spread_diameter_mm": 27.0, "flow_time_s": 1.0}
#: Residual, in σ, of a row whose run failed or gave no value (a blocked V-funnel).
PENALTY = 10.0
#: Columns that say what to run; every other column must be a target or ``section.key``.
CASE_COLUMN, FLOW_CASE_COLUMN, LABEL_COLUMN = "case", "flow_case", "label"
CS_COLUMN, CS_KEY = "characteristic_stress_pa", "paste.characteristic_stress_pa"
SEED_KEY = "simulation.seed"
#: What every calibration run writes unless a --set says otherwise: no JSON beside the run
#: file (the fit reads the result object the run returns), no plots. The frame interval is
#: left as the case has it: it sets where the run's chunks of steps end, hence when a
#: requested stop takes effect, so it changes the final spread slightly (slump_small:
#: 244.6 mm without frames, 244.9 mm with 0.1 s frames); the fit is for the case as
#: ``sccdem run`` runs it. ``--set output.frame_interval_s=0`` saves the disk space.
RUN_DEFAULTS = ("output.json_file=false", "output.plots=false")


# ----------------------------------------------------------------------------- input


@dataclass(frozen=True)
class Parameter:
    """One fitted coefficient: the case ``keys`` it sets (several keys tied to one value),
    its bounds ``lo`` < ``hi``. ``name`` is the first key."""

    keys: tuple[str, ...]
    lo: float
    hi: float

    @property
    def name(self) -> str:
        return self.keys[0]

    def value(self, u: float) -> float:
        """The value at the scaled coordinate u ∈ [0, 1]."""
        return self.lo + float(u) * (self.hi - self.lo)

    def scaled(self, x: float) -> float:
        return (float(x) - self.lo) / (self.hi - self.lo)


@dataclass(frozen=True)
class Row:
    """One measured row: ``index`` (0-based, in file order), ``label``, ``overrides`` (the
    row's ``section.key=value`` texts), ``inputs`` (key → value, the same as read),
    ``case`` / ``flow_case`` (its case files, None: the base ones), ``measured`` (target →
    value, only those given), ``cs`` (the paste's Cs in its slump case, Pa, for the plot)."""

    index: int
    label: str
    overrides: tuple[str, ...] = ()
    inputs: dict[str, Any] = field(default_factory=dict)
    case: Path | None = None
    flow_case: Path | None = None
    measured: dict[str, float] = field(default_factory=dict)
    cs: float | None = None


def _number(text: str, what: str, problems: list[str]) -> float | None:
    try:
        v = float(text)
    except ValueError:
        problems.append(f"{what}: {text!r} is not a number")
        return None
    if not math.isfinite(v):
        problems.append(f"{what}: {text!r} is not a finite number")
        return None
    return v


def _resolve(path_text: str, folder: Path) -> Path:
    """A case path from the table: relative to the table's folder if a file is there, else
    relative to the current folder."""
    p = Path(path_text)
    if not p.is_absolute() and (folder / p).is_file():
        return folder / p
    return p


def read_measurements(path: str | Path) -> list[Row]:
    """The rows of a measurements CSV (module doc; docs/calibrate.md). CaseError with every
    problem: unknown columns, no target column, a row without a measured value, a value
    that is not a number."""
    path = Path(path)
    problems: list[str] = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            header = [h.strip() for h in (reader.fieldnames or [])]
            raw_rows = [{(k or "").strip(): (v or "").strip() for k, v in r.items()}
                        for r in reader]
    except FileNotFoundError:
        raise CaseError([f"{path}: cannot read the measurements: no such file"]) from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise CaseError([f"{path}: cannot read the measurements ({err})"]) from None
    known = {CASE_COLUMN, FLOW_CASE_COLUMN, LABEL_COLUMN, CS_COLUMN, *TARGETS}
    for h in header:
        if h not in known and "." not in h:
            problems.append(f"{path}: column {h!r} is not a case key (section.key), a target "
                            f"({', '.join(TARGETS)}) or one of {CASE_COLUMN}, "
                            f"{FLOW_CASE_COLUMN}, {CS_COLUMN}, {LABEL_COLUMN}")
    if not any(t in header for t in TARGETS):
        problems.append(f"{path}: no measured column (expected {' and/or '.join(TARGETS)})")
    if not raw_rows and not problems:
        problems.append(f"{path}: no rows")
    if problems:
        raise CaseError(problems)
    rows = []
    for i, raw in enumerate(raw_rows):
        where = f"{path}, row {i + 1}"
        overrides, inputs, measured = [], {}, {}
        for col, cell in raw.items():
            if not cell or col in (CASE_COLUMN, FLOW_CASE_COLUMN, LABEL_COLUMN):
                continue
            if col in TARGETS:
                v = _number(cell, f"{where}: {col}", problems)
                if v is not None:
                    measured[col] = v
                continue
            key = CS_KEY if col == CS_COLUMN else col
            try:
                keys, value = parse_override(f"{key}={cell}")
            except CaseError as err:
                problems += [f"{where}: {p}" for p in err.problems]
                continue
            overrides.append(f"{'.'.join(keys)}={cell}")
            inputs[".".join(keys)] = value
        if not measured:
            problems.append(f"{where}: no measured value ({' or '.join(TARGETS)})")
        folder = path.parent
        case = _resolve(raw[CASE_COLUMN], folder) if raw.get(CASE_COLUMN) else None
        flow = _resolve(raw[FLOW_CASE_COLUMN], folder) if raw.get(FLOW_CASE_COLUMN) else None
        label = raw.get(LABEL_COLUMN) or (case.stem if case else None) or (
            f"Cs={raw[CS_COLUMN]}" if raw.get(CS_COLUMN) else f"row {i + 1}")
        rows.append(Row(i, label, tuple(overrides), inputs, case, flow, measured,
                        inputs.get(CS_KEY) if isinstance(inputs.get(CS_KEY), (int, float))
                        else None))
    if problems:
        raise CaseError(problems)
    return rows


def parse_parameters(fits: Sequence[str], bounds: Sequence[str]) -> list[Parameter]:
    """``--fit KEY[,KEY2…]`` (a comma ties keys to one value) and ``--bounds KEY=LO:HI``
    (KEY: any key of the fit) → Parameters. CaseError with every problem: no --fit, a key
    fitted twice, a fit without bounds, bounds for no fit, LO ≥ HI."""
    problems: list[str] = []
    groups: list[tuple[str, ...]] = []
    seen: set[str] = set()
    for text in fits:
        keys = []
        for part in (p.strip() for p in text.split(",")):
            try:
                k, _ = parse_override(f"{part}=0")
            except CaseError:
                problems.append(f"--fit {text!r}: {part!r} is not a case key (section.key)")
                continue
            key = ".".join(k)
            if key in seen:
                problems.append(f"--fit {key}: fitted twice")
                continue
            if key == SEED_KEY:
                problems.append(f"--fit {key}: the seed is not a coefficient (see --seeds)")
                continue
            seen.add(key)
            keys.append(key)
        if keys:
            groups.append(tuple(keys))
    if not fits:
        problems.append("nothing to fit: give --fit SECTION.KEY (repeatable), e.g. "
                        "--fit paste.bond_alpha_1")
    given: dict[str, tuple[float, float]] = {}
    for text in bounds:
        name, sep, rng = text.partition("=")
        lo_text, sep2, hi_text = rng.partition(":")
        try:
            k, _ = parse_override(f"{name.strip()}=0")
            key = ".".join(k)
        except CaseError:
            key = None
        if not sep or not sep2 or key is None:
            problems.append(f"--bounds {text!r}: expected SECTION.KEY=LO:HI")
            continue
        lo = _number(lo_text.strip(), f"--bounds {text!r}: LO", problems)
        hi = _number(hi_text.strip(), f"--bounds {text!r}: HI", problems)
        if lo is None or hi is None:
            continue
        if not lo < hi:
            problems.append(f"--bounds {text!r}: LO must be below HI")
            continue
        if key in given:
            problems.append(f"--bounds {key}: given twice")
        given[key] = (lo, hi)
    params = []
    for keys in groups:
        hit = [k for k in keys if k in given]
        if not hit:
            problems.append(f"--fit {','.join(keys)}: no --bounds {keys[0]}=LO:HI (the search "
                            f"is bounded)")
            continue
        if len(hit) > 1:
            problems.append(f"--fit {','.join(keys)}: bounds given for {', '.join(hit)}; "
                            f"give one (the keys share one value)")
            continue
        params.append(Parameter(keys, *given[hit[0]]))
    for key in given:
        if not any(key in g for g in groups):
            problems.append(f"--bounds {key}: not a fitted key (add --fit {key})")
    if problems:
        raise CaseError(list(dict.fromkeys(problems)))
    return params


def parse_sigmas(texts: Sequence[str]) -> dict[str, float]:
    """``--sigma TARGET=VALUE`` → DEFAULT_SIGMA updated; CaseError for an unknown target or a
    value that is not positive."""
    out, problems = dict(DEFAULT_SIGMA), []
    for text in texts:
        name, sep, raw = text.partition("=")
        name = name.strip()
        if not sep or name not in TARGETS:
            problems.append(f"--sigma {text!r}: expected TARGET=VALUE, TARGET one of "
                            f"{', '.join(TARGETS)}")
            continue
        v = _number(raw.strip(), f"--sigma {text!r}", problems)
        if v is not None and v <= 0:
            problems.append(f"--sigma {text!r}: must be positive")
        elif v is not None:
            out[name] = v
    if problems:
        raise CaseError(problems)
    return out


# ----------------------------------------------------------------------------- the search

#: ``model(points, rows)``: for each point (parameter name → value), for each row,
#: {target: simulated value or None, "error": message (only when a run failed)}.
Model = Callable[[Sequence[dict[str, float]], Sequence[Row]], list[list[dict[str, Any]]]]


@dataclass
class Evaluation:
    """One parameter point evaluated: its values, the stage ("grid" or "refine"), per row
    the simulated results, the residual vector (σ units) and cost = ½ Σ r²."""

    index: int
    point: dict[str, float]
    stage: str
    sims: list[dict[str, Any]]
    residuals: list[float]
    cost: float


@dataclass
class Fit:
    """The outcome of :func:`fit` (module doc). ``best``: the best point evaluated;
    ``std``: standard error per parameter (None without a usable Jacobian); ``at_bound``:
    parameters whose best value lies on a bound (the minimum may lie beyond); ``message``:
    how the refinement ended."""

    parameters: list[Parameter]
    rows: list[Row]
    sigma: dict[str, float]
    best: Evaluation
    evaluations: list[Evaluation]
    std: dict[str, float | None]
    at_bound: dict[str, bool]
    message: str
    settings: dict[str, Any]

    @property
    def values(self) -> dict[str, float]:
        return dict(self.best.point)

    @property
    def rms(self) -> float:
        """Root-mean-square residual at the best point, in σ."""
        r = self.best.residuals
        return math.sqrt(sum(x * x for x in r) / len(r)) if r else 0.0


def residual_vector(rows: Sequence[Row], sims: Sequence[dict[str, Any]],
                    sigma: dict[str, float]) -> list[float]:
    """(simulated − measured)/σ for every row and measured target, in row then TARGETS
    order; PENALTY where the simulation gave no value."""
    out = []
    for row, sim in zip(rows, sims):
        for target in TARGETS:
            if target not in row.measured:
                continue
            v = sim.get(target)
            if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
                out.append(PENALTY)
            else:
                out.append((float(v) - row.measured[target]) / sigma[target])
    return out


class _Budget(Exception):
    pass


def grid_points(parameters: Sequence[Parameter], grid: int) -> list[np.ndarray]:
    """The full product of ``grid`` evenly spaced scaled values per parameter (1 point: the
    middle), first parameter slowest."""
    axis = np.linspace(0.0, 1.0, grid) if grid > 1 else np.array([0.5])
    return [np.array(u, float) for u in itertools.product(axis, repeat=len(parameters))]


def fit(parameters: Sequence[Parameter], rows: Sequence[Row], model: Model, *,
        sigma: dict[str, float] | None = None, grid: int | None = None,
        refine: int | None = None, step: float | None = None,
        on_batch: Callable[[str, int, int], None] | None = None) -> Fit:
    """Fit ``parameters`` to ``rows`` by the coarse grid and the local refinement of the
    module doc. ``grid``: values per parameter (default 5 for one parameter, 3 for more);
    ``refine``: at most this many points in the refinement (default 4·(k + 1), 0: the grid
    only); ``step``: the finite-difference step in scaled units (default half the grid
    spacing, 0.25 for a grid of one). ``on_batch(stage, points, evaluated so far)`` is called
    before each batch runs."""
    from scipy.optimize import least_squares

    params, rows = list(parameters), list(rows)
    if not params:
        raise SccDemError("nothing to fit")
    k = len(params)
    sigma = dict(DEFAULT_SIGMA if sigma is None else sigma)
    grid = (5 if k == 1 else 3) if grid is None else int(grid)
    refine = 4 * (k + 1) if refine is None else int(refine)
    if grid < 1 or refine < 0:
        raise SccDemError("--grid must be ≥ 1 and --refine ≥ 0")
    if step is None:
        step = 0.5 / (grid - 1) if grid > 1 else 0.25
    if not 0 < step <= 0.5:
        raise SccDemError(f"--step: {step:g} is out of range (expected 0 < step ≤ 0.5 of the "
                          f"bounds)")
    evaluations: list[Evaluation] = []
    cache: dict[tuple, Evaluation] = {}
    refined = 0

    def key_of(u) -> tuple:
        return tuple(round(float(x), 9) for x in u)   # trf nudges bounds by ~1e-10

    def evaluate(us: Sequence[np.ndarray], stage: str) -> list[Evaluation]:
        nonlocal refined
        fresh = []
        for u in us:
            kk = key_of(u)
            if kk not in cache and kk not in [key_of(f) for f in fresh]:
                fresh.append(np.clip(np.asarray(u, float), 0.0, 1.0))
        if stage == "refine":
            if refined + len(fresh) > refine:
                raise _Budget
            refined += len(fresh)
        if fresh:
            if on_batch is not None:
                on_batch(stage, len(fresh), len(evaluations))
            points = [{p.name: p.value(x) for p, x in zip(params, u)} for u in fresh]
            results = model(points, rows)
            for u, point, sims in zip(fresh, points, results):
                r = residual_vector(rows, sims, sigma)
                ev = Evaluation(len(evaluations), point, stage, list(sims), r,
                                0.5 * float(np.dot(r, r)))
                evaluations.append(ev)
                cache[key_of(u)] = ev
        return [cache[key_of(np.clip(np.asarray(u, float), 0.0, 1.0))] for u in us]

    grid_us = grid_points(params, grid)
    evaluate(grid_us, "grid")
    start = min((cache[key_of(u)] for u in grid_us), key=lambda e: e.cost)
    u0 = np.array([p.scaled(start.point[p.name]) for p in params])

    last_jac: list[np.ndarray] = []

    def fun(u):
        return np.asarray(evaluate([u], "refine")[0].residuals, float)

    def jac(u):
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        shifted, hs = [], []
        for j in range(k):
            h = step if u[j] + step <= 1.0 else -step        # stay inside the box
            e = u.copy()
            e[j] += h
            shifted.append(e)
            hs.append(h)
        f0, *fs = evaluate([u, *shifted], "refine")
        base = np.asarray(f0.residuals, float)
        J = np.column_stack([(np.asarray(f.residuals, float) - base) / h
                             for f, h in zip(fs, hs)])
        last_jac[:] = [J, u]
        return J

    message = "grid only (--refine 0)"
    if refine > 0:
        # the starting point is on the grid (already evaluated): it does not use the budget
        try:
            res = least_squares(fun, u0, jac=jac, bounds=(0.0, 1.0), method="trf",
                                x_scale=1.0, max_nfev=max(refine, 1), xtol=1e-3,
                                ftol=1e-4, gtol=1e-6)
            message = f"least_squares: {res.message}"
        except _Budget:
            message = f"refinement budget used up ({refine} points)"
    best = min(evaluations, key=lambda e: e.cost)
    std: dict[str, float | None] = {p.name: None for p in params}
    if last_jac:
        J, _ = last_jac
        JtJ = J.T @ J
        if np.linalg.matrix_rank(JtJ) == k and np.all(np.isfinite(JtJ)):
            cov = np.linalg.inv(JtJ)
            for j, p in enumerate(params):
                if cov[j, j] >= 0:
                    std[p.name] = float(math.sqrt(cov[j, j]) * (p.hi - p.lo))
    width = {p.name: p.hi - p.lo for p in params}
    at_bound = {p.name: (abs(best.point[p.name] - p.lo) <= 1e-9 * width[p.name]
                         or abs(best.point[p.name] - p.hi) <= 1e-9 * width[p.name])
                for p in params}
    settings = {"grid": grid, "refine": refine, "step": step, "penalty": PENALTY,
                "evaluated": len(evaluations), "grid_points": len(grid_us),
                "refine_points": refined}
    return Fit(params, rows, sigma, best, evaluations, std, at_bound, message, settings)


# ----------------------------------------------------------------------------- the model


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
        from . import sweep as sw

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


# ----------------------------------------------------------------------------- report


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
