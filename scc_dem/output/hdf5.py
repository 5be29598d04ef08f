"""One HDF5 file per run, in a layout close to H5MD 1.1.

Layout (every quantity in SI units; ``unit`` attributes say which)::

    /                          attrs: complete (bool), kind, dimension, n_particles
    /h5md                      attrs: version = [1, 1], sccdem_schema = 1
    /h5md/creator              attrs: name = "sccdem", version
    /h5md/author               attrs: name
    /particles/all             attrs: paste_layer_thickness (m, when given)
    /particles/all/box         attrs: dimension, boundary = ["none"] * dimension
    /particles/all/box/{edges,lo,hi}       (dimension,) float64, m
    /particles/all/<constant>  (N,) float64: per-element constants (e.g. mass, radius)
    /particles/all/<field>/step   (frames,) int64         (shared by hard links)
    /particles/all/<field>/time   (frames,) float64, s    (shared by hard links)
    /particles/all/<field>/value  (frames, N[, k]) float64, chunked by one frame
    /observables/<name>/{step,time,value}  value (samples[, shape...]) float64
    /parameters/case_given     attr json (the case as given) + browsable groups/attrs
    /parameters/case_resolved  attr json (the case as resolved) + browsable groups/attrs
    /results                   attr json (every non-array result) + one attr per key;
                               array results as datasets

Everything is float64: positions need it (a 1 m floor resolved to 1e-7 of a grain),
and one dtype everywhere keeps readers and the XDMF description simple.

Writing is safe against interruptions and can be watched:

- Atomic: the file is written as ``NAME.partial.h5`` and moved onto ``NAME.h5`` only by a
  normal close, so ``NAME.h5`` is always a finished run. A run closed early keeps the
  partial file, with ``complete = False`` and ``stopped`` saying why.
- SWMR (HDF5's single-writer/multiple-reader mode, ``libver="latest"``): while the run goes
  on, other processes open the partial file with ``h5py.File(path, "r", swmr=True)`` (not
  "unable to lock file"). Every frame and observable batch is flushed, so a killed process
  (SIGKILL, power cut) leaves a file holding everything flushed before; since it was never
  closed it stays marked as open for writing, and is opened with ``swmr=True`` too (as
  :func:`open_run_file` does) or after ``h5clear -s FILE``. New objects cannot be created in
  SWMR mode: the writer leaves it for a moment (close, reopen) to add an observable, and for
  the results and the final attributes.

The names and shapes of the layout live in ``output/layout.py``, reading (``read_run``,
``open_run_file``) in ``output/reader.py``; both are re-exported here.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from scc_dem.errors import StabilityError
from scc_dem.output.layout import (FIELDS, H5MD_VERSION, KNOWN_UNITS, NOT_CLOSED,  # noqa: F401
                                   SCHEMA_VERSION, field_shape, partial_path)
from scc_dem.output.reader import _read_run, _read_series, open_run_file, read_run  # noqa: F401
from scc_dem.results import to_jsonable  # the result object's JSON form


def _dumps(obj: Any) -> str:
    return json.dumps(to_jsonable(obj), allow_nan=False, sort_keys=False)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _write_tree(group: h5py.Group, mapping: Mapping[str, Any]) -> None:
    """Mirror a nested mapping as groups (sub-mappings) and attributes (leaves) so that
    the case can be browsed with h5py or HDFView. The ``json`` attribute beside it is
    the authoritative copy: None is left out here, odd lists are stored as JSON text."""
    for key, value in mapping.items():
        name = str(key).replace("/", "_") or "_"
        if value is None:
            continue
        if isinstance(value, Mapping):
            _write_tree(group.create_group(name), value)
        elif isinstance(value, (bool, np.bool_, str)) or _is_number(value):
            group.attrs[name] = value
        elif isinstance(value, (list, tuple)) and value and all(isinstance(v, Mapping) for v in value):
            sub = group.create_group(name)
            for i, item in enumerate(value):
                _write_tree(sub.create_group(str(i)), item)
        elif isinstance(value, (list, tuple, np.ndarray)) and all(_is_number(v) for v in np.ravel(np.asarray(value, dtype=object))):
            group.attrs[name] = np.asarray(value, dtype=np.float64)
        elif isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
            group.attrs[name] = np.array(value, dtype=h5py.string_dtype())
        else:
            group.attrs[name] = _dumps(value)


def _appendable(group: h5py.Group, name: str, shape: tuple[int, ...], dtype, unit: str | None, compression=None):
    chunks = (1, *shape) if shape else (1024,)
    ds = group.create_dataset(
        name, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype, chunks=chunks,
        compression=compression if shape else None,
    )
    if unit:
        ds.attrs["unit"] = unit
    return ds


def _append(ds: h5py.Dataset, value) -> None:
    n = ds.shape[0]
    ds.resize(n + 1, axis=0)
    ds[n] = value


def stop_reason(err: BaseException | None) -> str:
    """What the ``stopped`` attribute says of a run ended by ``err``."""
    if err is None:
        return "stopped early"
    first = (str(err).splitlines() or [""])[0]
    if isinstance(err, KeyboardInterrupt):
        return f"interrupted: {first}" if first else "interrupted"
    if isinstance(err, StabilityError):
        return first if first.startswith("unstable") else f"unstable: {first}"
    return f"error: {type(err).__name__}: {first}"


class RunWriter:
    """Writes one run's HDF5 file incrementally (layout in the module docstring).

    Parameters
    ----------
    path: the ``.h5`` file, written as :func:`partial_path` and moved onto ``path`` by
        ``close(complete=True)`` (``atomic=False``: written in place); an existing file is
        replaced (callers check first); parent folders are created.
    dimension: 2 (discs in the x–z plane, columns (x, z)) or 3 (columns (x, y, z)).
    n_particles: element count N (fixed for the run, at least 1).
    fields: which of :data:`FIELDS` to write each frame; nothing else is created.
    kind: the scene ("slump", "vfunnel", "settle", ...), stored as a root attribute.
    case_given, case_resolved: the case as the user wrote it and as resolved (JSON-able).
    box_lo, box_hi: (dimension,) corners of the domain, m.
    creator_version: sccdem's version.
    constants: optional per-element constants, name -> (N,) array (e.g. ``mass`` in kg,
        ``radius`` in m when the radius does not change); stored once as datasets.
    paste_layer_thickness: δ in m (the same for every element), stored as an attribute,
        so that readers get the outer radius R + δ.
    compression: h5py compression for the frame values (None, "gzip", "lzf").
    atomic: write under the partial name until a normal close (default True).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        dimension: int,
        n_particles: int,
        fields: Sequence[str],
        kind: str,
        case_given: Mapping[str, Any],
        case_resolved: Mapping[str, Any],
        box_lo,
        box_hi,
        creator_version: str,
        author: str = "sccdem",
        constants: Mapping[str, Any] | None = None,
        paste_layer_thickness: float | None = None,
        compression: str | None = None,
        atomic: bool = True,
    ):
        if dimension not in (2, 3):
            raise ValueError(f"dimension must be 2 or 3, got {dimension!r}")
        if int(n_particles) < 1:
            raise ValueError(f"n_particles must be at least 1, got {n_particles!r}")
        fields = list(fields)
        for name in fields:
            field_shape(name, 1, dimension)  # raises on an unknown name
        if len(set(fields)) != len(fields):
            raise ValueError(f"fields listed twice: {fields}")
        lo = np.asarray(box_lo, dtype=np.float64).reshape(-1)
        hi = np.asarray(box_hi, dtype=np.float64).reshape(-1)
        if lo.shape != (dimension,) or hi.shape != (dimension,):
            raise ValueError(f"box_lo and box_hi must have {dimension} components")

        self.path = Path(path)
        self.write_path = partial_path(self.path) if atomic else self.path
        self.dimension = int(dimension)
        self.n_particles = int(n_particles)
        self.fields = tuple(fields)
        self.frames_written = 0
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # no file lock: a reader that opens the file in one of the moments when the writer
        # is out of SWMR mode must not make the writer's reopen fail (readers use SWMR)
        f = self._file = h5py.File(self.write_path, "w", libver="latest", locking=False)
        try:
            f.attrs["complete"] = False
            f.attrs["stopped"] = NOT_CLOSED
            f.attrs["kind"] = str(kind)
            f.attrs["dimension"] = self.dimension
            f.attrs["n_particles"] = self.n_particles

            h5md = f.create_group("h5md")
            h5md.attrs["version"] = np.array(H5MD_VERSION, dtype=np.int32)
            h5md.attrs["sccdem_schema"] = SCHEMA_VERSION
            h5md.create_group("creator").attrs.update({"name": "sccdem", "version": str(creator_version)})
            h5md.create_group("author").attrs["name"] = str(author)

            part = f.create_group("particles/all")
            if paste_layer_thickness is not None:
                part.attrs["paste_layer_thickness"] = float(paste_layer_thickness)
            box = part.create_group("box")
            box.attrs["dimension"] = self.dimension
            box.attrs["boundary"] = np.array(["none"] * self.dimension, dtype=h5py.string_dtype())
            for name, value in (("edges", hi - lo), ("lo", lo), ("hi", hi)):
                box.create_dataset(name, data=value).attrs["unit"] = "m"

            for name, value in (constants or {}).items():
                if name in self.fields or name == "box":
                    raise ValueError(f"constant {name!r} clashes with a field or the box")
                arr = np.asarray(value, dtype=np.float64)
                if arr.shape[:1] != (self.n_particles,):
                    raise ValueError(f"constant {name!r} must have {self.n_particles} rows, got shape {arr.shape}")
                ds = part.create_dataset(name, data=arr)
                if name in KNOWN_UNITS:
                    ds.attrs["unit"] = KNOWN_UNITS[name]

            step = time_ = None
            for name in self.fields:
                g = part.create_group(name)
                if step is None:
                    step = _appendable(g, "step", (), np.int64, None)
                    time_ = _appendable(g, "time", (), np.float64, "s")
                else:  # H5MD allows step/time shared between elements through hard links
                    g["step"] = step
                    g["time"] = time_
                shape = field_shape(name, self.n_particles, self.dimension)
                _appendable(g, "value", shape, np.float64, FIELDS[name][0], compression)

            f.create_group("observables")
            params = f.create_group("parameters")
            for name, case in (("case_given", case_given), ("case_resolved", case_resolved)):
                g = params.create_group(name)
                g.attrs["json"] = _dumps(case)
                _write_tree(g, to_jsonable(case))
            f.flush()
            f.swmr_mode = True
        except BaseException:
            f.close()
            raise
        self._lookup()

    def _lookup(self) -> None:
        """(Re)take the handles of the frame datasets from the open file."""
        part = self._file["particles/all"]
        self._values = {name: part[f"{name}/value"] for name in self.fields}
        self._step = part[f"{self.fields[0]}/step"] if self.fields else None
        self._time = part[f"{self.fields[0]}/time"] if self.fields else None

    def _leave_swmr(self) -> h5py.File:
        """Close and reopen the file outside SWMR mode, to create objects or attributes."""
        if self._file.swmr_mode:
            self._file.close()
            try:
                self._file = h5py.File(self.write_path, "a", libver="latest", locking=False)
            except BaseException:
                self._closed = True      # nothing left to close; the error goes on
                raise
            self._lookup()
        return self._file

    def _enter_swmr(self) -> None:
        if not self._file.swmr_mode:
            self._file.flush()
            self._file.swmr_mode = True

    # ------------------------------------------------------------------ writing
    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path} is closed")

    def write_frame(self, step: int, time: float, arrays: Mapping[str, Any]) -> int:
        """Append one frame: ``arrays[name]`` for every requested field (shapes as in
        :func:`field_shape`; a 2D angular velocity may be given as (N,)). Extra keys are
        ignored; a missing field is an error and nothing is written. Returns the frame
        index. Flushes the file."""
        self._check_open()
        missing = [name for name in self.fields if name not in arrays]
        if missing:
            raise ValueError(f"write_frame: missing field(s) {', '.join(missing)}")
        ready = {}
        for name in self.fields:
            shape = field_shape(name, self.n_particles, self.dimension)
            arr = np.asarray(arrays[name], dtype=np.float64)
            if arr.shape != shape and arr.size == math.prod(shape) and FIELDS[name][1] == "rotation":
                arr = arr.reshape(shape)
            if arr.shape != shape:
                raise ValueError(f"write_frame: field {name!r} has shape {arr.shape}, expected {shape}")
            ready[name] = arr
        # values first, step/time last: a reader trusts len(step) frames
        for name, arr in ready.items():
            _append(self._values[name], arr)
        if self._step is not None:
            _append(self._step, int(step))
            _append(self._time, float(time))
        self._file.flush()
        self.frames_written += 1
        return self.frames_written - 1

    def write_observables(self, step: int, time: float, values: Mapping[str, Any],
                          units: Mapping[str, str] | None = None) -> None:
        """Append one sample of each named observable to ``/observables/<name>``.

        A value is a float or an array of fixed shape (the first sample fixes it); None
        is stored as NaN. Units come from ``units`` or :data:`KNOWN_UNITS`. Each
        observable keeps its own step/time, so observables may be sampled at different
        rates. Flushes the file."""
        self._check_open()
        units = dict(units or {})
        arrays = {}
        for name, value in values.items():
            if not name or "/" in name:
                raise ValueError(f"bad observable name {name!r}")
            arrays[name] = np.asarray(np.nan if value is None else value, dtype=np.float64)
        new = [name for name in arrays if name not in self._file["observables"]]
        if new:                     # objects cannot be created in SWMR mode
            root = self._leave_swmr()["observables"]
            for name in new:
                g = root.create_group(name)
                _appendable(g, "step", (), np.int64, None)
                _appendable(g, "time", (), np.float64, "s")
                _appendable(g, "value", arrays[name].shape, np.float64,
                            units.get(name, KNOWN_UNITS.get(name)))
            self._enter_swmr()
        root = self._file["observables"]
        for name, arr in arrays.items():
            g = root[name]
            if g["value"].shape[1:] != arr.shape:
                raise ValueError(f"observable {name!r} has shape {arr.shape}, first sample had {g['value'].shape[1:]}")
            _append(g["value"], arr)
            _append(g["step"], int(step))
            _append(g["time"], float(time))
        self._file.flush()

    def write_results(self, results: Mapping[str, Any]) -> None:
        """Store the result object under ``/results`` (replacing an earlier one).

        Arrays (numpy arrays, or lists of numbers with ndim ≥ 1) become datasets; every
        other value goes into the ``json`` attribute, and, unless it is None, into an
        attribute of its own (mappings and odd values as JSON text). Flushes the file."""
        self._check_open()
        if "json" in results:
            raise ValueError("'json' is reserved in /results")
        f = self._leave_swmr()      # the run is ending: no need to return to SWMR mode
        if "results" in f:
            del f["results"]
        g = f.create_group("results")
        scalars = {}
        for key, value in results.items():
            key = str(key)
            if isinstance(value, np.ndarray) or (
                isinstance(value, (list, tuple)) and value and all(_is_number(v) for v in np.ravel(np.asarray(value, dtype=object)))
            ):
                g.create_dataset(key, data=np.asarray(value, dtype=np.float64))
                continue
            scalars[key] = value
            if value is None:
                continue
            if isinstance(value, (bool, np.bool_, str)) or _is_number(value):
                g.attrs[key] = value
            else:
                g.attrs[key] = _dumps(value)
        g.attrs["json"] = _dumps(scalars)
        self._file.flush()

    def close(self, complete: bool = True, stopped: str | None = None) -> None:
        """Mark the file complete (or not) and close it; a complete file is then moved onto
        ``path``. ``stopped`` says why an incomplete run ended (the root attribute of that
        name); by default, when called while an exception is being handled, that exception
        ("interrupted", "unstable: …", "error: …"). Closing twice is harmless."""
        if self._closed:
            return
        f = self._leave_swmr()
        f.attrs["complete"] = bool(complete)
        f.attrs["stopped"] = "" if complete else (stopped or stop_reason(sys.exc_info()[1]))
        f.close()
        self._closed = True
        if complete and self.write_path != self.path:
            os.replace(self.write_path, self.path)

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(complete=exc_type is None, stopped=None if exc is None else stop_reason(exc))
