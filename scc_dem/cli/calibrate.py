"""``sccdem calibrate``: case coefficients (or Cs) fitted to measured spreads and V-funnel
times; the fitting is ``scc_dem.calibrate``, imported inside the command."""
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import EXIT_FAILED, EXIT_INTERRUPTED, SccDemError
from . import JobsOption, SchedulerOption, SetOption, app, print_json, print_table, user_errors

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
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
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
    from .. import sweep as sw
    if jobs is not None and scheduler is not None:
        raise SccDemError("--jobs and --scheduler exclude each other: the cluster's workers "
                          "decide how many runs go at once")
    if jobs is not None and jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    params = cal.parse_parameters(fit_, bounds)
    sigmas = cal.parse_sigmas(sigma)
    rows = cal.read_measurements(data)
    failed: list[str] = []
    finished = [0]

    def on_done(outcome, done, total):
        if outcome.error != sw.INTERRUPTED:
            finished[0] += 1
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
        with sw.stop_signals():      # SIGTERM between batches, too: the message, exit 130
            result = cal.fit(params, rows, model, sigma=sigmas, grid=grid, refine=refine,
                             step=step, on_batch=on_batch)
    except KeyboardInterrupt as err:
        signal_name = getattr(err, "signal_name", None) or str(err) or "SIGINT"
        typer.echo(f"calibrate {case}: interrupted ({signal_name}) after {finished[0]} runs "
                   f"(their run files stay in {model.run_dir}); no report written", err=True)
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
