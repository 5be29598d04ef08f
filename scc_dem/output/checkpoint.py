"""Checkpoint files: a running simulation's whole state, to resume it bit-identically.

One HDF5 file per run, ``NAME.checkpoint.h5`` beside the run file, replaced atomically at
each checkpoint (written as ``NAME.checkpoint.h5.tmp``, then moved), so a kill at any
moment leaves the previous checkpoint or the new one, never half of one. Layout::

    /                   attrs: sccdem_checkpoint (format version), creator_version,
                        case_json (the resolved case), step, time (s), plus the engine's
                        scalars (see Simulation.checkpoint_state)
    /engine/<group>/<name>   the engine's arrays (state/, pairs/, walls/, observers/)
    /scene              attr json: the scene's own state (schedule, monitors, RNG, counts)
    /run_file           attrs: how many frames and observable samples the run file held

The engine half (``Simulation.checkpoint_state``/``restore_state``) holds every array the
future of the run depends on; the scene half is whatever JSON the scene gives.
"""
from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from scc_dem.errors import SccDemError

CHECKPOINT_VERSION = 1


def checkpoint_path(run_path: str | Path) -> Path:
    """Where the checkpoint of run file ``NAME.h5`` goes: ``NAME.checkpoint.h5``."""
    run_path = Path(run_path)
    return run_path.with_name(f"{run_path.stem}.checkpoint{run_path.suffix or '.h5'}")


def write_checkpoint(path: str | Path, engine: Mapping[str, Any], *,
                     scene: Mapping[str, Any] | None = None,
                     run_file: Mapping[str, int] | None = None,
                     case_json: str = "", creator_version: str = "") -> Path:
    """Write a checkpoint atomically. ``engine`` is ``Simulation.checkpoint_state()``: names
    with a '/' are arrays, the others scalars. ``scene``: JSON-able scene state. ``run_file``:
    counts (frames, samples per observable) to cut the run file back to on resume."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(tmp, "w") as f:
        f.attrs["sccdem_checkpoint"] = CHECKPOINT_VERSION
        f.attrs["creator_version"] = str(creator_version)
        f.attrs["case_json"] = case_json
        g = f.create_group("engine")
        for key, value in engine.items():
            if "/" in key:
                g.create_dataset(key, data=np.asarray(value))
            else:
                f.attrs[key] = value
        f.attrs["time"] = float(engine["step"]) * float(engine["dt"])
        f.create_group("scene").attrs["json"] = json.dumps(scene or {})
        rf = f.create_group("run_file")
        for key, value in (run_file or {}).items():
            rf.attrs[key] = int(value)
    os.replace(tmp, path)
    return path


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint: {"engine": dict for Simulation.restore_state, "scene": dict,
    "run_file": dict of counts, "case_json": str, "step": int, "time": float}."""
    path = Path(path)
    if not path.is_file():
        raise SccDemError(f"{path}: no checkpoint to resume from")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise SccDemError(f"{path}: not a readable checkpoint ({err})") from None
    with f:
        if "sccdem_checkpoint" not in f.attrs:
            raise SccDemError(f"{path}: not an sccdem checkpoint")
        engine: dict[str, Any] = {}

        def take(name, obj):
            if isinstance(obj, h5py.Dataset):
                engine[name] = obj[()]
        f["engine"].visititems(take)
        skip = {"sccdem_checkpoint", "creator_version", "case_json", "time"}
        for key, value in f.attrs.items():
            if key not in skip:
                engine[key] = value.item() if isinstance(value, np.generic) else value
        return {
            "engine": engine,
            "scene": json.loads(f["scene"].attrs["json"]),
            "run_file": {k: int(v) for k, v in f["run_file"].attrs.items()},
            "case_json": str(f.attrs["case_json"]),
            "step": int(engine["step"]),
            "time": float(f.attrs["time"]),
        }


def read_checkpoint_header(path: str | Path) -> dict[str, Any]:
    """A checkpoint's small parts, without its arrays: {"scene", "run_file", "time"} (what
    a resume needs to know before it starts: the phase, the frames the run file held);
    SccDemError when the file is not a readable checkpoint."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if "sccdem_checkpoint" not in f.attrs:
                raise SccDemError(f"{path}: not an sccdem checkpoint")
            return {"scene": json.loads(f["scene"].attrs["json"]),
                    "run_file": {k: int(v) for k, v in f["run_file"].attrs.items()},
                    "time": float(f.attrs["time"])}
    except (OSError, KeyError, ValueError) as err:
        raise SccDemError(f"{path}: not a readable checkpoint ({err})") from None
