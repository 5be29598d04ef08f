"""The record a scene package registers (``SCENE = Scene(...)`` in its ``__init__.py``)."""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Scene:
    """One test scene.

    ``kind``: its ``[test] kind``. ``keys``: its [test] keys (``case.schema.kind_keys``);
    ``spec``: the frozen dataclass they become (field ``kind`` first, then one field per
    key); ``check(values, checker)``: checks across its keys; ``resolve(values, context)``:
    derived defaults. ``case_check(case, checker)``: checks of the built case across
    sections (the mix, the coarse graining, the output against the test; imports no
    engine). ``entry``: the module with ``run(case, log=None, progress=None) ->
    result dict`` and ``end_time(case) -> s``, imported only when a run starts (it brings
    the engine and Numba).
    """

    kind: str
    keys: tuple
    spec: type
    entry: str
    check: Callable | None = None
    resolve: Callable | None = None
    case_check: Callable | None = None

    def _entry(self):
        return importlib.import_module(self.entry)

    def run(self, case, log=None, progress=None) -> dict:
        """Run ``case`` (validated, of this kind); returns the result object."""
        return self._entry().run(case, log=log, progress=progress)

    def end_time(self, case) -> float:
        """Simulated time the run reaches at the latest, s (for the progress bar)."""
        return self._entry().end_time(case)
