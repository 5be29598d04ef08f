"""A sweep's plan: the ``--set`` options split into swept axes and fixed overrides, every
variant built and its case validated before anything runs (package docstring, step 1)."""
from __future__ import annotations

import itertools
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..case import Case, load_case, parse_override
from ..errors import CaseError

MAX_NAME_LENGTH = 150          # longer variant names fall back to <name>__v<index>


@dataclass(frozen=True)
class Axis:
    """One swept key: ``key`` (dotted, as normalised by ``parse_override``), each value as
    typed (``texts``, what goes back into the override) and as read (``values``)."""

    key: str
    texts: tuple[str, ...]
    values: tuple[Any, ...]


@dataclass(frozen=True)
class Variant:
    """One combination: its position in the product, its output name, the swept values
    (key → value) and its validated case (output.name already set to ``name``)."""

    index: int
    name: str
    values: dict[str, Any]
    case: Case = field(repr=False)


@dataclass(frozen=True)
class SweepPlan:
    """Every variant of a sweep, validated. ``fixed``: the one-value overrides applied to all;
    ``name`` and ``directory``: the case's output name and directory (the first variant's),
    which the default CSV path uses."""

    source: str
    axes: tuple[Axis, ...]
    fixed: tuple[str, ...]
    variants: tuple[Variant, ...]
    name: str
    directory: Path

    @property
    def keys(self) -> list[str]:
        """The swept keys, in the order given."""
        return [a.key for a in self.axes]

    @property
    def default_csv(self) -> Path:
        """``<output.directory>/<name>_sweep.csv``."""
        return self.directory / f"{self.name}_sweep.csv"


def split_values(raw: str) -> list[str]:
    """``"11, 22,29"`` → ``["11", "22", "29"]``: split at commas outside brackets, braces and
    quotes; each piece stripped. One piece means a single value."""
    pieces, start, depth, quote, escaped = [], 0, 0, None, False
    for i, ch in enumerate(raw):
        if quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth = max(depth - 1, 0)
        elif ch == "," and depth == 0:
            pieces.append(raw[start:i])
            start = i + 1
    pieces.append(raw[start:])
    return [p.strip() for p in pieces]


def parse_sets(sets: Sequence[str]) -> tuple[list[str], list[Axis], list[str]]:
    """Split ``--set`` options into (fixed overrides, swept axes, problems). A key swept twice,
    or swept and also given one value, is a problem (which would win is not obvious)."""
    fixed: list[str] = []
    axes: list[Axis] = []
    problems: list[str] = []
    fixed_keys: set[str] = set()
    for text in sets:
        name, sep, raw = text.partition("=")
        pieces = split_values(raw) if sep else [raw]
        if len(pieces) == 1:
            try:
                keys, _ = parse_override(text)
            except CaseError as err:
                problems += err.problems
                continue
            fixed.append(text)
            fixed_keys.add(".".join(keys))
            continue
        texts, values, key = [], [], None
        for piece in pieces:
            if not piece:
                problems.append(f"--set {text!r}: empty value in the list "
                                f"(expected section.key=V1,V2,…)")
                key = None
                break
            try:
                keys, value = parse_override(f"{name}={piece}")
            except CaseError as err:
                problems += err.problems
                key = None
                break
            key = ".".join(keys)
            texts.append(piece)
            values.append(value)
        if key is None:
            continue
        if any(a.key == key for a in axes):
            problems.append(f"--set {key}: swept twice; give all its values in one --set")
            continue
        axes.append(Axis(key, tuple(texts), tuple(values)))
    for a in axes:
        if a.key in fixed_keys:
            problems.append(f"--set {a.key}: given as a list and as a single value; "
                            f"keep one")
    return fixed, axes, problems


def _slug(text: str) -> str:
    """A file-name-safe form of a value: runs of other characters become '_'."""
    return re.sub(r"[^A-Za-z0-9._+=-]+", "_", text).strip("_") or "_"


def _labels(axes: Sequence[Axis]) -> list[str]:
    """The last part of each swept key, or the whole key where two share a last part."""
    last = [a.key.rsplit(".", 1)[-1] for a in axes]
    return [a.key if last.count(s) > 1 else s for a, s in zip(axes, last)]


def _variant_names(bases: Sequence[str], combos: Sequence[tuple[int, ...]],
                   axes: Sequence[Axis]) -> list[str]:
    labels = _labels(axes)
    width = len(str(len(combos)))
    names = []
    for index, (base, combo) in enumerate(zip(bases, combos)):
        parts = []
        for label, axis, i in zip(labels, axes, combo):
            value = axis.values[i]
            parts.append(f"{label}={_slug(value if isinstance(value, str) else axis.texts[i])}")
        name = "__".join([base, *parts])
        if len(name) > MAX_NAME_LENGTH:
            name = f"{base}__v{index + 1:0{width}d}"
        names.append(name)
    counts = {n: names.count(n) for n in names}
    return [f"{n}__v{i + 1:0{width}d}" if counts[n] > 1 else n for i, n in enumerate(names)]


def plan_sweep(case_path: str | Path, sets: Sequence[str]) -> SweepPlan:
    """Every variant of ``case_path`` under ``sets`` (``--set`` texts), each validated.

    Raises ``CaseError`` listing every problem of every variant (each line once) — a bad
    list, nothing to sweep, an invalid value in any variant — before anything runs."""
    fixed, axes, problems = parse_sets(sets)
    if not axes and not problems:
        problems.append("nothing to sweep: give at least one --set with several "
                        "comma-separated values, e.g. --set paste.characteristic_stress_pa=11,22")
    if problems:
        raise CaseError(problems)
    combos = list(itertools.product(*(range(len(a.values)) for a in axes)))
    overrides, cases = [], []
    for combo in combos:
        over = fixed + [f"{a.key}={a.texts[i]}" for a, i in zip(axes, combo)]
        try:
            cases.append(load_case(case_path, over))
        except CaseError as err:
            problems += err.problems
        overrides.append(over)
    if problems:
        raise CaseError(list(dict.fromkeys(problems)))
    names = _variant_names([c.output.name for c in cases], combos, axes)
    variants = []
    for index, (combo, over, name) in enumerate(zip(combos, overrides, names)):
        case = load_case(case_path, over + [f"output.name={json.dumps(name)}"])  # TOML string
        values = {a.key: a.values[i] for a, i in zip(axes, combo)}
        variants.append(Variant(index, name, values, case))
    first = cases[0]
    return SweepPlan(str(case_path), tuple(axes), tuple(fixed), tuple(variants),
                     first.output.name, Path(first.output.directory))
