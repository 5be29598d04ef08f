"""Parameter sweeps: one case, several values of one or more keys, every combination run.

``sccdem sweep CASE --set paste.characteristic_stress_pa=11,22,29,37`` runs the case four
times. A ``--set`` whose value holds top-level commas is a list of values to sweep; several
such lists give their Cartesian product; a ``--set`` with one value applies to every
variant. Commas inside ``[…]``, ``{…}`` or quotes do not split, so a list-valued key sweeps
as ``--set mix.class_diameters_mm=[1.4,1.7],[2,4]`` and a string with a comma is quoted.

The steps, each a function so that other front ends (a notebook, a script, ``study``,
``calibrate``) reuse them — ``plan.py``, ``run.py``, ``report.py``, all importable from here:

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
   raises. SIGINT or SIGTERM stops the sweep (``SweepInterrupted``, with the outcomes so
   far): the runs under way stop with a checkpoint, none starts after, and the worker
   processes are stopped — none outlives the sweep (``run.py``'s docstring).
3. :func:`write_csv` writes one row per variant: the swept keys first, then every scalar
   result key, then ``name`` and ``error`` (empty when the variant ran).
   :func:`plot_sweep_if_useful` draws D/D0 and H_s/H0 against the swept value
   (``plots.plot_sweep``, the paper's Figs 9 and 10) when one numeric key is swept and the
   results have them.
"""
from .plan import (MAX_NAME_LENGTH, Axis, SweepPlan, Variant, parse_sets, plan_sweep,
                   split_values)
from .report import (SCALARS, _cell, check_csv_path, json_records, plot_sweep_if_useful,
                     result_columns, rows, write_csv)
from .run import (DASK_CONNECT_TIMEOUT_S, INTERRUPTED, NOT_STARTED, STOP_GRACE_S, WORKER_DIED,
                  Outcome, SweepInterrupted, dask_client, interrupted_summary, run_variant,
                  run_variants, stop_signals, with_unfinished)

__all__ = ["MAX_NAME_LENGTH", "Axis", "SweepPlan", "Variant", "parse_sets", "plan_sweep",
           "split_values", "SCALARS", "check_csv_path", "json_records", "plot_sweep_if_useful",
           "result_columns", "rows", "write_csv", "DASK_CONNECT_TIMEOUT_S", "INTERRUPTED",
           "NOT_STARTED", "STOP_GRACE_S", "WORKER_DIED", "Outcome", "SweepInterrupted",
           "dask_client", "interrupted_summary", "run_variant", "run_variants",
           "stop_signals", "with_unfinished"]
