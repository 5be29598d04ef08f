"""The search (package doc, step 3): a coarse grid over the bounds, then a local refinement
with ``scipy.optimize.least_squares`` and a large finite-difference step; the model is any
function ``model(points, rows)``, so the search is tested without simulations."""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SccDemError
from .inputs import DEFAULT_SIGMA, PENALTY, TARGETS, Parameter, Row

#: ``model(points, rows)``: for each point (parameter name → value), for each row,
#: {target: simulated value or None, "error": message (only when a run failed)}.
Model = Callable[[Sequence[dict[str, float]], Sequence[Row]], list[list[dict[str, Any]]]]


@dataclass
class Evaluation:
    """One parameter point evaluated: its values, the stage ("grid" or "refine"), per row
    the simulated results, the residual vector (σ units) and cost = ½ Σ r²."""

    index: int
    point: dict[str, float]
    stage: str
    sims: list[dict[str, Any]]
    residuals: list[float]
    cost: float


@dataclass
class Fit:
    """The outcome of :func:`fit` (module doc). ``best``: the best point evaluated;
    ``std``: standard error per parameter (None without a usable Jacobian); ``at_bound``:
    parameters whose best value lies on a bound (the minimum may lie beyond); ``message``:
    how the refinement ended."""

    parameters: list[Parameter]
    rows: list[Row]
    sigma: dict[str, float]
    best: Evaluation
    evaluations: list[Evaluation]
    std: dict[str, float | None]
    at_bound: dict[str, bool]
    message: str
    settings: dict[str, Any]

    @property
    def values(self) -> dict[str, float]:
        return dict(self.best.point)

    @property
    def rms(self) -> float:
        """Root-mean-square residual at the best point, in σ."""
        r = self.best.residuals
        return math.sqrt(sum(x * x for x in r) / len(r)) if r else 0.0


def residual_vector(rows: Sequence[Row], sims: Sequence[dict[str, Any]],
                    sigma: dict[str, float]) -> list[float]:
    """(simulated − measured)/σ for every row and measured target, in row then TARGETS
    order; PENALTY where the simulation gave no value."""
    out = []
    for row, sim in zip(rows, sims):
        for target in TARGETS:
            if target not in row.measured:
                continue
            v = sim.get(target)
            if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
                out.append(PENALTY)
            else:
                out.append((float(v) - row.measured[target]) / sigma[target])
    return out


class _Budget(Exception):
    pass


def grid_points(parameters: Sequence[Parameter], grid: int) -> list[np.ndarray]:
    """The full product of ``grid`` evenly spaced scaled values per parameter (1 point: the
    middle), first parameter slowest."""
    axis = np.linspace(0.0, 1.0, grid) if grid > 1 else np.array([0.5])
    return [np.array(u, float) for u in itertools.product(axis, repeat=len(parameters))]


