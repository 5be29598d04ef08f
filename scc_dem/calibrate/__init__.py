"""Calibration: fit case coefficients to measured slump-flow (and V-funnel) results.

``sccdem calibrate CASE MEASURED.csv --fit paste.bond_alpha_1 --bounds paste.bond_alpha_1=5:60``
runs the model for the rows of a table of measurements (one mix or paste per row: its Cs, or
a case file, and the measured spread D, optionally the V-funnel time t_v) and searches the
bounded box of the chosen coefficients for the values whose simulated results come closest.
docs/calibrate.md has the method and the reasons; the steps, each a function:

1. :func:`read_measurements` reads the table into :class:`Row` objects (inputs: ``case``,
   ``flow_case``, ``characteristic_stress_pa`` or any ``section.key`` column; targets:
   ``spread_diameter_mm``, ``flow_time_s``), :func:`parse_parameters` the ``--fit`` and
   ``--bounds`` options into :class:`Parameter` objects (one parameter may set several keys
   at once: ``--fit paste.bond_alpha_0,paste.bond_alpha_1``).
2. :class:`SimulationModel` turns a batch of parameter points into runs — every point ×
   every row × every seed — and runs them all at once through the machinery of
   ``sccdem sweep`` (``sweep.run_variants``: this process, ``jobs`` local processes, or a
   Dask scheduler). Every run is validated when the model is built (at both ends of every
   bound), before anything runs.
3. :func:`fit` is the search. It sees the model only as a function
   ``model(points, rows) -> per point, per row, {target: simulated value or None}``, so it is
   tested with cheap stand-in functions (tests/test_calibrate.py), without simulations:

   - **coarse grid**: ``grid`` values per parameter, evenly spaced over the bounds (the
     full product), all in one batch — the simulator is noisy (a slump run is chaotic: a
     small change of a coefficient moves D by ~10–20 mm at random), so a global look over
     the box comes first and is embarrassingly parallel;
   - **local refinement** from the best grid point with ``scipy.optimize.least_squares``
     (trust-region reflective, bounds as box constraints, parameters scaled to [0, 1]),
     its Jacobian by forward differences with a step of ``step`` (default half the grid
     spacing) — large against the simulator's roughness, where a default step of ~1e-8
     would measure only noise — all k + 1 points of a Jacobian in one batch;
   - the answer is the best point evaluated in either stage (a noisy refinement may end
     on a worse point than one it visited).

   Residuals are (simulated − measured)/σ per row and target (σ: ``DEFAULT_SIGMA`` or
   ``--sigma``); a run that failed, a V-funnel that blocked (no t_v) or a t_v that never
   came counts as ``PENALTY`` σ. The standard error of each fitted value is
   √diag((JᵀJ)⁻¹) from the last Jacobian (σ-scaled residuals: the measurement scatter σ
   propagated), None without one.
4. :func:`write_csv`, :func:`write_json`, :func:`plot_fit` write the report: the fit, the
   residual of every row, every point evaluated; measured and simulated D (and t_v)
   against Cs.

Modules: ``inputs.py`` (step 1 and the constants), ``model.py`` (2), ``search.py`` (3),
``report.py`` (4).
"""
from .inputs import (CASE_COLUMN, CS_COLUMN, CS_KEY, DEFAULT_SIGMA, FLOW_CASE_COLUMN,
                     LABEL_COLUMN, PENALTY, SEED_KEY, TARGETS, Parameter, Row,
                     parse_parameters, parse_sigmas, read_measurements)
from .model import RUN_DEFAULTS, SimulationModel
from .report import plot_fit, row_table, to_json, write_csv, write_json
from .search import Evaluation, Fit, Model, fit, grid_points, residual_vector

__all__ = ["CASE_COLUMN", "CS_COLUMN", "CS_KEY", "DEFAULT_SIGMA", "FLOW_CASE_COLUMN",
           "LABEL_COLUMN", "PENALTY", "SEED_KEY", "TARGETS", "Parameter", "Row",
           "parse_parameters", "parse_sigmas", "read_measurements", "RUN_DEFAULTS",
           "SimulationModel", "plot_fit", "row_table", "to_json", "write_csv", "write_json",
           "Evaluation", "Fit", "Model", "fit", "grid_points", "residual_vector"]
