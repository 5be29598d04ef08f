"""The plan of a study: every ladder setting × every seed as a validated sweep, the finest
setting and the extrapolation asked for (step 1 of the study, see ``scc_dem.study``)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import sweep as sw
from ..case import load_case, parse_override
from ..errors import CaseError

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
