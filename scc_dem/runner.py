"""One run from a validated case: pick the scene, show progress, write the JSON result.

Kept apart from the CLI so that sweeps (local processes or a Dask cluster) call the same
function as ``sccdem run``.
"""
from __future__ import annotations

import json
import os
import signal
import threading
from contextlib import contextmanager
from pathlib import Path

from . import _numba_cache
from .case import Case
from .errors import RunInterrupted, SccDemError
from .output.checkpoint import checkpoint_path, read_checkpoint_header
from .output.hdf5 import partial_path
from .progress import RunProgress
from .results import to_jsonable
from .scenes import scene as find_scene
from .scenes.checkpointing import RESUME, checkpoint_phase
from .scenes.recording import output_paths


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: A second SIGINT/SIGTERM during a run stops it at once. A sweep's worker process sets
#: this False: there the sweep's process decides, and kills the worker if it must wait no
#: longer (``sweep.run``).
SECOND_SIGNAL_STOPS_AT_ONCE = True


@contextmanager
def stop_requests():
    """While the block runs, SIGINT (Ctrl-C) and SIGTERM only *ask* the run to stop: the
    returned list gets the signal's name, and the run stops at the end of its current chunk of
    steps (``RunInterrupted`` from the progress callback), with the run file closed as
    incomplete. A second signal stops at once (KeyboardInterrupt; not in a sweep's worker
    process, ``SECOND_SIGNAL_STOPS_AT_ONCE``). Outside the main thread
    (a sweep's worker threads) signals cannot be caught and nothing changes."""
    requested: list[str] = []
    if threading.current_thread() is not threading.main_thread():
        yield requested
        return

    def ask(signum, frame):
        if requested:
            if SECOND_SIGNAL_STOPS_AT_ONCE:
                raise KeyboardInterrupt
            return
        requested.append(signal.Signals(signum).name)
        if SECOND_SIGNAL_STOPS_AT_ONCE:     # (a sweep's worker: its sweep tells the user)
            os.write(2, b"\nstopping at the end of the current chunk of steps "
                        b"(Ctrl-C again: stop at once)\n")

    previous = {sig: signal.signal(sig, ask) for sig in STOP_SIGNALS}
    try:
        yield requested
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def check_output_free(case: Case, overwrite: bool) -> None:
    """Refuse to run over an existing run file unless ``overwrite`` (SccDemError, exit 2)."""
    h5 = output_paths(case)["h5"]
    if h5.exists() and not overwrite:
        raise SccDemError(f"{h5}: a run file of that name exists; --overwrite replaces it, "
                          f"--set output.name=OTHER writes beside it")


def resume_files(case: Case) -> tuple[Path, Path | None]:
    """(checkpoint, run file to copy the frames from) of an interrupted run of ``case``;
    SccDemError when there is nothing to resume. The partial run file is moved aside to
    ``NAME.resumed-from.h5`` (kept there until the resumed run has copied it, so a resume
    killed while copying can be resumed again; a partial file that holds the checkpoint's
    frames — a resumed run interrupted in its turn — replaces it). A checkpoint taken in
    the scene's prelude (``scenes.prelude``: the brim-full fill settling, before the run
    file exists) needs no run file: (checkpoint, None)."""
    h5 = output_paths(case)["h5"]
    ck, partial = checkpoint_path(h5), partial_path(h5)
    source = h5.with_name(f"{h5.stem}.resumed-from{h5.suffix}")
    if h5.exists():
        raise SccDemError(f"{h5}: the run is complete, nothing to resume (--overwrite "
                          f"without --resume runs it again)")
    if not ck.exists():
        raise SccDemError(f"{ck}: no checkpoint to resume from (a checkpoint is written every "
                          f"output.checkpoint_wall_interval_s and when a run is interrupted); "
                          f"run without --resume to start over")
    header = read_checkpoint_header(ck)
    if checkpoint_phase(header["scene"]) == "prelude":
        return ck, None
    if partial.exists() and (not source.exists()
                             or _frames_in(partial) >= header["run_file"].get("frames", 0)):
        os.replace(partial, source)
    if not source.exists():
        raise SccDemError(f"{partial}: no partial run file beside the checkpoint; run "
                          f"without --resume to start over")
    return ck, source


def _frames_in(path: Path) -> int:
    """Frames a run file holds (0 when it cannot be read)."""
    from .output import read_run
    try:
        return len(read_run(path)["frame_times"])
    except SccDemError:
        return 0


def run_case(case: Case, quiet: bool = False, plots: bool | None = None,
             overwrite: bool = True, resume: bool = False) -> dict:
    """Run ``case`` and return its result object; writes the HDF5 run file, the XDMF file and
    (when ``output.json_file``) the JSON result beside it. Progress and log lines go to stderr
    unless ``quiet``. ``overwrite=False``: an existing run file is an SccDemError, raised
    before anything is written (``sccdem run`` without --overwrite). SIGINT/SIGTERM stop the
    run at a safe point: ``RunInterrupted``, the run file left as ``NAME.partial.h5``, with a
    checkpoint ``NAME.checkpoint.h5``. ``resume=True`` continues from that checkpoint
    (``scenes.checkpointing``) to the result the uninterrupted run would have reached."""
    if resume:
        resume_token = RESUME.set(resume_files(case))
    else:
        check_output_free(case, overwrite)
    scene = find_scene(case.test.kind)
    end = max(scene.end_time(case), 1e-9)
    with RunProgress(end, f"{case.test.kind} {case.output.name}", quiet=quiet) as bar, \
            stop_requests() as stop:
        if resume:
            ck = RESUME.get()[0]
            t = read_checkpoint_header(ck)["time"]
            bar.log(f"resuming from {ck} (t = {t:.4g} s)")
        if _numba_cache.cache_is_cold():
            bar.log(f"compiling the simulation kernels once (about 1–3 min; later runs reuse "
                    f"them from {_numba_cache.cache_dir()})")

        def progress(sim):
            bar.update(sim.time, sim.step)
            if stop:
                raise RunInterrupted(f"{stop[0]} at step {sim.step} (t = {sim.time:.4g} s)")
        try:
            result = scene.run(case, log=bar.log, progress=progress)
        finally:
            if resume:
                RESUME.reset(resume_token)
    paths = output_paths(case)
    checkpoint_path(paths["h5"]).unlink(missing_ok=True)      # complete: nothing to resume
    if resume:
        paths["h5"].with_name(f"{paths['h5'].stem}.resumed-from.h5").unlink(missing_ok=True)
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
