"""One run from a validated case: pick the scene, show progress, write the JSON result.

Kept apart from the CLI so that sweeps (local processes or a Dask cluster) call the same
function as ``sccdem run``.
"""
from __future__ import annotations

import json
import os

from . import _numba_cache
from .case import Case
from .output.hdf5 import to_jsonable
from .progress import RunProgress
from .scenes import scene_module
from .scenes.common import output_paths


def run_case(case: Case, quiet: bool = False, plots: bool | None = None) -> dict:
    """Run ``case`` and return its result object; writes the HDF5 run file, the XDMF file and
    (when ``output.json_file``) the JSON result beside it. Progress and log lines go to stderr
    unless ``quiet``."""
    scene = scene_module(case.test.kind)
    end = max(scene.end_time(case), 1e-9)
    with RunProgress(end, f"{case.test.kind} {case.output.name}", quiet=quiet) as bar:
        if _numba_cache.cache_is_cold():
            bar.log(f"compiling the simulation kernels once (about 1–3 min; later runs reuse "
                    f"them from {_numba_cache.cache_dir()})")
        def progress(sim):
            bar.update(sim.time, sim.step)
        result = scene.run(case, log=bar.log, progress=progress)
    paths = output_paths(case)
    if case.output.json_file:
        tmp = paths["json"].with_suffix(".json.tmp")
        tmp.write_text(json.dumps(to_jsonable(result), indent=2) + "\n")
        os.replace(tmp, paths["json"])
        result["json_file"] = str(paths["json"])
    if plots if plots is not None else case.output.plots:
        from .plots import plot_run
        files = plot_run(paths["h5"], paths["dir"], case.output.snapshot_times_s or None)
        result["plots"] = [str(f) for f in files]
    return result
