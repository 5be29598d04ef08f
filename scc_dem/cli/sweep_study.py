"""``sccdem sweep`` and ``sccdem study``: a case run for every combination of listed values
into one CSV, and a ladder of settings (× seeds) compared with the finest for error
against cost. Both run their variants through ``scc_dem.sweep.run_variants``."""
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import EXIT_FAILED, EXIT_INTERRUPTED, SccDemError
from . import (JobsOption, SchedulerOption, SetOption, app, format_value, print_json, print_table,
               user_errors)

# ----------------------------------------------------------------------------- sweep

SWEEP_SUMMARY = ("relative_spread", "relative_slump", "spread_diameter_mm", "slump_mm",
                 "t500_s", "flow_time_s", "vf_class", "mean_height_m", "kinetic_energy_j",
                 "ended_by", "wall_time_s")


def _progress(command: str):
    """The progress callback of ``sweep`` or ``study``: one stderr line per finished variant
    (an interrupted one says so, a failed one says why, its further lines indented below)."""
    def report(outcome, done: int, total: int) -> None:
        head = f"{command} [{done}/{total}] {outcome.variant.name}: "
        if outcome.ok:
            if outcome.result.get("reused"):
                typer.echo(f"{head}reused ({outcome.result.get('ended_by', 'done')}, "
                           f"{outcome.result['reused']})", err=True)
                return
            typer.echo(f"{head}ok ({outcome.result.get('ended_by', 'done')}, "
                       f"{outcome.wall_time_s:.1f} s)", err=True)
            return
        first, *rest = outcome.error.splitlines() or [""]
        typer.echo(f"{head}{'' if first.startswith('interrupted') else 'failed: '}{first}",
                   err=True)
        for line in rest:
            typer.echo(f"    {line}", err=True)
    return report


ReuseOption = Annotated[bool, typer.Option(
    "--reuse", help="Read the runs already finished in the output directory (the same case, "
                    "or nothing runs) instead of running them again, and continue those "
                    "that left a checkpoint (docs/sweeps.md).")]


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
    reuse: ReuseOption = False,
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
    on_done = None if quiet else _progress("sweep")
    try:
        outcomes = sw.run_variants(plan.variants, jobs=jobs or 1, scheduler=scheduler,
                                   on_done=on_done, reuse=reuse)
    except sw.SweepInterrupted as stop:
        csv_file = sw.write_csv(plan, sw.with_unfinished(plan.variants, stop.outcomes),
                                csv_path)
        typer.echo(f"sweep {plan.source}: interrupted ({stop.signal_name}): "
                   f"{sw.interrupted_summary(stop.outcomes)}; the finished variants' rows are "
                   f"in {csv_file}, their run files stay", err=True)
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
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
    csv: Annotated[Optional[Path], typer.Option(
        "--csv", metavar="FILE", show_default=False,
        help="The per-setting table (default: OUTPUT.DIRECTORY/NAME_study.csv; the JSON "
             "and the plot go beside it).")] = None,
    plot: Annotated[bool, typer.Option(
        "--plot/--no-plot", help="Plot |error| against wall time, log–log.")] = True,
    json_: Annotated[bool, typer.Option(
        "--json", help="Print the report as one JSON object on stdout.")] = False,
    reuse: ReuseOption = False,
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
                                   on_done=None if quiet else _progress("study"), reuse=reuse)
    except sw.SweepInterrupted as stop:
        runs_csv = sw.write_csv(plan.sweep, sw.with_unfinished(plan.sweep.variants,
                                                               stop.outcomes),
                                csv_path.with_name(csv_path.stem + "_runs.csv"))
        typer.echo(f"study {plan.sweep.source}: interrupted ({stop.signal_name}): runs "
                   f"{sw.interrupted_summary(stop.outcomes)}; the finished runs are in "
                   f"{runs_csv}, their run files stay; no report written", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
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
