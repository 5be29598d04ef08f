"""Running a sweep's variants: here, in local worker processes, or on a Dask cluster
(package docstring, step 2).

Stopping (SIGINT, Ctrl-C, or SIGTERM to the sweep's process): the variants finished so far
are kept, the runs under way stop at the end of their current chunk of steps with a
checkpoint (``sccdem run CASE --resume`` continues each), none is started after, and
``run_variants`` raises ``SweepInterrupted`` (exit code 130) with the outcomes so far.
With ``jobs`` > 1 the sweep stops its worker processes itself: it sends each one SIGTERM
once, waits up to ``STOP_GRACE_S`` for them to end, then kills what is left (at once on a
second signal), so that no worker outlives the sweep. A worker takes one stop request per
run (a repeated signal does not cut its checkpoint short) and, once told to stop, starts no
other variant.
"""
from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import get_context
from multiprocessing.connection import wait as wait_for_processes
from typing import Any

from ..case import Case
from ..errors import RunInterrupted, SccDemError
from .plan import Variant

DASK_CONNECT_TIMEOUT_S = 10.0
WORKER_DIED = ("its worker process ended before it finished (killed, out of memory, or a "
               "Python script that starts the sweep without an `if __name__ == '__main__':` "
               "guard); rerun it, with fewer --jobs if memory is short")
#: How long a stopped sweep waits for its workers to checkpoint and end before it kills
#: them, s.
STOP_GRACE_S = 30.0
#: The error of a variant that the stop caught under way, and of one it kept from starting.
INTERRUPTED = "interrupted: stopped at the end of a chunk of steps, with a checkpoint"
NOT_STARTED = "not run: the sweep was interrupted first"


@dataclass(frozen=True)
class Outcome:
    """What one variant gave: its JSON-ready ``result`` object, or the ``error`` message of
    the SccDemError that stopped it; ``wall_time_s`` of the whole call."""

    variant: Variant
    result: dict | None
    error: str | None
    wall_time_s: float

    @property
    def ok(self) -> bool:
        return self.error is None


def run_variant(case: Case, resume: bool = False) -> tuple[dict | None, str | None, float]:
    """Run one variant's case: (JSON-ready result, None, wall s) or (None, message, wall s)
    when it stops with an SccDemError; ``resume``: continue it from its checkpoint
    (``reuse``). Module-level so that worker processes and Dask workers can call it; any
    other exception (a bug) propagates."""
    from ..results import to_jsonable
    from ..runner import run_case
    t0 = time.perf_counter()
    try:
        result = run_case(case, quiet=True, resume=resume)
    except SccDemError as err:
        return None, str(err) or type(err).__name__, time.perf_counter() - t0
    return to_jsonable(result), None, time.perf_counter() - t0


class SweepInterrupted(RunInterrupted):
    """SIGINT or SIGTERM stopped the sweep (module docstring). ``outcomes``: one per
    variant, in variant order — None for a variant that did not finish."""

    def __init__(self, signal_name: str, outcomes: list):
        super().__init__(signal_name)
        self.signal_name, self.outcomes = signal_name, outcomes

    @property
    def finished(self) -> list:
        return [o for o in self.outcomes if o is not None]


def with_unfinished(variants: Sequence[Variant], outcomes: Sequence) -> list[Outcome]:
    """``outcomes`` of an interrupted sweep with an ``Outcome`` for each variant that did
    not finish (error ``NOT_STARTED``), for the CSV."""
    return [o if o is not None else Outcome(v, None, NOT_STARTED, 0.0)
            for v, o in zip(variants, outcomes)]


def interrupted_summary(outcomes: Sequence) -> str:
    """What an interrupted sweep did: how many variants finished (and failed), which
    stopped under way (with their checkpoints) and how many did not run."""
    done = [o for o in outcomes if o is not None and o.error != INTERRUPTED]
    failed = [o for o in done if not o.ok]
    stopped = [o for o in outcomes if o is not None and o.error == INTERRUPTED]
    left = len(outcomes) - len(done) - len(stopped)
    text = f"{len(done)} of {len(outcomes)} finished" + (f" ({len(failed)} failed)"
                                                          if failed else "")
    if stopped:
        text += (f", {len(stopped)} stopped under way with a checkpoint ("
                 + ", ".join(o.variant.name for o in stopped)
                 + ": sccdem run with its case and --resume continues it)")
    return text + f", {left} not run"


