"""``sccdem run`` and ``sccdem plot``: one case run to its result, and a run file's plots.
The engine, the run-file writer and matplotlib are imported inside the commands."""
import shlex
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import EXIT_INTERRUPTED, SccDemError
from . import SetOption, app, load_case_or_exit, print_json, print_result_table, user_errors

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
        elif checkpoint_path(h5).exists():  # stopped in the prelude (the fill settling)
            kept = ("no run file yet (the scene was still preparing its sample; the "
                    f"checkpoint {checkpoint_path(h5)} holds it)")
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
