"""Calibration input: the measurements table (:func:`read_measurements` → :class:`Row`), the
``--fit``/``--bounds`` options (:func:`parse_parameters` → :class:`Parameter`), ``--sigma``,
and the constants the other modules share. docs/calibrate.md describes the table."""
from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..case import parse_override
from ..errors import CaseError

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
