"""The scene registry: ``[test] kind`` → the scene package that simulates it.

A scene is one package, ``scenes/<kind>/``: its key table (``keys.py``), its geometry, its
schedule (operations attached to the Simulation) and its measurements, and in its
``__init__.py`` one ``SCENE = Scene(...)`` record. Adding a scene is that package plus one
line below (docs/architecture.md). Importing this module, or a scene package, imports no
engine: the case loader reads the key tables without loading Numba; the engine comes with
``Scene.run``.
"""
from __future__ import annotations

import importlib

from ..errors import SccDemError
from .base import Scene

#: kind → the scene package (registry order is the order of docs/case-files.md).
SCENES = {
    "slump": "scc_dem.scenes.slump",
    "vfunnel": "scc_dem.scenes.vfunnel",
    "settle": "scc_dem.scenes.settle",
    "rheometer": "scc_dem.scenes.rheometer",
}


def scene(kind: str) -> Scene:
    """The registered scene of ``kind``."""
    if kind not in SCENES:
        raise SccDemError(f"test.kind: unknown scene '{kind}' (known: {', '.join(sorted(SCENES))})")
    return importlib.import_module(SCENES[kind]).SCENE


def run_scene(case, log=None, progress=None) -> dict:
    """Run the case's scene and return its result object (no progress bar, no JSON file:
    ``runner.run_case`` adds those)."""
    return scene(case.test.kind).run(case, log=log, progress=progress)

