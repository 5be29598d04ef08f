"""The V-funnel's run file: elements discharged from the funnel leave the simulation, but
every frame keeps all the elements the run started with."""
from __future__ import annotations

import numpy as np

from ...engine.reorder import inverse_permutation
from ..recording import Recorder


class FunnelRecorder(Recorder):
    """The Recorder, for a run whose elements leave the simulation: frames keep every
    element the run started with; one taken out stays where it was, at rest."""

    def __init__(self, case, sim, *args, **kwargs):
        super().__init__(case, sim, *args, **kwargs)
        # each live row's index in the frames (the rows in their tags' order when it began)
        tag = np.asarray(sim.element_tag)
        self.ids = inverse_permutation(np.argsort(tag, kind="stable"))
        self._last: dict[str, np.ndarray] = {}

    def _reordered(self, perm) -> None:
        # the engine re-sorted its rows (Simulation.reorder): each row's original index follows
        self.ids = self.ids[perm]

    def _frame(self, snap):
        arrays = {}
        for f in self.fields:
            live = np.array(snap.get(f))
            if f not in self._last:
                self._last[f] = np.zeros((self.writer.n_particles,) + live.shape[1:])
            self._last[f][self.ids] = live
            arrays[f] = self._last[f]
        self.writer.write_frame(snap.step, snap.time, arrays)

    def checkpoint_arrays(self) -> dict:
        return {"ids": self.ids, **{f"last/{k}": v for k, v in self._last.items()}}

    def load_checkpoint_arrays(self, arrays: dict) -> None:
        self.ids = np.asarray(arrays["ids"], np.int64)
        self._last = {k[5:]: np.array(v) for k, v in arrays.items() if k.startswith("last/")}

    def remove(self, sim, keep: np.ndarray) -> int:
        """Take the elements where ``keep`` is False out of ``sim``; later frames show them
        where they are now, with zero velocity (and force)."""
        keep = np.asarray(keep, bool)
        gone = self.ids[~keep]
        snap = sim.snapshot()
        for f in self.fields:
            if f not in self._last:
                continue
            if f in ("position", "radius"):
                self._last[f][gone] = np.array(snap.get(f))[~keep]
            else:
                self._last[f][gone] = 0.0
        self.ids = self.ids[keep]
        return sim.remove_elements(keep)
