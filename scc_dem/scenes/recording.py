"""The run file of a scene: where its files go, and the ``Recorder`` that attaches the
HDF5 writer to a simulation (frames, observables, results; an interrupted run leaves a
readable file)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..case import Case
from ..engine import Simulation


def output_paths(case: Case) -> dict[str, Path]:
    out = Path(case.output.directory)
    stem = case.output.name
    return {"dir": out, "h5": out / f"{stem}.h5", "xdmf": out / f"{stem}.xdmf",
            "json": out / f"{stem}.json"}


class Recorder:
    """Attaches the run file's writer to a simulation: frames of the requested fields every
    ``output.frame_interval_s``, and the scene's observables every
    ``output.observable_interval_s`` (``observables(snapshot) -> dict``, always including
    the kinetic energy). Closes the file with the results; an interrupted run leaves the file
    readable with ``complete = False``."""

    def __init__(self, case: Case, sim: Simulation, kind: str, box_lo, box_hi,
                 observables: Callable | None = None):
        from ..output import RunWriter
        self.case = case
        self.paths = output_paths(case)
        self.paths["dir"].mkdir(parents=True, exist_ok=True)
        out = case.output
        self.fields = list(out.fields) if out.frame_interval_s > 0 else []
        st = sim.state
        first = self._order(sim.element_tag)
        self.writer = RunWriter(
            self.paths["h5"], dimension=st.dimension, n_particles=st.n, fields=self.fields,
            kind=kind, case_given=case.given, case_resolved=case.resolved(),
            box_lo=np.asarray(box_lo, float), box_hi=np.asarray(box_hi, float),
            creator_version=__version__, constants={"mass": st.mass if first is None else st.mass[first]},
            paste_layer_thickness=float(st.layer.max()) if st.n else 0.0)
        self._observables = observables
        sim.on_reorder(self._reordered)
        self.history: dict[str, list] = {"time": []}
        #: the outcome of the scene's prelude (``prelude.PreludeOutcome``), if it ran one:
        #: the checkpoints hold it, so that a resume skips the prelude
        self.prelude = None
        if self.fields:
            sim.attach(self._frame, every_s=out.frame_interval_s)
        sim.attach(self._observe, every_s=out.observable_interval_s)

    def _frame(self, snap):
        # in the order the elements were given (``Simulation.element_tag``): the engine's rows
        # move when it re-sorts them by cell, a frame's do not
        order = self._order(np.asarray(snap.get("element_tag")))
        arrays = {f: np.array(snap.get(f) if order is None else np.asarray(snap.get(f))[order])
                  for f in self.fields}
        self.writer.write_frame(snap.step, snap.time, arrays)

    @staticmethod
    def _order(tag: np.ndarray):
        """The rows in the order of their tags (None: already so)."""
        return None if _ascending(tag) else np.argsort(tag, kind="stable")

    def _reordered(self, perm) -> None:
        """After ``Simulation.reorder``: nothing to follow here (frames sort by the tags)."""

    def _observe(self, snap):
        values = {"kinetic_energy": snap.kinetic_energy}
        if self._observables is not None:
            values.update(self._observables(snap))
        self.writer.write_observables(snap.step, snap.time, values)
        self.history["time"].append(snap.time)
        for k, v in values.items():
            self.history.setdefault(k, []).append(v)

    def finish(self, results: dict, complete: bool = True) -> None:
        from ..output import write_xdmf
        self.writer.write_results(results)
        self.writer.close(complete=complete)
        if self.fields and "position" in self.fields:
            write_xdmf(self.paths["h5"], self.paths["xdmf"])

    def abort(self) -> None:
        self.writer.close(complete=False)

    def checkpoint_arrays(self) -> dict:
        """The recorder's own arrays a checkpoint keeps (name → array); none here."""
        return {}

    def load_checkpoint_arrays(self, arrays: dict) -> None:
        """Take back what ``checkpoint_arrays`` gave."""

    def run(self, sim: Simulation, progress=None, **until):
        """``sim.run(**until)`` with checkpoints (``checkpointing``), resumed from one when
        ``sccdem run --resume`` asked for it; on any exception (instability, Ctrl-C) the run
        file is closed as incomplete — readable — before the exception goes on. Returns
        (status, wall s; the runs before a resume included)."""
        first = sim.step

        def body(sim, checkpointing):
            u = until
            if "steps" in u:          # steps counts from the start of the run
                u = dict(u, steps=max(0, u["steps"] - (sim.step - first)))
            return sim.run(progress=checkpointing, **u)
        return self.run_protocol(sim, body, progress)

    def run_protocol(self, sim: Simulation, body, progress=None):
        """``body(sim, progress)`` — a scene's protocol of several ``sim.run`` calls, each
        given that ``progress`` — with checkpoints between chunks, and resumed from one
        when ``sccdem run --resume`` asked for it (the simulation's operations, the
        protocol's among them, get their state back first: the protocol goes on from the
        ``sim.run`` it was in). On any exception the run file is closed as incomplete
        before the exception goes on. Returns (what ``body`` returned, wall s; the runs
        before a resume included)."""
        from .checkpointing import RESUME, Checkpointer
        ck = Checkpointer(self, sim)
        try:
            resume = RESUME.get()
            if resume is not None:
                ck.resume(*resume)
            out = body(sim, ck.wrap(progress))
        except BaseException:
            self.abort()
            raise
        return out, ck.wall_time()


def _ascending(a: np.ndarray) -> bool:
    return a.shape[0] < 2 or bool(np.all(a[1:] > a[:-1]))
