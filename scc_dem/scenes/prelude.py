"""A scene's prelude: what it runs before its recorded run, in a Simulation of its own and
without a run file — the brim-full fill's settling and strike-off (``strike_off``), the
rheometer's settling and first consolidation — checkpointed and resumed like the run.
A prelude may go on in a new simulation (the strike-off's later passes: ``Prelude.switch``);
its loop state then says which, and a resume rebuilds that one from the checkpoint's
engine state (``Prelude.saved_engine``).

The prelude's checkpoints go to the run's ``NAME.checkpoint.h5``, at the run's intervals
(``output.checkpoint_interval_s``, ``checkpoint_wall_interval_s``, and on SIGINT/SIGTERM),
with the phase "prelude" in the scene state beside the engine's state, the operations
attached to the prelude's simulation and the prelude's own loop state (a dict of plain
values the scene keeps up to date: which ``sim.run`` it is in and up to when, the rest
watch's counters). ``sccdem run --resume`` from one: the scene builds the prelude's
simulation as for a new run (the fill is drawn again from the seed), attaches what was
attached at the checkpoint, ``Prelude.start`` loads the checkpoint into both, and the loop
goes on from the ``sim.run`` it was in — the same chunks as the uninterrupted run, so the
same result, bit for bit (same machine, build and thread count).

The prelude's outcome (``PreludeOutcome``: arrays and plain values, what the recorded run
starts from — the struck-off sample, the consolidated packing) is given to the scene's
``Recorder`` (``recorder.prelude``) and written into every checkpoint of the recorded run;
a resume from one of those takes the outcome from it (``Prelude.saved_outcome``) and skips
the prelude.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..engine.operations import load_operations_state, operations_state
from ..errors import SccDemError
from ..output.checkpoint import checkpoint_path, read_checkpoint, write_checkpoint
from .checkpointing import RESUME, Intervals, case_fingerprint, check_case, checkpoint_phase
from .recording import output_paths

PREFIX = "prelude/"


@dataclass
class PreludeOutcome:
    """What a prelude hands to the recorded run: ``arrays`` (name → float or int array) and
    ``values`` (name → plain value: numbers, None, strings, lists of them)."""

    name: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    values: dict = field(default_factory=dict)


class Prelude:
    """The checkpoints and the resume of the prelude ``name`` of ``case``'s run (module
    docstring). Use: ``saved_outcome()`` (a resume past the prelude: skip it), else build
    the simulation as ``saved_state()`` says (None: a new run), ``start(sim, state,
    progress)`` for the progress callback of every ``sim.run`` of the prelude, and
    ``finish()`` at its end; the scene gives its ``PreludeOutcome`` to the recorder."""

    def __init__(self, case, name: str):
        self.case, self.name = case, name
        self.path = checkpoint_path(output_paths(case)["h5"])
        self._ck: dict | None = None
        self._ck_path: Path | None = None
        resume = RESUME.get()
        if resume is not None:
            self._ck_path = Path(resume[0])
            self._ck = read_checkpoint(self._ck_path)
            check_case(self._ck, self._ck_path, case)
        self.state: dict = {}
        self.checkpointer: PreludeCheckpointer | None = None

    def _phase(self) -> str | None:
        return checkpoint_phase(self._ck["scene"]) if self._ck is not None else None

    def saved_outcome(self, log=None, what: str | None = None) -> PreludeOutcome | None:
        """The outcome a checkpoint of the recorded run holds (resuming past the prelude),
        else None (a new run, a resume in the prelude, or a checkpoint without it). With
        ``log`` and ``what`` (the prelude's name for the user) a resume says so."""
        if self._phase() != "run":
            return None
        saved = self._ck["scene"].get("prelude")
        if not saved or saved.get("name") != self.name:
            return None
        arrays = {k[len(PREFIX):]: np.array(v) for k, v in self._ck["engine"].items()
                  if k.startswith(PREFIX)}
        if log is not None and what:
            log(f"resuming after {what} (from the checkpoint)")
        return PreludeOutcome(self.name, arrays, copy.deepcopy(saved.get("values", {})))

    def saved_state(self) -> dict | None:
        """The prelude's loop state in a checkpoint taken during it (resuming there), else
        None."""
        if self._phase() != "prelude":
            return None
        saved = self._ck["scene"].get("prelude") or {}
        if saved.get("name") != self.name:
            raise SccDemError(f"{self._ck_path}: taken in another prelude "
                              f"({saved.get('name')!r}, this scene's is {self.name!r}); run "
                              f"without --resume to start over")
        return copy.deepcopy(saved.get("state", {}))

    def saved_engine(self) -> dict:
        """The engine's state in a checkpoint taken during the prelude (what
        ``saved_state`` is beside): a prelude that changes simulations on the way (the
        strike-off's passes) rebuilds the one it was in from it before ``start``."""
        if self._phase() != "prelude":
            raise SccDemError("no checkpoint taken in the prelude to resume from")
        return {k: np.array(v) for k, v in self._ck["engine"].items()
                if not k.startswith(PREFIX)}

    def start(self, sim, state: dict, progress=None):
        """Checkpoint ``sim`` (with its operations) and ``state`` — the loop's state, a
        dict the scene keeps up to date — from now on; when resuming in the prelude, first
        load the checkpoint into ``sim`` and its operations (built and attached as they
        were then). Returns the progress callback for the prelude's ``sim.run`` calls
        (``progress`` itself when resuming a checkpoint of the recorded run without the
        prelude's outcome: the prelude runs again and writes no checkpoint over it)."""
        self.state = state
        if self._phase() == "prelude":
            try:
                load_operations_state(sim.operations, self._ck["scene"].get("operations", {}))
                sim.restore_state(self._ck["engine"])
            except (KeyError, ValueError) as err:
                raise SccDemError(f"{self._ck_path}: does not fit this run ({err}); run "
                                  f"without --resume to start over") from None
        if self._phase() == "run":
            # run again on the way to a checkpoint of the recorded run that lacks the
            # outcome (written by an earlier version): its own checkpoints would replace it
            return progress
        self.checkpointer = PreludeCheckpointer(self, sim)
        if self._phase() == "prelude":
            self.checkpointer.wall_before = float(self._ck["scene"].get("wall_time_s", 0.0))
        return self.checkpointer.wrap(progress)

    def switch(self, sim, progress=None):
        """The prelude goes on in a new simulation ``sim`` (its next pass; ``state``, the
        dict given to ``start``, says which): checkpoint that one from now on. Returns the
        progress callback for its ``sim.run`` calls, as ``start`` does."""
        if self.checkpointer is None:
            return progress
        self.checkpointer.sim = sim
        return self.checkpointer.wrap(progress)

    def wall_time(self) -> float | None:
        """Wall seconds the prelude has taken so far, the runs before a resume included
        (None when it is not being checkpointed: run again on the way to a checkpoint of the
        recorded run)."""
        return self.checkpointer.wall_time() if self.checkpointer is not None else None

    def finish(self) -> None:
        """The prelude is done. A resume from a checkpoint taken in it ends here: the
        recorded run starts afresh (its checkpoints then replace the prelude's)."""
        if self._phase() == "prelude":
            RESUME.set(None)
            self._ck = None


class PreludeCheckpointer(Intervals):
    """Writes a prelude's simulation, its operations and its loop state to the run's
    checkpoint file (phase "prelude"; the run file holds no frames yet)."""

    def __init__(self, prelude: Prelude, sim):
        super().__init__(prelude.case, sim, prelude.path)
        self.prelude = prelude

    def write(self) -> Path:
        sim, p = self.sim, self.prelude
        scene = {"phase": "prelude", "operations": operations_state(sim.operations),
                 "prelude": {"name": p.name, "state": copy.deepcopy(p.state)},
                 "wall_time_s": self.wall_time()}
        write_checkpoint(self.path, sim.checkpoint_state(), scene=scene,
                         run_file={"frames": 0}, case_json=case_fingerprint(p.case),
                         creator_version=__version__)
        self.written_now()
        return self.path
