"""Checkpoints of a scene's run, and resuming from one (``sccdem run CASE --resume``).

A checkpoint (``output.checkpoint.write_checkpoint``, ``NAME.checkpoint.h5``) is written
between two chunks of steps — every ``output.checkpoint_interval_s`` of simulated time,
every ``output.checkpoint_wall_interval_s`` of wall-clock time, and when the run is
interrupted (SIGINT/SIGTERM) — and holds:

- the engine: ``Simulation.checkpoint_state()`` (state, pair list with the tangential and
  rolling springs and the bridge states, wall history, walls, fired events, observers);
- the scene: the state of every operation attached to the simulation (``sim.operations``:
  cone lift, flow-ceased watch, gate, discharge monitor), the recorder's history of
  observables and its own arrays (the V-funnel's removed elements), the wall time so far;
- how many frames the run file held, to copy them into the resumed run's file.
- the phase "run"; and the outcome of the scene's prelude, if it ran one (``prelude``: the
  struck-off sample), so that a resume does not run the prelude again. A checkpoint
  taken *in* the prelude (phase "prelude", before the run file exists) is written and
  resumed by ``prelude.Prelude``.

Chunk boundaries do not move the physics: a checkpoint taken between two chunks, resumed,
runs the same chunks as the uninterrupted run, so the result is bit-identical on the same
machine, build and ``simulation.threads`` (the pair pass sums its chunks in a fixed order;
another thread count sums in another order and differs in the last bits, then grows apart).

The random generator is drawn from only while the scene fills its container, from
``simulation.seed``: the resumed run draws the same fill, then the checkpoint replaces it.

Resuming (``RESUME``, set by ``runner.run_case``): the scene builds itself as for a new
run — filling, walls, simulation, operations, recorder with a fresh run file — and
``Recorder.run`` (or ``Recorder.run_protocol``, for a scene that runs several stages)
then loads the checkpoint and copies the frames written before it from the earlier
partial file into the new one.
"""
from __future__ import annotations

import contextvars
import json
import time
from pathlib import Path

from .. import __version__
from ..engine.operations import load_operations_state, operations_state
from ..errors import RunInterrupted, SccDemError
from ..output.checkpoint import checkpoint_path, read_checkpoint, write_checkpoint
from ..output.hdf5 import open_run_file
from ..results import to_jsonable

#: (checkpoint file, earlier run file to copy frames from — None for a checkpoint taken in
#: a prelude, before the run file existed) while a resumed run is set up.
RESUME: contextvars.ContextVar[tuple[Path, Path | None] | None] = contextvars.ContextVar(
    "sccdem_resume", default=None)


#: output keys that only decide what is made after the run ends: a run resumed with another
#: value is the same run (the plots drawn at its end, or not)
AFTER_THE_RUN = ("plots",)


def case_fingerprint(case) -> str:
    """The resolved case as JSON: a checkpoint resumes only the case it was written for."""
    return json.dumps(to_jsonable(case.resolved()), sort_keys=True)


def check_case(ck: dict, checkpoint: Path, case) -> None:
    """SccDemError unless the checkpoint ``ck`` (read from ``checkpoint``) was written for
    ``case``."""
    if ck["case_json"] == case_fingerprint(case):
        return
    # a key added since the checkpoint was written, at its default, is the same case
    from ..case.compare import first_difference, normalised_case
    stored, current = json.loads(ck["case_json"]), normalised_case(case.resolved())
    for d in (stored, current):             # drawn after the run: no part of what it resumes
        for key in AFTER_THE_RUN:
            (d.get("output") or {}).pop(key, None)
    # the output section too: the resumed run appends to the same file, at the same frames
    differs = (first_difference(stored.get("output"), current.get("output"), "output")
               or first_difference(stored, current))
    if differs:
        raise SccDemError(f"{checkpoint}: written for another case ({differs}); run without "
                          f"--resume to start over")


class Intervals:
    """When a checkpoint of ``sim`` is written to ``path``: between two chunks, every
    ``output.checkpoint_interval_s`` of simulated time, every
    ``output.checkpoint_wall_interval_s`` of wall time, and when the run is interrupted;
    ``wrap(progress)`` is the progress callback that does it. What is written is the
    subclass's ``write()`` (the recorded run's ``Checkpointer``, a prelude's
    ``prelude.PreludeCheckpointer``)."""

    def __init__(self, case, sim, path: Path):
        out = case.output
        self.sim, self.path = sim, Path(path)
        self.every_s = float(getattr(out, "checkpoint_interval_s", 0.0) or 0.0)
        self.every_wall_s = float(getattr(out, "checkpoint_wall_interval_s", 0.0) or 0.0)
        self.wall_before = 0.0          # wall time of the runs before a resume, s
        self._t0 = time.perf_counter()
        self._last_sim = sim.time
        self._last_wall = self._t0
        self.written = 0

    def wall_time(self) -> float:
        return self.wall_before + time.perf_counter() - self._t0

    def wrap(self, progress):
        def checkpointing_progress(sim):
            try:
                if progress is not None:
                    progress(sim)
            except RunInterrupted:
                self.write()            # the last good state, then stop
                raise
            now = time.perf_counter()
            if (self.every_s > 0 and sim.time - self._last_sim >= self.every_s - 0.5 * sim.dt) \
                    or (self.every_wall_s > 0 and now - self._last_wall >= self.every_wall_s):
                self.write()
        return checkpointing_progress

    def written_now(self) -> None:
        self._last_sim, self._last_wall = self.sim.time, time.perf_counter()
        self.written += 1

    def write(self) -> Path:  # pragma: no cover - interface
        raise NotImplementedError


