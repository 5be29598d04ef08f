"""Reading a run file: closed, still being written (SWMR) or left by a killed writer
(``read_run``, ``open_run_file``; the layout: ``output.hdf5``)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from scc_dem.errors import SccDemError
from scc_dem.output.layout import FIELDS


def open_run_file(path: str | Path) -> h5py.File:
    """Open a run file for reading: a closed one, one still being written, or one left by a
    killed writer (both of those in SWMR mode). A file that is not HDF5 is an SccDemError."""
    try:
        return h5py.File(path, "r")
    except OSError as err:
        try:
            return h5py.File(path, "r", swmr=True)
        except OSError:
            raise SccDemError(f"{path}: not a readable HDF5 file ({err})") from None


def _read_series(g: h5py.Group, n: int | None = None) -> dict[str, np.ndarray]:
    n = min(g["step"].shape[0], g["time"].shape[0], g["value"].shape[0]) if n is None else n
    return {"step": g["step"][:n], "time": g["time"][:n], "value": g["value"][:n]}


def read_run(path: str | Path, attempts: int = 5) -> dict[str, Any]:
    """Read a run file (see ``_read_run``); one being written is read in SWMR mode, and
    when a read meets the writer between two of its states (it leaves SWMR mode for a
    moment to add an observable, and at the end), it is tried again ``attempts`` times."""
    for attempt in range(attempts):
        try:
            return _read_run(path)
        except (KeyError, TypeError, ValueError, OSError) as err:
            if attempt == attempts - 1:
                raise SccDemError(f"{path}: could not be read ({type(err).__name__}: {err}); "
                                  f"if a run is writing it, try again") from None
            time.sleep(0.05 * (attempt + 1))


def _read_run(path: str | Path) -> dict[str, Any]:
    """Read a run file written by :class:`RunWriter` (complete or interrupted).

    Returns a dict with: ``path``, ``complete`` (bool), ``kind``, ``dimension``,
    ``n_particles``, ``stopped`` (why an incomplete run ended; "" when complete), ``schema``, ``creator_version``, ``case_given``, ``case_resolved``
    and ``results`` (dicts; array results as numpy arrays), ``observables``
    (name -> {"step", "time", "value"} arrays), ``fields`` (names of the written
    frame fields), ``frame_steps`` and ``frame_times`` (arrays, one entry per complete
    frame), ``constants`` (name -> array), ``paste_layer_thickness`` (m or None),
    ``box_lo``, ``box_hi``, and ``frame(i)`` -> {field: array} which reopens the file
    (negative i counts from the end). A missing or foreign file is an SccDemError.
    """
    path = Path(path)
    if not path.is_file():
        raise SccDemError(f"{path}: no such run file")
    with open_run_file(path) as f:
        if "h5md" not in f or "sccdem_schema" not in f["h5md"].attrs:
            raise SccDemError(f"{path}: not an sccdem run file (no /h5md sccdem_schema)")
        part = f["particles/all"]
        fields = [k for k in part if isinstance(part[k], h5py.Group) and k in FIELDS]
        n_frames = min([part[k]["step"].shape[0] for k in fields] + [part[k]["value"].shape[0] for k in fields]) if fields else 0
        steps = part[fields[0]]["step"][:n_frames] if fields else np.zeros(0, np.int64)
        times = part[fields[0]]["time"][:n_frames] if fields else np.zeros(0)
        constants = {k: part[k][()] for k in part if isinstance(part[k], h5py.Dataset)}
        observables = {k: _read_series(g) for k, g in f.get("observables", {}).items()}
        results: dict[str, Any] = {}
        if "results" in f:
            results = json.loads(f["results"].attrs.get("json", "{}"))
            for k, ds in f["results"].items():
                results[k] = ds[()]

        def params(name):
            g = f.get(f"parameters/{name}")
            return json.loads(g.attrs["json"]) if g is not None and "json" in g.attrs else {}

        plt_ = part.attrs.get("paste_layer_thickness")
        info = {
            "path": path,
            "complete": bool(f.attrs.get("complete", False)),
            "stopped": str(f.attrs.get("stopped", "")),
            "kind": str(f.attrs.get("kind", "")),
            "dimension": int(f.attrs["dimension"]),
            "n_particles": int(f.attrs["n_particles"]),
            "schema": int(f["h5md"].attrs["sccdem_schema"]),
            "creator_version": str(f["h5md/creator"].attrs.get("version", "")),
            "case_given": params("case_given"),
            "case_resolved": params("case_resolved"),
            "results": results,
            "observables": observables,
            "fields": fields,
            "frame_steps": steps,
            "frame_times": times,
            "constants": constants,
            "paste_layer_thickness": None if plt_ is None else float(plt_),
            "box_lo": part["box/lo"][()],
            "box_hi": part["box/hi"][()],
        }

    def frame(i: int) -> dict[str, np.ndarray]:
        if not -n_frames <= i < n_frames:
            raise IndexError(f"frame {i} out of range: {path} has {n_frames} frames")
        i %= n_frames
        with open_run_file(path) as g:
            return {k: g[f"particles/all/{k}/value"][i] for k in fields}

    info["frame"] = frame
    return info