def _limit_threads(threads: int) -> None:
    """Worker initializer: share the cores among the worker processes (Numba's threads)."""
    try:
        import numba
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    except (ImportError, ValueError):
        pass


#: In a worker process: the sweep asked it to stop (it starts no other variant).
_WORKER_STOPPED: list[str] = []


def _start_worker(threads: int) -> None:
    """Worker initializer: its share of the cores; the sweep's process decides when it
    stops — between runs SIGTERM only marks it stopped, Ctrl-C at a terminal (SIGINT to
    the whole process group) is left to the sweep's process, and within a run a repeated
    signal does not cut the checkpoint short (``runner.SECOND_SIGNAL_STOPS_AT_ONCE``)."""
    from .. import runner
    _limit_threads(threads)
    runner.SECOND_SIGNAL_STOPS_AT_ONCE = False
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda signum, frame: _WORKER_STOPPED.append("SIGTERM"))


def _run_variant_in_worker(case: Case, resume: bool = False
                           ) -> tuple[dict | None, str | None, float]:
    """``run_variant`` in a worker process: not at all once the worker was told to stop;
    a run it stops ends as the error ``INTERRUPTED`` (its checkpoint kept)."""
    if _WORKER_STOPPED:
        return None, NOT_STARTED, 0.0
    t0 = time.perf_counter()
    try:
        return run_variant(case, resume)
    except KeyboardInterrupt:
        _WORKER_STOPPED.append("interrupted")
        return None, INTERRUPTED, time.perf_counter() - t0


