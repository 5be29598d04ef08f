"""The ``sccdem`` command line: thin — parse, call, print.

Helpers for every command (``run``, ``sweep``, … add themselves here the same way):

- ``@user_errors`` on a command: an ``SccDemError`` prints its message to stderr, one line
  per problem, and exits with code 2 — no traceback. Bugs still raise.
- ``load_case_or_exit(path, overrides)``: the validated Case (errors as above).
- ``print_result_table(result, title)``, ``print_table(rows, columns, title)`` and
  ``print_json(obj)``: results as a rich table, or one JSON object on stdout.

User text goes into tables as ``rich.text.Text``, never as markup, so ``[brackets]`` in a
key or file name print as typed.
"""
import functools
import json
import shlex
from pathlib import Path
from typing import Annotated, Any, Iterable, Optional, Sequence

import numpy as np
import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from .. import __version__
from ..case import Case, KEYS, case_from_dict, load_case, parse_override
from ..errors import EXIT_FAILED, EXIT_INTERRUPTED, SccDemError
from ..mix import MixResult
from ..results import to_jsonable  # one JSON conversion for files and stdout

app = typer.Typer(
    name="sccdem",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
    rich_markup_mode="markdown",
)

# ----------------------------------------------------------------------------- helpers


def report_error(err: SccDemError) -> None:
    """Print ``err`` to stderr, one line per problem, without markup or traceback."""
    for line in str(err).splitlines() or [type(err).__name__]:
        typer.echo(line, err=True)


def user_errors(command):
    """Decorator for commands: SccDemError → message on stderr, exit code 2."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except SccDemError as err:
            report_error(err)
            raise typer.Exit(err.exit_code) from None

    return wrapper


def load_case_or_exit(path: Optional[Path], overrides: Sequence[str] = ()) -> Case:
    """The validated case of ``path`` (or of the defaults and ``overrides`` alone when
    ``path`` is None). Raises SccDemError; under ``@user_errors`` that exits with code 2."""
    if path is None:
        return case_from_dict({}, source="<options>", overrides=list(overrides))
    return load_case(path, list(overrides))


def print_json(obj: Any) -> None:
    """One JSON object on stdout (shell loops parse it)."""
    typer.echo(json.dumps(to_jsonable(obj), indent=2, ensure_ascii=False))


def format_value(value: Any) -> str:
    """A compact human form: 4 significant digits for floats, lists inline, None as —."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def print_table(rows: Iterable[Sequence[Any]], columns: Sequence[str], title: str = "") -> None:
    """A rich table on stdout; cells are shown as plain text (no markup)."""
    table = Table(title=Text(title) if title else None, title_justify="left")
    for name in columns:
        table.add_column(Text(name), overflow="fold")
    for row in rows:
        table.add_row(*(Text(c if isinstance(c, str) else format_value(c)) for c in row))
    Console().print(table)


def print_result_table(result: dict, title: str = "") -> None:
    """A two-column table of a flat result dict (nested dicts as dotted keys)."""
    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{prefix}{k}.")
            elif isinstance(v, list) and any(isinstance(e, (dict, list)) for e in v):
                # series of records (a flow curve, profiles): too long for a table
                yield f"{prefix}{k}", f"{len(v)} records (--json or the run file)"
            else:
                yield f"{prefix}{k}", v

    print_table(list(flat(result)), ("quantity", "value"), title)


# ----------------------------------------------------------------------------- version


def _print_version(value: bool):
    if value:
        typer.echo(f"sccdem {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option(
        "--version", callback=_print_version, is_eager=True,
        help="Print the version and exit.")] = False,
):
    """DEM simulation of fresh self-compacting concrete from its mix composition.

    A case file (TOML, docs/case-files.md) describes the mix, the paste, the test and the
    numerics; every command takes one, and --set section.key=value changes any key.

    Exit codes: 0 success; 1 some sweep variants failed; 2 bad input (case file, --set,
    command line, an existing run file without --overwrite); 3 a run stopped by a
    numerical-stability guard; 130 interrupted (Ctrl-C, SIGTERM).
    """