def fit(parameters: Sequence[Parameter], rows: Sequence[Row], model: Model, *,
        sigma: dict[str, float] | None = None, grid: int | None = None,
        refine: int | None = None, step: float | None = None,
        on_batch: Callable[[str, int, int], None] | None = None) -> Fit:
    """Fit ``parameters`` to ``rows`` by the coarse grid and the local refinement of the
    module doc. ``grid``: values per parameter (default 5 for one parameter, 3 for more);
    ``refine``: at most this many points in the refinement (default 4·(k + 1), 0: the grid
    only); ``step``: the finite-difference step in scaled units (default half the grid
    spacing, 0.25 for a grid of one). ``on_batch(stage, points, evaluated so far)`` is called
    before each batch runs."""
    from scipy.optimize import least_squares

    params, rows = list(parameters), list(rows)
    if not params:
        raise SccDemError("nothing to fit")
    k = len(params)
    sigma = dict(DEFAULT_SIGMA if sigma is None else sigma)
    grid = (5 if k == 1 else 3) if grid is None else int(grid)
    refine = 4 * (k + 1) if refine is None else int(refine)
    if grid < 1 or refine < 0:
        raise SccDemError("--grid must be ≥ 1 and --refine ≥ 0")
    if step is None:
        step = 0.5 / (grid - 1) if grid > 1 else 0.25
    if not 0 < step <= 0.5:
        raise SccDemError(f"--step: {step:g} is out of range (expected 0 < step ≤ 0.5 of the "
                          f"bounds)")
    evaluations: list[Evaluation] = []
    cache: dict[tuple, Evaluation] = {}
    refined = 0

    def key_of(u) -> tuple:
        return tuple(round(float(x), 9) for x in u)   # trf nudges bounds by ~1e-10

    def evaluate(us: Sequence[np.ndarray], stage: str) -> list[Evaluation]:
        nonlocal refined
        fresh = []
        for u in us:
            kk = key_of(u)
            if kk not in cache and kk not in [key_of(f) for f in fresh]:
                fresh.append(np.clip(np.asarray(u, float), 0.0, 1.0))
        if stage == "refine":
            if refined + len(fresh) > refine:
                raise _Budget
            refined += len(fresh)
        if fresh:
            if on_batch is not None:
                on_batch(stage, len(fresh), len(evaluations))
            points = [{p.name: p.value(x) for p, x in zip(params, u)} for u in fresh]
            results = model(points, rows)
            for u, point, sims in zip(fresh, points, results):
                r = residual_vector(rows, sims, sigma)
                ev = Evaluation(len(evaluations), point, stage, list(sims), r,
                                0.5 * float(np.dot(r, r)))
                evaluations.append(ev)
                cache[key_of(u)] = ev
        return [cache[key_of(np.clip(np.asarray(u, float), 0.0, 1.0))] for u in us]

    grid_us = grid_points(params, grid)
    evaluate(grid_us, "grid")
    start = min((cache[key_of(u)] for u in grid_us), key=lambda e: e.cost)
    u0 = np.array([p.scaled(start.point[p.name]) for p in params])

    last_jac: list[np.ndarray] = []

    def fun(u):
        return np.asarray(evaluate([u], "refine")[0].residuals, float)

    def jac(u):
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        shifted, hs = [], []
        for j in range(k):
            h = step if u[j] + step <= 1.0 else -step        # stay inside the box
            e = u.copy()
            e[j] += h
            shifted.append(e)
            hs.append(h)
        f0, *fs = evaluate([u, *shifted], "refine")
        base = np.asarray(f0.residuals, float)
        J = np.column_stack([(np.asarray(f.residuals, float) - base) / h
                             for f, h in zip(fs, hs)])
        last_jac[:] = [J, u]
        return J

    message = "grid only (--refine 0)"
    if refine > 0:
        # the starting point is on the grid (already evaluated): it does not use the budget
        try:
            res = least_squares(fun, u0, jac=jac, bounds=(0.0, 1.0), method="trf",
                                x_scale=1.0, max_nfev=max(refine, 1), xtol=1e-3,
                                ftol=1e-4, gtol=1e-6)
            message = f"least_squares: {res.message}"
        except _Budget:
            message = f"refinement budget used up ({refine} points)"
    best = min(evaluations, key=lambda e: e.cost)
    std: dict[str, float | None] = {p.name: None for p in params}
    if last_jac:
        J, _ = last_jac
        JtJ = J.T @ J
        if np.linalg.matrix_rank(JtJ) == k and np.all(np.isfinite(JtJ)):
            cov = np.linalg.inv(JtJ)
            for j, p in enumerate(params):
                if cov[j, j] >= 0:
                    std[p.name] = float(math.sqrt(cov[j, j]) * (p.hi - p.lo))
    width = {p.name: p.hi - p.lo for p in params}
    at_bound = {p.name: (abs(best.point[p.name] - p.lo) <= 1e-9 * width[p.name]
                         or abs(best.point[p.name] - p.hi) <= 1e-9 * width[p.name])
                for p in params}
    settings = {"grid": grid, "refine": refine, "step": step, "penalty": PENALTY,
                "evaluated": len(evaluations), "grid_points": len(grid_us),
                "refine_points": refined}
    return Fit(params, rows, sigma, best, evaluations, std, at_bound, message, settings)