def checkpoint_phase(scene: dict) -> str:
    """"run" (the recorded run) or "prelude" (a scene's run before it: the brim-full fill's
    settling, the rheometer's consolidation; ``prelude``) — of a checkpoint's scene state."""
    return str(scene.get("phase", "run"))


class Checkpointer(Intervals):
    """Writes a recorder's simulation to ``NAME.checkpoint.h5`` between chunks (module
    docstring); ``wrap(progress)`` is the progress callback that does it. When the scene
    ran a prelude, its outcome (``recorder.prelude``) goes into every checkpoint, so that
    a resume skips the prelude."""

    def __init__(self, recorder, sim):
        super().__init__(recorder.case, sim, checkpoint_path(recorder.paths["h5"]))
        self.recorder = recorder

    def write(self) -> Path:
        sim, rec = self.sim, self.recorder
        engine = sim.checkpoint_state()
        engine.update({f"recorder/{k}": v for k, v in rec.checkpoint_arrays().items()})
        scene = {"phase": "run", "operations": operations_state(sim.operations),
                 "history": to_jsonable(rec.history), "wall_time_s": self.wall_time()}
        outcome = getattr(rec, "prelude", None)
        if outcome is not None:
            engine.update({f"prelude/{k}": v for k, v in outcome.arrays.items()})
            scene["prelude"] = {"name": outcome.name, "values": outcome.values}
        write_checkpoint(self.path, engine, scene=scene,
                         run_file={"frames": rec.writer.frames_written},
                         case_json=case_fingerprint(rec.case), creator_version=__version__)
        self.written_now()
        return self.path

    def resume(self, checkpoint: Path, source: Path) -> None:
        """Load ``checkpoint`` into the simulation, its operations and the recorder, and
        copy the frames it counts from ``source`` (the earlier run file) into the new one."""
        sim, rec = self.sim, self.recorder
        ck = read_checkpoint(checkpoint)
        check_case(ck, checkpoint, rec.case)
        if checkpoint_phase(ck["scene"]) != "run":
            raise SccDemError(f"{checkpoint}: taken before the recorded run (phase "
                              f"{checkpoint_phase(ck['scene'])!r}), which this scene does not "
                              f"have; run without --resume to start over")
        try:
            load_operations_state(sim.operations, ck["scene"]["operations"])
            sim.restore_state(ck["engine"])
        except (KeyError, ValueError) as err:
            raise SccDemError(f"{checkpoint}: does not fit this run ({err}); run without "
                              f"--resume to start over") from None
        prefix = "recorder/"
        rec.load_checkpoint_arrays({k[len(prefix):]: v for k, v in ck["engine"].items()
                                    if k.startswith(prefix)})
        rec.history = {k: list(v) for k, v in ck["scene"]["history"].items()}
        self._copy_frames(source, ck["run_file"].get("frames", 0))
        self.wall_before = float(ck["scene"].get("wall_time_s", 0.0))
        self._last_sim = sim.time

    def _copy_frames(self, source: Path, frames: int) -> None:
        rec = self.recorder
        if frames == 0 or not rec.fields:
            return
        with open_run_file(source) as f:
            part = f["particles/all"]
            first = part[rec.fields[0]]
            if first["step"].shape[0] < frames:
                raise SccDemError(f"{source}: holds {first['step'].shape[0]} frames, the "
                                  f"checkpoint counts {frames}; run without --resume")
            for i in range(frames):
                arrays = {name: part[f"{name}/value"][i] for name in rec.fields}
                rec.writer.write_frame(int(first["step"][i]), float(first["time"][i]), arrays)
        # observables: the recorder's history holds every sample; rewrite them too
        hist = rec.history
        names = [k for k in hist if k != "time"]
        steps = [int(round(t / self.sim.dt)) for t in hist.get("time", [])]
        for j, (step, t) in enumerate(zip(steps, hist.get("time", []))):
            rec.writer.write_observables(step, t, {k: hist[k][j] for k in names})

