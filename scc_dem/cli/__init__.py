"""The ``sccdem`` command line: thin — parse, call, print.

The package holds the typer ``app`` and the helpers every command uses; each command group
is a module of its own that adds its commands to ``app`` on import (imported at the end of
this file): ``mix_check`` (mix, check), ``run_plot`` (run, plot), ``sweep_study`` (sweep,
study), ``calibrate`` (calibrate). A command's heavy imports (Numba, h5py, matplotlib)
stay inside its function, so ``--version``, ``check`` and ``mix`` load none of them.

Helpers for every command (a new command module adds itself the same way):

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
from pathlib import Path
from typing import Annotated, Any, Iterable, Optional, Sequence

import numpy as np
import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from .. import __version__
from ..case import Case, case_from_dict, load_case
from ..errors import SccDemError
from ..results import to_jsonable  # noqa: F401 (one JSON conversion for files and stdout)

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
# where the runs of study and calibrate go (sweep words its own help for variants)
JobsOption = Annotated[Optional[int], typer.Option(
    "--jobs", "-j", metavar="N", show_default=False,
    help="Run N runs at a time in local worker processes (default 1).")]
SchedulerOption = Annotated[Optional[str], typer.Option(
    "--scheduler", metavar="ADDRESS", show_default=False,
    help="Run on a Dask distributed cluster, as sccdem sweep does.")]


# ----------------------------------------------------------------------------- commands
# Each module registers its commands on ``app`` when imported; the names are re-exported
# so that ``from scc_dem.cli import …`` finds them where it always did.

from .mix_check import (MIX_OPTIONS, check_command, mix_command, mix_rows,  # noqa: E402
                        print_mix)
from .run_plot import QuietOption, plot_command, run_command  # noqa: E402
from .sweep_study import SWEEP_SUMMARY, study_command, sweep_command  # noqa: E402
from .calibrate import calibrate_command  # noqa: E402