SetOption = Annotated[list[str], typer.Option(
    "--set", metavar="SECTION.KEY=VALUE",
    help="Override a case key (repeatable), e.g. --set paste.characteristic_stress_pa=29.")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object instead.")]


# ----------------------------------------------------------------------------- mix


def mix_rows(r: MixResult) -> list[tuple[str, str, str, str]]:
    """(quantity, symbol, value, unit) rows of the excess-paste characterization."""
    return [
        ("grading", "", r.grading, ""),
        ("aggregate volume fraction", "V_s", f"{100 * r.aggregate_fraction:.2f}", "%"),
        ("total paste volume fraction", "V_pt", f"{100 * r.total_paste_fraction:.2f}", "%"),
        ("packing density ρ_b/ρ_s", "ζ", f"{r.packing_density:.4f}", ""),
        ("void paste", "V_pv", f"{100 * r.void_paste_fraction:.2f}", "%"),
        ("excess paste", "V_pex", f"{100 * r.excess_paste_fraction:.2f}", "%"),
        ("paste-layer thickness", "δ_pex", f"{1e6 * r.paste_layer_thickness_m:.1f}", "µm"),
        ("grains per litre", "ΣN", f"{r.total_count_per_litre:.4g}", "1/L"),
        ("mean core diameter (by number)", "2R̄", f"{2e3 * r.mean_core_radius_m:.4f}", "mm"),
        (f"paste density ({r.paste_density_source})", "ρ_p",
         f"{r.paste_density_kg_m3 / 1e3:.4f}", "g/cm³"),
        ("mixture density", "ρ", f"{r.mixture_density_kg_m3:.1f}", "kg/m³"),
        ("element mass per core volume", "ρ_e", f"{r.element_density_kg_m3:.1f}", "kg/m³"),
    ]


def print_mix(r: MixResult, title: str) -> None:
    """The mix table, and the per-class counts when there are few classes."""
    print_table(mix_rows(r), ("quantity", "symbol", "value", "unit"), title)
    n = len(r.class_diameters_m)
    if n <= 16:
        rows = [(f"{1e3 * d:.4g}", f"{100 * f:.2f}", f"{1e-3 * c:.5g}")
                for d, f, c in zip(r.class_diameters_m, r.class_volume_fractions,
                                   r.class_counts_per_m3)]
        print_table(rows, ("diameter (mm)", "volume (%)", "grains per litre"),
                    "size classes")
    else:
        typer.echo(f"{n} size classes (bins); --json lists each one.")


MIX_OPTIONS = {  # option → (case key, metavar, help)
    "aggregate_min_mm": ("mix.aggregate_min_diameter_mm", "MM", "smallest grain diameter"),
    "aggregate_max_mm": ("mix.aggregate_max_diameter_mm", "MM", "largest grain diameter"),
    "grading": ("mix.grading", "KIND", "volume-uniform, number-uniform or classes"),
    "specific_density": ("mix.specific_density_g_cm3", "G_CM3",
                         "specific density of the aggregate ρ_s"),
    "bulk_density": ("mix.bulk_density_g_cm3", "G_CM3", "bulk density of the aggregate ρ_b"),
    "aggregate_fraction": ("mix.aggregate_volume_fraction", "FRACTION",
                           "aggregate volume fraction V_s"),
    "paste_fraction": ("mix.paste_volume_fraction", "FRACTION",
                       "total paste volume fraction V_pt"),
    "paste_density": ("paste.density_g_cm3", "G_CM3",
                      "paste density ρ_p (instead of the recipe's)"),
}


def _opt(name: str):
    key, metavar, help_ = MIX_OPTIONS[name]
    # str, not float: the value goes through the case validation like --set, so a bad one
    # gets the same one-line message naming the key.
    return Annotated[Optional[str], typer.Option(
        metavar=metavar, show_default=False, help=f"{help_[:1].upper()}{help_[1:]} ({key}).")]


@app.command("mix")
@user_errors
def mix_command(
    case: Annotated[Optional[Path], typer.Argument(
        help="Case file; without one, the defaults (the paper's mix A) and the options.",
        show_default=False)] = None,
    aggregate_min_mm: _opt("aggregate_min_mm") = None,
    aggregate_max_mm: _opt("aggregate_max_mm") = None,
    grading: _opt("grading") = None,
    specific_density: _opt("specific_density") = None,
    bulk_density: _opt("bulk_density") = None,
    aggregate_fraction: _opt("aggregate_fraction") = None,
    paste_fraction: _opt("paste_fraction") = None,
    paste_density: _opt("paste_density") = None,
    set_: SetOption = [],
    json_: JsonOption = False,
):
    """Excess-paste characterization of a mix (packing, paste layer, grain counts).

    Packing density, void and excess paste, grain count per size class and per litre,
    paste-layer thickness, paste and mixture density. The options override the case file's
    keys (short for --set); a case file is needed only for a classes grading or a recipe.
    """
    options = {"aggregate_min_mm": aggregate_min_mm, "aggregate_max_mm": aggregate_max_mm,
               "grading": grading, "specific_density": specific_density,
               "bulk_density": bulk_density, "aggregate_fraction": aggregate_fraction,
               "paste_fraction": paste_fraction, "paste_density": paste_density}
    overrides = [f"{MIX_OPTIONS[name][0]}={value}" for name, value in options.items()
                 if value is not None] + list(set_)
    c = load_case_or_exit(case, overrides)
    if json_:
        print_json({"case": c.source, **c.mix_result.to_dict()})
    else:
        print_mix(c.mix_result, f"excess paste — {c.source}")


# ----------------------------------------------------------------------------- check


def _origins(c: Case) -> dict[str, str]:
    """section.key → 'command line' or 'file' for the keys the user gave."""
    out = {}
    for section, table in c.given.items():
        if isinstance(table, dict):
            for name in table:
                out[f"{section}.{name}"] = "file"
    for text in c.overrides:
        keys, _ = parse_override(text)
        out[".".join(keys[:2])] = "command line"
    return out


@app.command("check")
@user_errors
def check_command(
    case: Annotated[Path, typer.Argument(help="Case file to validate.", show_default=False)],
    set_: SetOption = [],
    json_: JsonOption = False,
):
    """Validate a case file and print the resolved case, derived quantities included."""
    c = load_case_or_exit(case, set_)
    resolved = c.resolved()
    if json_:
        print_json(resolved)
        return
    origins = _origins(c)
    for section in KEYS:
        rows = []
        for name, value in resolved[section].items():
            unit = KEYS[section][name][0].unit
            if name == "recipe":
                value = ", ".join(f"{n} {v['volume_fraction']:g} @ {v['density_g_cm3']:g}"
                                  for n, v in value.items())
                unit = "fraction @ g/cm³"
            key = KEYS[section][name][0]
            origin = origins.get(f"{section}.{name}")
            if origin is None:
                origin = "derived" if key.default is None and value is not None else "default"
            rows.append((name, value if isinstance(value, str) else format_value(value),
                         unit, origin))
        print_table(rows, ("key", "value", "unit", "from"), f"[{section}]")
    print_mix(c.mix_result, f"derived — {c.source}")
    typer.echo(f"{c.source}: valid")


# ----------------------------------------------------------------------------- run, plot

QuietOption = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar or log lines.")]


@app.command("run")
@user_errors
def run_command(
    case: Annotated[Path, typer.Argument(help="Case file to run.", show_default=False)],
    set_: SetOption = [],
    json_: Annotated[bool, typer.Option("--json", help="Print only the result object, as JSON, on stdout.")] = False,
    quiet: QuietOption = False,
    plot: Annotated[Optional[bool], typer.Option("--plot/--no-plot", help="Draw the plots after the run (default: the case's output.plots).")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an existing run file of the same name (else: exit code 2, nothing written).")] = False,
    resume: Annotated[bool, typer.Option("--resume", help="Continue an interrupted or killed run from its last checkpoint (NAME.checkpoint.h5), to the result the uninterrupted run reaches.")] = False,
):
    """Run a case (slump flow, V-funnel, or the settle benchmark) and print its result.

    The run file is written as NAME.partial.h5 and becomes NAME.h5 when the run is
    complete. Exit codes: 0 done; 2 bad input, or NAME.h5 exists without --overwrite;
    3 stopped by a stability guard; 130 interrupted (Ctrl-C or SIGTERM stop at the end of
    the current chunk of steps; a second Ctrl-C at once). A stopped run leaves its
    NAME.partial.h5, readable, with the attribute `stopped` saying why, and a checkpoint
    NAME.checkpoint.h5 (output.checkpoint_interval_s, output.checkpoint_wall_interval_s,
    and on Ctrl-C): the same command with --resume continues it.
    """
    from ..output.checkpoint import checkpoint_path
    from ..output.hdf5 import partial_path
    from ..runner import output_paths, run_case
    if resume and overwrite:
        raise SccDemError("--resume and --overwrite exclude each other: --resume continues "
                          "the interrupted run, --overwrite starts it again")
    c = load_case_or_exit(case, set_)
    try:
        result = run_case(c, quiet=quiet or json_, plots=plot, overwrite=overwrite,
                          resume=resume)
    except KeyboardInterrupt as err:
        h5 = output_paths(c)["h5"]
        when = f" ({err})" if str(err) else ""
        again = ["sccdem", "run", str(case)] + [a for s in set_ for a in ("--set", s)]
        if checkpoint_path(h5).exists():
            todo = f"To continue: {shlex.join(again + ['--resume'])}"
        else:
            todo = f"No checkpoint yet; to start over: {shlex.join(again)}"
        if partial_path(h5).exists():
            kept = (f"what was written so far is in {partial_path(h5)} (readable, "
                    f"complete = False)")
        else:       # stopped while the scene filled its container: no run file yet
            kept = "nothing was written yet"
        typer.echo(f"{c.source}: interrupted{when}; {kept}. {todo}", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    if json_:
        print_json(result)
    else:
        print_result_table(result, f"{c.test.kind} — {c.source}")


@app.command("plot")
@user_errors
def plot_command(
    run_file: Annotated[Path, typer.Argument(help="Run file (.h5) written by sccdem run.", show_default=False)],
    out: Annotated[Optional[Path], typer.Option("--out", help="Folder for the PNG files (default: beside the run file).")] = None,
    at: Annotated[Optional[str], typer.Option("--at", help="Snapshot times in s, comma-separated (default: a few across the run).")] = None,
):
    """Draw a run's plots as PNG files: deposit profile, spread and height (or discharge)
    against time, and particle snapshots."""
    from ..plots import plot_run
    if not run_file.is_file():
        raise SccDemError(f"{run_file}: no such run file")
    times = None
    if at:
        try:
            times = [float(t) for t in at.split(",") if t.strip()]
        except ValueError:
            raise SccDemError(f"--at: expected comma-separated times in s, got '{at}'") from None
    try:
        files = plot_run(run_file, out, times)
    except OSError as err:
        raise SccDemError(f"{run_file}: cannot read the run file ({err})") from None
    for f in files:
        typer.echo(str(f))


# ----------------------------------------------------------------------------- sweep

SWEEP_SUMMARY = ("relative_spread", "relative_slump", "spread_diameter_mm", "slump_mm",
                 "t500_s", "flow_time_s", "vf_class", "mean_height_m", "kinetic_energy_j",
                 "ended_by", "wall_time_s")


def _sweep_progress(outcome, done: int, total: int) -> None:
    """One stderr line per finished variant; an error's further lines indented below."""
    head = f"sweep [{done}/{total}] {outcome.variant.name}: "
    if outcome.ok:
        typer.echo(f"{head}ok ({outcome.result.get('ended_by', 'done')}, "
                   f"{outcome.wall_time_s:.1f} s)", err=True)
    else:
        first, *rest = outcome.error.splitlines() or [""]
        typer.echo(f"{head}failed: {first}", err=True)
        for line in rest:
            typer.echo(f"    {line}", err=True)


@app.command("sweep")
@user_errors
def sweep_command(
    case: Annotated[Path, typer.Argument(help="Case file to sweep.", show_default=False)],
    set_: Annotated[list[str], typer.Option(
        "--set", metavar="SECTION.KEY=V1,V2,…",
        help="Values of a case key (repeatable): several comma-separated values are swept, "
             "several such options give every combination, one value applies to all "
             "variants. Commas inside [...] or quotes do not split.")] = [],
    jobs: Annotated[Optional[int], typer.Option(
        "--jobs", "-j", metavar="N", show_default=False,
        help="Run N variants at a time in local worker processes (default 1).")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", metavar="ADDRESS", show_default=False,
        help="Run the variants on a Dask distributed cluster, e.g. tcp://host:8786 "
             "(needs the extra: pip install -e '.[distributed]').")] = None,
    csv: Annotated[Optional[Path], typer.Option(
        "--csv", metavar="FILE", show_default=False,
        help="Where the table of results goes (default: OUTPUT.DIRECTORY/NAME_sweep.csv).")] = None,
    plot: Annotated[bool, typer.Option(
        "--plot/--no-plot",
        help="Plot D/D0 and H_s/H0 against the swept value beside the CSV (one key swept, "
             "slump results).")] = True,
    json_: Annotated[bool, typer.Option(
        "--json", help="Print a JSON list of the variants' results on stdout.")] = False,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress lines (failures are still reported).")] = False,
):
    """Run a case for every combination of the listed values, in parallel, into one CSV.

    e.g. `sccdem sweep cases/slump_small.toml --set paste.characteristic_stress_pa=11,22,29,37
    --jobs 4`. Every variant is validated before any runs; each writes its own run files
    (output name NAME__KEY=VALUE). A variant that fails is reported on stderr and in the
    CSV's error column, the others go on, and the sweep exits with code 1 at the end.
    docs/sweeps.md has the details and the shell-loop equivalent.
    """
    from .. import sweep as sw
    if jobs is not None and scheduler is not None:
        raise SccDemError("--jobs and --scheduler exclude each other: the cluster's workers "
                          "decide how many variants run at once")
    if jobs is not None and jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    plan = sw.plan_sweep(case, set_)
    csv_path = csv if csv is not None else plan.default_csv
    sw.check_csv_path(csv_path)
    if not quiet:
        where = f"on {scheduler}" if scheduler else f"{jobs or 1} at a time"
        typer.echo(f"sweep {plan.source}: {len(plan.variants)} variants of "
                   f"{', '.join(plan.keys)}, {where}", err=True)
    on_done = None if quiet else _sweep_progress
    try:
        outcomes = sw.run_variants(plan.variants, jobs=jobs or 1, scheduler=scheduler,
                                   on_done=on_done)
    except KeyboardInterrupt:
        typer.echo(f"sweep {plan.source}: interrupted; the run files of finished variants "
                   f"stay, no CSV written", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    written = [sw.write_csv(plan, outcomes, csv_path)]
    if plot:
        png = sw.plot_sweep_if_useful(plan, outcomes, csv_path.with_suffix(".png"))
        if png is not None:
            written.append(png)
    if json_:
        print_json(sw.json_records(outcomes))
    else:
        table_rows = sw.rows(plan, outcomes)
        shown = [k for k in SWEEP_SUMMARY if any(r.get(k) is not None for r in table_rows)]
        columns = plan.keys + shown + ["error"]
        print_table([[r.get(k) for k in columns] for r in table_rows], columns,
                    f"sweep — {plan.source}")
    if not quiet:
        for path in written:
            typer.echo(f"sweep: wrote {path}", err=True)
    failed = [o for o in outcomes if not o.ok]
    if failed:
        for o in failed:
            first = (o.error.splitlines() or [""])[0]
            typer.echo(f"sweep: {o.variant.name} failed: {first}", err=True)
        typer.echo(f"sweep: {len(failed)} of {len(outcomes)} variants failed", err=True)
        raise typer.Exit(EXIT_FAILED)


# ----------------------------------------------------------------------------- study


def _pm(mean, std) -> str:
    if mean is None:
        return "—"
    return format_value(mean) + (f" ± {std:.2g}" if std is not None else "")


def _rel(st: dict) -> str:
    if st["rel_error"] is None:
        return "—"
    text = f"{100 * st['rel_error']:+.2f} %"
    if st["within_scatter"] is True:
        text += " ≤2σ"
    return text


def _study_progress(outcome, done: int, total: int) -> None:
    head = f"study [{done}/{total}] {outcome.variant.name}: "
    if outcome.ok:
        typer.echo(f"{head}ok ({outcome.result.get('ended_by', 'done')}, "
                   f"{outcome.wall_time_s:.1f} s)", err=True)
    else:
        typer.echo(f"{head}failed: {(outcome.error.splitlines() or [''])[0]}", err=True)


@app.command("study")
@user_errors
def study_command(
    case: Annotated[Path, typer.Argument(help="Case file to study.", show_default=False)],
    vary: Annotated[list[str], typer.Option(
        "--vary", metavar="SECTION.KEY=V1,V2,…",
        help="A ladder of values of a case key (repeatable; several give every "
             "combination), e.g. simulation.time_step_safety=0.05,0.1,0.2, "
             "simulation.coarse_grain=2,4,8, simulation.seed=1,2,3.")] = [],
    seeds: Annotated[Optional[int], typer.Option(
        "--seeds", metavar="N", show_default=False,
        help="Run each setting with N seeds (the case's seed and the next N-1) for the seed "
             "scatter (default 1; or --vary simulation.seed=…).")] = None,
    set_: SetOption = [],
    finest: Annotated[list[str], typer.Option(
        "--finest", metavar="SECTION.KEY=VALUE",
        help="The finest value of a ladder key, where it is not the smallest (largest for "
             "simulation.dimension).")] = [],
    extrapolate: Annotated[Optional[str], typer.Option(
        "--extrapolate", metavar="SECTION.KEY[=TARGET]", show_default=False,
        help="Compare with the Richardson extrapolate along this numeric ladder key (≥ 3 "
             "levels, order estimated) to TARGET (default 0; 1 for coarse_grain) instead "
             "of the finest run.")] = None,
    jobs: Annotated[Optional[int], typer.Option(
        "--jobs", "-j", metavar="N", show_default=False,
        help="Run N runs at a time in local worker processes (default 1).")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", metavar="ADDRESS", show_default=False,
        help="Run on a Dask distributed cluster, as sccdem sweep does.")] = None,
    csv: Annotated[Optional[Path], typer.Option(
        "--csv", metavar="FILE", show_default=False,
        help="The per-setting table (default: OUTPUT.DIRECTORY/NAME_study.csv; the JSON "
             "and the plot go beside it).")] = None,
    plot: Annotated[bool, typer.Option(
        "--plot/--no-plot", help="Plot |error| against wall time, log–log.")] = True,
    json_: Annotated[bool, typer.Option(
        "--json", help="Print the report as one JSON object on stdout.")] = False,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress lines (failures are still reported).")] = False,
):
    """Error against cost: run a ladder of settings (× seeds) and compare each with the finest.

    e.g. `sccdem study cases/slump_small.toml --vary simulation.time_step_safety=0.05,0.1,0.2
    --seeds 3`. Per setting: wall time, particle-steps, and each headline result (slump:
    spread, slump, t500; V-funnel: flow time) as mean ± seed std with its error against the
    finest setting (or the Richardson extrapolate), flagged when within the seed scatter.
    Writes NAME_study.csv, .json, .png and the per-run NAME_study_runs.csv; exit code 1 when
    some runs failed. docs/accuracy.md has the method.
    """
    from .. import study as st
    from .. import sweep as sw
    if jobs is not None and scheduler is not None:
        raise SccDemError("--jobs and --scheduler exclude each other: the cluster's workers "
                          "decide how many runs go at once")
    if jobs is not None and jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    plan = st.plan_study(case, vary, set_, seeds, finest, extrapolate)
    csv_path = csv if csv is not None else plan.stem.with_suffix(".csv")
    sw.check_csv_path(csv_path)
    if not quiet:
        where = f"on {scheduler}" if scheduler else f"{jobs or 1} at a time"
        typer.echo(f"study {plan.sweep.source}: {len(plan.sweep.variants)} runs "
                   f"({len(plan.sweep.variants) // len(plan.seeds)} settings × "
                   f"{len(plan.seeds)} seeds), {where}", err=True)
    try:
        outcomes = sw.run_variants(plan.sweep.variants, jobs=jobs or 1, scheduler=scheduler,
                                   on_done=None if quiet else _study_progress)
    except KeyboardInterrupt:
        typer.echo(f"study {plan.sweep.source}: interrupted; the finished runs' files stay, "
                   f"no report written", err=True)
        raise typer.Exit(130) from None
    study = st.summarise(plan, outcomes)
    written = [st.write_csv(study, csv_path),
               st.write_json(study, csv_path.with_suffix(".json")),
               sw.write_csv(plan.sweep, outcomes,
                            csv_path.with_name(csv_path.stem + "_runs.csv"))]
    if plot:
        png = st.plot_error_vs_cost(study, csv_path.with_suffix(".png"))
        if png is not None:
            written.append(png)
    if json_:
        print_json(st.to_json(study))
    else:
        shown = [h for h in plan.headlines if any(r.stats[h]["mean"] is not None
                                                  for r in study.rows)]
        columns = [k.rsplit(".", 1)[-1] for k in plan.keys] + ["runs ok", "wall s",
                                                                "particle-steps"]
        for h in shown:
            columns += [h, "error"]
        table = []
        for r in study.rows:
            cells = [r.values[k] for k in plan.keys]
            cells += [f"{r.ok}/{r.runs}" + (" finest" if r.finest else ""), r.wall_time_s,
                      r.particle_steps]
            for h in shown:
                cells += [_pm(r.stats[h]["mean"], r.stats[h]["std"]), _rel(r.stats[h])]
            table.append(cells)
        print_table(table, columns, f"study — {plan.sweep.source}")
        typer.echo(study.reference["note"] + "; ≤2σ: the error is within twice its seed "
                   "noise σ_e, i.e. the seed scatter (docs/accuracy.md)")
    if not quiet:
        for path in written:
            typer.echo(f"study: wrote {path}", err=True)
    failed = [o for o in outcomes if not o.ok]
    if failed:
        typer.echo(f"study: {len(failed)} of {len(outcomes)} runs failed", err=True)
        raise typer.Exit(1)


# ----------------------------------------------------------------------------- calibrate


@app.command("calibrate")
@user_errors
def calibrate_command(
    case: Annotated[Path, typer.Argument(help="Base case file (slump; or V-funnel when only "
                                              "t_v is measured).", show_default=False)],
    data: Annotated[Path, typer.Argument(
        help="CSV of measurements: per row characteristic_stress_pa or case (a case file), "
             "and spread_diameter_mm and/or flow_time_s; optional flow_case, label and any "
             "section.key column.", show_default=False)],
    fit_: Annotated[list[str], typer.Option(
        "--fit", metavar="SECTION.KEY[,KEY2…]",
        help="A numeric case key to fit (repeatable); keys joined by commas share one value, "
             "e.g. --fit paste.bond_alpha_0,paste.bond_alpha_1.")] = [],
    bounds: Annotated[list[str], typer.Option(
        "--bounds", metavar="SECTION.KEY=LO:HI", help="The search box of each fitted key "
                                                      "(required for each --fit).")] = [],
    flow_case: Annotated[Optional[Path], typer.Option(
        "--flow-case", metavar="FILE", show_default=False,
        help="V-funnel case for the rows' flow_time_s (or a flow_case column).")] = None,
    set_: SetOption = [],
    grid: Annotated[Optional[int], typer.Option(
        "--grid", metavar="N", show_default=False,
        help="Grid values per fitted key, over its bounds (default 5 for one key, 3 for "
             "more; the full product runs first).")] = None,
    refine: Annotated[Optional[int], typer.Option(
        "--refine", metavar="N", show_default=False,
        help="At most N points in the least-squares refinement after the grid (default "
             "4·(keys + 1); 0: grid only).")] = None,
    step: Annotated[Optional[float], typer.Option(
        "--step", metavar="FRACTION", show_default=False,
        help="Finite-difference step as a fraction of each key's bounds (default half the "
             "grid spacing).")] = None,
    seeds: Annotated[int, typer.Option(
        "--seeds", metavar="N", help="Run every point with N seeds and fit their mean.")] = 1,
    sigma: Annotated[list[str], typer.Option(
        "--sigma", metavar="TARGET=VALUE",
        help="Measurement scatter that scales the residuals (default "
             "spread_diameter_mm=27, flow_time_s=1).")] = [],
    jobs: Annotated[Optional[int], typer.Option(
        "--jobs", "-j", metavar="N", show_default=False,
        help="Run N runs at a time in local worker processes (default 1).")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", metavar="ADDRESS", show_default=False,
        help="Run on a Dask distributed cluster, as sccdem sweep does.")] = None,
    out: Annotated[Optional[Path], typer.Option(
        "--out", metavar="STEM", show_default=False,
        help="Report files STEM.csv, .json, .png (default "
             "OUTPUT.DIRECTORY/NAME_calibrate).")] = None,
    plot: Annotated[bool, typer.Option("--plot/--no-plot",
                                       help="Plot measured and simulated D against Cs.")] = True,
    json_: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines.")] = False,
):
    """Fit case coefficients (or Cs) to measured spreads and V-funnel times.

    e.g. `sccdem calibrate cases/slump_small.toml measured.csv --fit paste.bond_alpha_1
    --bounds paste.bond_alpha_1=5:60 --jobs 2`. A coarse grid over the bounds, then a
    bounded least-squares refinement (scipy), every point's runs in parallel as sccdem
    sweep runs them. Prints the fit and the residual per row; writes NAME_calibrate.csv,
    .json and .png. Exit code 1 when some runs failed (their rows count as misses).
    docs/calibrate.md has the method.
    """
    from .. import calibrate as cal
    if jobs is not None and scheduler is not None:
        raise SccDemError("--jobs and --scheduler exclude each other: the cluster's workers "
                          "decide how many runs go at once")
    if jobs is not None and jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    params = cal.parse_parameters(fit_, bounds)
    sigmas = cal.parse_sigmas(sigma)
    rows = cal.read_measurements(data)
    failed: list[str] = []

    def on_done(outcome, done, total):
        if not outcome.ok:
            failed.append(f"{outcome.variant.name}: {(outcome.error.splitlines() or [''])[0]}")
            if not quiet:
                typer.echo(f"calibrate: {failed[-1]}", err=True)

    model = cal.SimulationModel(case, params, rows, flow_case=flow_case, sets=set_,
                                seeds=seeds, jobs=jobs or 1, scheduler=scheduler,
                                on_done=on_done)
    stem = out if out is not None else model.directory / f"{model.name}_calibrate"

    def on_batch(stage, points, so_far):
        if not quiet:
            runs = points * sum(len(r.measured) for r in rows) * seeds
            typer.echo(f"calibrate {stage}: {points} point{'s' if points > 1 else ''} "
                       f"({runs} runs; {so_far} points so far)", err=True)

    try:
        result = cal.fit(params, rows, model, sigma=sigmas, grid=grid, refine=refine,
                         step=step, on_batch=on_batch)
    except KeyboardInterrupt:
        typer.echo(f"calibrate {case}: interrupted; no report written", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    extra = {"case": str(case), "data": str(data), "seeds": list(model.seeds),
             "runs_directory": str(model.run_dir)}
    written = [cal.write_csv(result, stem.with_suffix(".csv"), model.row_cs),
               cal.write_json(result, stem.with_suffix(".json"), model.row_cs, **extra)]
    if plot:
        png = cal.plot_fit(result, stem.with_suffix(".png"), model.row_cs, title=case.name)
        if png is not None:
            written.append(png)
    if json_:
        print_json(cal.to_json(result, model.row_cs, **extra))
    else:
        print_table([[",".join(p.keys), result.best.point[p.name], result.std[p.name],
                      f"{p.lo:g} … {p.hi:g}", "at a bound" if result.at_bound[p.name] else ""]
                     for p in params], ["key", "fit", "std error", "bounds", ""],
                    f"calibrate — {case} against {data}")
        table = cal.row_table(result, model.row_cs)
        columns = ["row", "label", cal.CS_COLUMN]
        for t in cal.TARGETS:
            if any(f"{t}_measured" in d for d in table):
                columns += [f"{t}_measured", f"{t}_simulated", f"{t}_residual",
                            f"{t}_residual_sigma"]
        print_table([[d.get(c) for c in columns] for d in table], columns, "residuals per row")
        typer.echo(f"rms residual {result.rms:.3g} σ over {len(result.best.residuals)} "
                   f"measurements; {result.settings['evaluated']} points evaluated "
                   f"({result.settings['grid_points']} grid, "
                   f"{result.settings['refine_points']} refinement); {result.message}")
    if not quiet:
        for path in written:
            typer.echo(f"calibrate: wrote {path}", err=True)
    if failed:
        typer.echo(f"calibrate: {len(failed)} runs failed (their rows counted as "
                   f"{cal.PENALTY:g} σ misses)", err=True)
        raise typer.Exit(EXIT_FAILED)
