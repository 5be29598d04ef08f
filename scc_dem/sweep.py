"""Parameter sweeps: one case, several values of one or more keys, every combination run.

``sccdem sweep CASE --set paste.characteristic_stress_pa=11,22,29,37`` runs the case four
times. A ``--set`` whose value holds top-level commas is a list of values to sweep; several
such lists give their Cartesian product; a ``--set`` with one value applies to every
variant. Commas inside ``[…]``, ``{…}`` or quotes do not split, so a list-valued key sweeps
as ``--set mix.class_diameters_mm=[1.4,1.7],[2,4]`` and a string with a comma is quoted.

The steps, each a function so that other front ends (a notebook, a script) reuse them:

1. :func:`plan_sweep` splits the ``--set`` options, builds every variant and validates each
   variant's case — before anything runs. Every problem of every variant is collected into
   one ``CaseError`` (each line once), so a bad value in one variant stops the sweep with
   nothing run and nothing written. Each variant gets its own ``output.name``,
   ``<name>__<key>=<value>`` (the last part of the key; the whole key when two swept keys
   share it), so the run files of the variants do not collide.
2. :func:`run_variants` runs the variants — in this process (``jobs=1``), in ``jobs``
   local processes (``spawn`` context: a fresh interpreter per worker, no state inherited
   from the caller), or on a Dask distributed cluster (``scheduler=ADDRESS``; Dask is
   imported only then). Every path calls :func:`run_variant`, which calls
   ``runner.run_case`` — the function ``sccdem run`` calls — so a variant gives the same
   result whichever way it runs (the simulations are deterministic from the seed). A
   variant that fails with an ``SccDemError`` becomes an :class:`Outcome` with ``error``
   set and the others go on; when a local worker process dies (killed, out of memory),
   the variants not finished by then fail that way too. A bug (any other exception) still
   raises.
3. :func:`write_csv` writes one row per variant: the swept keys first, then every scalar
   result key, then ``name`` and ``error`` (empty when the variant ran).
   :func:`plot_sweep_if_useful` draws D/D0 and H_s/H0 against the swept value
   (``plots.plot_sweep``, the paper's Figs 9 and 10) when one numeric key is swept and the
   results have them.
"""
from __future__ import annotations

import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from .case import Case, load_case, parse_override
from .errors import CaseError, SccDemError

MAX_NAME_LENGTH = 150          # longer variant names fall back to <name>__v<index>
DASK_CONNECT_TIMEOUT_S = 10.0
SCALARS = (str, int, float, bool, type(None))
WORKER_DIED = ("its worker process ended before it finished (killed, out of memory, or a "
               "Python script that starts the sweep without an `if __name__ == '__main__':` "
               "guard); rerun it, with fewer --jobs if memory is short")


# ----------------------------------------------------------------------------- the plan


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


# ----------------------------------------------------------------------------- running


@dataclass(frozen=True)
class Outcome:
    """What one variant gave: its JSON-ready ``result`` object, or the ``error`` message of
    the SccDemError that stopped it; ``wall_time_s`` of the whole call."""

    variant: Variant
    result: dict | None
    error: str | None
    wall_time_s: float

    @property
    def ok(self) -> bool:
        return self.error is None


def run_variant(case: Case) -> tuple[dict | None, str | None, float]:
    """Run one variant's case: (JSON-ready result, None, wall s) or (None, message, wall s)
    when it stops with an SccDemError. Module-level so that worker processes and Dask
    workers can call it; any other exception (a bug) propagates."""
    from .results import to_jsonable
    from .runner import run_case
    t0 = time.perf_counter()
    try:
        result = run_case(case, quiet=True)
    except SccDemError as err:
        return None, str(err) or type(err).__name__, time.perf_counter() - t0
    return to_jsonable(result), None, time.perf_counter() - t0


def _limit_threads(threads: int) -> None:
    """Worker initializer: share the cores among the worker processes (Numba's threads)."""
    try:
        import numba
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    except (ImportError, ValueError):
        pass


OnDone = Callable[[Outcome, int, int], None]


def run_variants(variants: Sequence[Variant], jobs: int = 1, scheduler: Any = None,
                 on_done: OnDone | None = None) -> list[Outcome]:
    """Run ``variants`` and return their outcomes in variant order.

    ``jobs``: 1 runs them one after the other in this process; more runs them in that many
    worker processes (``spawn``), each with its share of the cores for Numba. ``scheduler``:
    a Dask scheduler address (``tcp://host:8786``) or a ``distributed.Client``; the variants
    then run on that cluster's workers (``jobs`` is not used). ``on_done(outcome, done,
    total)`` is called as each variant finishes, in the order they finish."""
    if jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    total = len(variants)
    outcomes: list[Outcome | None] = [None] * total
    done = 0

    def finish(i, payload):
        nonlocal done
        result, error, wall = payload
        outcomes[i] = Outcome(variants[i], result, error, wall)
        done += 1
        if on_done is not None:
            on_done(outcomes[i], done, total)

    if scheduler is not None:
        _run_dask(variants, scheduler, finish)
    elif jobs == 1 or total == 1:
        for i, v in enumerate(variants):
            finish(i, run_variant(v.case))
    else:
        workers = min(jobs, total)
        threads = max(1, (os.cpu_count() or 1) // workers)
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                   initializer=_limit_threads, initargs=(threads,))
        try:
            pending = {pool.submit(run_variant, v.case): i for i, v in enumerate(variants)}
            while pending:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in ready:
                    i = pending.pop(fut)
                    try:
                        payload = fut.result()
                    except BrokenProcessPool:
                        payload = (None, WORKER_DIED, 0.0)
                    finish(i, payload)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    return outcomes  # type: ignore[return-value]


def dask_client(scheduler: Any):
    """(client, owned): a ``distributed.Client`` for ``scheduler`` (an address, or a client
    used as is). SccDemError when Dask is not installed or the scheduler cannot be reached."""
    try:
        import distributed
    except ImportError:
        raise SccDemError(
            "--scheduler: running on a Dask cluster needs Dask's distributed package, an "
            "optional extra: pip install -e '.[distributed]' (or pip install "
            "'dask[distributed]')") from None
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        client = distributed.Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S,
                                    set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise SccDemError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                          f"({err})") from None
    return client, True


def _run_dask(variants: Sequence[Variant], scheduler: Any, finish) -> None:
    import uuid

    client, owned = dask_client(scheduler)
    from distributed import as_completed
    tag = uuid.uuid4().hex[:8]
    try:
        futures = {client.submit(run_variant, v.case, key=f"sccdem-{tag}-{v.index}-{v.name}",
                                 pure=False): i for i, v in enumerate(variants)}
        try:
            for fut in as_completed(futures, loop=client.loop):
                finish(futures[fut], fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        if owned:
            client.close()


# ----------------------------------------------------------------------------- results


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
    from .plots import plot_sweep
    return plot_sweep(rows(plan, outcomes), plan.keys[0], out_path)


def check_csv_path(path: Path) -> None:
    """Refuse, before anything runs, a CSV path that names a folder."""
    if path.is_dir():
        raise SccDemError(f"--csv {path}: is a folder (expected a file name)")
