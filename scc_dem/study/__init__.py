"""Accuracy studies: what a cheaper setting costs in accuracy, measured.

``sccdem study CASE --vary simulation.time_step_safety=0.05,0.1,0.2 --seeds 3`` runs a
ladder of settings, each with several seeds, and reports per setting the wall time, the
particle-steps and the error of every headline result against the finest setting, with the
seed scatter beside it, so that an error below the scatter reads as such. docs/accuracy.md
has the method; the steps, each a function:

1. :func:`plan_study` builds the runs — every ladder setting × every seed — as a sweep
   (``sweep.plan_sweep``: every run validated before any starts, each with its own output
   name) and picks the reference: the finest setting (the smallest value of each ladder key,
   the largest for ``simulation.dimension``, or what ``--finest`` says), or, with
   ``extrapolate``, the Richardson extrapolate along one numeric key.
2. ``sweep.run_variants`` runs them (this process, local worker processes, or Dask).
3. :func:`summarise` groups the runs by setting: mean and seed standard deviation of each
   headline result, mean wall time and particle-steps, and the error against the
   reference, with its noise σ_e = √(σ²/n + σ_ref²/n_ref) (the standard error of the
   difference of two means over seeds); ``|error| ≤ 2σ_e`` is flagged "within scatter".
4. :func:`write_csv`, :func:`write_json`, :func:`plot_error_vs_cost` write the report.

Richardson extrapolation (:func:`richardson`): the model Q(h) = Q* + C·h^p, its order p
estimated from three levels (no assumed order), evaluated at the target level (h → 0 for a
time-step safety factor, h = 1 for ``coarse_grain``: the real grain size).
"""
from __future__ import annotations

from .plan import (EXTRAPOLATION_TARGETS, FINER_IS_LARGER, HEADLINES, SCATTER_FACTOR,
                   SEED_KEY, StudyPlan, _key, _number, plan_study)
from .report import (plot_error_vs_cost, setting_label, table_rows, to_json, write_csv,
                     write_json)
from .richardson import Richardson, _ratio, richardson
from .summary import (SettingRow, Study, _finite, _group_key, _mean_std, _reference,
                      run_wall_time, summarise)

__all__ = [
    "EXTRAPOLATION_TARGETS", "FINER_IS_LARGER", "HEADLINES", "SCATTER_FACTOR", "SEED_KEY",
    "Richardson", "SettingRow", "Study", "StudyPlan", "plan_study", "plot_error_vs_cost",
    "richardson", "run_wall_time", "setting_label", "summarise", "table_rows", "to_json", "write_csv",
    "write_json",
]
