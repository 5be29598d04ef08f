"""Errors a user can cause, and the exit codes of ``sccdem``. The CLI catches these:
message, exit code, no traceback.

Exit codes, defined here once (the CLI, its --help and the README use these):
0 = success; 1 = some variants of a sweep failed (the others finished);
2 = bad input (``SccDemError``, ``CaseError``, a refused time step, a bad command line,
an existing run file without --overwrite);
3 = a run stopped by a numerical-stability guard (``StabilityError``: NaN/Inf, runaway core
overlap or kinetic energy), so scripts can tell "fix the case" from "the numerics broke";
130 = interrupted (Ctrl-C / SIGINT or SIGTERM; 128 + 2, the shell's convention for SIGINT).
"""

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 3
EXIT_INTERRUPTED = 130


class SccDemError(Exception):
    """A problem with the user's input or request (bad case file, unstable forced step, ...).

    ``str(err)`` is the full message shown to the user; it may hold several lines when
    several problems were collected at once (one per line).
    """

    exit_code = EXIT_BAD_INPUT


class CaseError(SccDemError):
    """The case file (or a --set override) is invalid. ``problems`` lists every one found."""

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class SimulationError(SccDemError):
    """A run had to stop: instability (NaN, runaway overlap or energy) or a refused time step."""


class StabilityError(SimulationError):
    """A run stopped by a stability guard (NaN/Inf, core overlap beyond the bound, kinetic
    energy beyond what the system can release): exit code 3, distinct from bad input."""

    exit_code = EXIT_UNSTABLE


class RunInterrupted(KeyboardInterrupt):
    """A run stopped on request (SIGINT, SIGTERM) at a safe point: the run file is closed as
    incomplete. A KeyboardInterrupt, so code that cleans up after Ctrl-C does so here too."""

    exit_code = EXIT_INTERRUPTED