@contextmanager
def stop_signals():
    """While the block runs (in the main thread), SIGINT and SIGTERM raise
    KeyboardInterrupt with the signal's name, which also goes to the yielded list (SIGTERM
    would otherwise end the process at once, leaving its workers)."""
    got: list[str] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return

    def stop(signum, frame):
        got.append(signal.Signals(signum).name)
        raise KeyboardInterrupt(got[-1])
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield got
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _stop_workers(pool: ProcessPoolExecutor, grace_s: float) -> None:
    """Stop the pool's worker processes (module docstring): no new variant, SIGTERM to each
    (its run checkpoints and ends), up to ``grace_s`` to end, then SIGKILL (at once on a
    second KeyboardInterrupt). Returns when none is left."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    alive = [p for p in procs if p.exitcode is None]
    for p in alive:
        p.terminate()                   # SIGTERM: the worker's run stops with a checkpoint
    deadline = time.monotonic() + grace_s
    try:
        while alive and time.monotonic() < deadline:
            ended = wait_for_processes([p.sentinel for p in alive],
                                       timeout=max(0.0, deadline - time.monotonic()))
            alive = [p for p in alive if p.sentinel not in ended]
    except KeyboardInterrupt:       # asked again: do not wait
        pass
    for p in alive:
        p.kill()
    if alive:
        wait_for_processes([p.sentinel for p in alive], timeout=5.0)


OnDone = Callable[[Outcome, int, int], None]


def run_variants(variants: Sequence[Variant], jobs: int = 1, scheduler: Any = None,
                 on_done: OnDone | None = None, reuse: bool = False) -> list[Outcome]:
    """Run ``variants`` and return their outcomes in variant order.

    ``jobs``: 1 runs them one after the other in this process; more runs them in that many
    worker processes (``spawn``), each with its share of the cores for Numba. ``scheduler``:
    a Dask scheduler address (``tcp://host:8786``) or a ``distributed.Client``; the variants
    then run on that cluster's workers (``jobs`` is not used). ``on_done(outcome, done,
    total)`` is called as each variant finishes, in the order they finish. ``reuse``
    (``sweep.reuse``): a variant whose run file is finished is read, not run (its outcome
    first, ``result["reused"]`` the file), one that left a checkpoint is continued; a
    finished run file of another case stops the sweep before anything runs."""
    if jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    total = len(variants)
    outcomes: list[Outcome | None] = [None] * total
    done = 0
    if reuse:
        from .reuse import DONE, RESUME, prior_runs
        priors = prior_runs([v.case for v in variants])
    else:
        priors = []
    resume = {i for i, p in enumerate(priors) if p.action == RESUME}
    todo = [i for i in range(total) if not (priors and priors[i].action == DONE)]

    def finish(i, payload):
        nonlocal done
        result, error, wall = payload
        outcomes[i] = Outcome(variants[i], result, error, wall)
        done += 1
        if on_done is not None:
            on_done(outcomes[i], done, total)

    for i, p in enumerate(priors):
        if p.action == DONE:
            finish(i, (p.result, None, 0.0))
    if not todo:
        return outcomes  # type: ignore[return-value]
    with stop_signals() as got:
        try:
            if scheduler is not None:
                _run_dask(variants, todo, resume, scheduler, finish)
            elif jobs == 1 or len(todo) == 1:
                for i in todo:
                    t0 = time.perf_counter()
                    try:
                        payload = (run_variant(variants[i].case, resume=True) if i in resume
                                   else run_variant(variants[i].case))
                    except RunInterrupted:      # its run stopped with a checkpoint
                        finish(i, (None, INTERRUPTED, time.perf_counter() - t0))
                        raise
                    finish(i, payload)
            else:
                _run_pool(variants, todo, resume, min(jobs, len(todo)), finish)
        except KeyboardInterrupt as err:
            name = got[0] if got else (str(err) or "SIGINT")
            raise SweepInterrupted(name, list(outcomes)) from None
    return outcomes  # type: ignore[return-value]


def _run_pool(variants: Sequence[Variant], todo: Sequence[int], resume: set, workers: int,
              finish) -> None:
    """The variants in ``workers`` local processes; on KeyboardInterrupt the workers are
    stopped (``_stop_workers``) and what they finished meanwhile is kept, then it goes on."""
    threads = max(1, (os.cpu_count() or 1) // workers)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                               initializer=_start_worker, initargs=(threads,))
    pending: dict = {}
    try:
        pending = {pool.submit(_run_variant_in_worker, variants[i].case, i in resume): i
                   for i in todo}
        while pending:
            ready, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                i = pending.pop(fut)
                try:
                    payload = fut.result()
                except BrokenProcessPool:
                    payload = (None, WORKER_DIED, 0.0)
                finish(i, payload)
    except KeyboardInterrupt:
        _stop_workers(pool, STOP_GRACE_S)
        for fut, i in pending.items():    # ended while the workers stopped: keep them
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                result, error, wall = fut.result()
                if error != NOT_STARTED:
                    finish(i, (result, error, wall))
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def dask_client(scheduler: Any):
    """(client, owned): a ``distributed.Client`` for ``scheduler`` (an address, or a client
    used as is). SccDemError when Dask is not installed or the scheduler cannot be reached."""
    try:
        import distributed
    except ImportError:
        raise SccDemError(
            "--scheduler: running on a Dask cluster needs Dask's distributed package, an "
            "optional extra: pip install -e '.[distributed]' (or pip install "
            "'dask[distributed]')") from None
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        client = distributed.Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S,
                                    set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise SccDemError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                          f"({err})") from None
    return client, True


def _run_dask(variants: Sequence[Variant], todo: Sequence[int], resume: set, scheduler: Any,
              finish) -> None:
    import uuid

    client, owned = dask_client(scheduler)
    from distributed import as_completed
    tag = uuid.uuid4().hex[:8]
    try:
        futures = {client.submit(run_variant, variants[i].case, i in resume,
                                 key=f"sccdem-{tag}-{i}-{variants[i].name}", pure=False): i
                   for i in todo}
        try:
            for fut in as_completed(futures, loop=client.loop):
                finish(futures[fut], fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        if owned:
            client.close()
