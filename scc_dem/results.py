"""The result object of a run (DESIGN.md): the keys every scene's result has, and its JSON
form — one conversion for the JSON file, stdout (``--json``), the run file's provenance,
sweeps and studies. A scene adds its own keys after ``base_results``' (docs/scenes.md)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import __version__
from .paste.coefficients import resolve_paste_coefficients


def base_results(case, kind: str, sim, wall_time: float, ended_by: str, recorder,
                 seed: int) -> dict:
    """The keys every result object has (DESIGN.md), in a stable order. ``case``: the
    validated Case; ``sim``: the Simulation after the run; ``recorder``: the scene's
    ``scenes.recording.Recorder`` (None: no run file)."""
    steps = sim.step
    return {
        "case": case.source, "kind": kind, "dimension": case.simulation.dimension,
        "elements": int(sim.state.n), "steps": int(steps), "time_step_s": sim.dt,
        "critical_time_step_s": sim.time_step.critical, "simulated_time_s": sim.time,
        "wall_time_s": wall_time,
        "particle_steps_per_s": sim.state.n * steps / wall_time if wall_time > 0 else None,
        "ended_by": ended_by,
        "output": str(recorder.paths["h5"]) if recorder is not None else None,
        "seed": seed, "version": __version__,
        "contact_law": case.simulation.contact_law, "coarse_grain": case.simulation.coarse_grain,
        "threads": int(sim.threads),
        # the coefficients the law used, the case's or the law's defaults (paste/coefficients.py)
        "paste_coefficients": resolve_paste_coefficients(case).to_dict(),
    }


def to_jsonable(obj: Any) -> Any:
    """Convert ``obj`` to plain JSON types: numpy scalars and arrays, tuples, paths;
    non-finite floats become None (JSON has no NaN)."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    return str(obj)
