"""Running a sweep's variants: here, in local worker processes, or on a Dask cluster
(package docstring, step 2)."""
from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any

from ..case import Case
from ..errors import SccDemError
from .plan import Variant

DASK_CONNECT_TIMEOUT_S = 10.0
WORKER_DIED = ("its worker process ended before it finished (killed, out of memory, or a "
               "Python script that starts the sweep without an `if __name__ == '__main__':` "
               "guard); rerun it, with fewer --jobs if memory is short")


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


def run_variant(case: Case) -> tuple[dict | None, str | None, float]:
    """Run one variant's case: (JSON-ready result, None, wall s) or (None, message, wall s)
    when it stops with an SccDemError. Module-level so that worker processes and Dask
    workers can call it; any other exception (a bug) propagates."""
    from ..results import to_jsonable
    from ..runner import run_case
    t0 = time.perf_counter()
    try:
        result = run_case(case, quiet=True)
    except SccDemError as err:
        return None, str(err) or type(err).__name__, time.perf_counter() - t0
    return to_jsonable(result), None, time.perf_counter() - t0


def _limit_threads(threads: int) -> None:
    """Worker initializer: share the cores among the worker processes (Numba's threads)."""
    try:
        import numba
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    except (ImportError, ValueError):
        pass


OnDone = Callable[[Outcome, int, int], None]


def run_variants(variants: Sequence[Variant], jobs: int = 1, scheduler: Any = None,
                 on_done: OnDone | None = None) -> list[Outcome]:
    """Run ``variants`` and return their outcomes in variant order.

    ``jobs``: 1 runs them one after the other in this process; more runs them in that many
    worker processes (``spawn``), each with its share of the cores for Numba. ``scheduler``:
    a Dask scheduler address (``tcp://host:8786``) or a ``distributed.Client``; the variants
    then run on that cluster's workers (``jobs`` is not used). ``on_done(outcome, done,
    total)`` is called as each variant finishes, in the order they finish."""
    if jobs < 1:
        raise SccDemError(f"--jobs: {jobs} is out of range (expected ≥ 1)")
    total = len(variants)
    outcomes: list[Outcome | None] = [None] * total
    done = 0

    def finish(i, payload):
        nonlocal done
        result, error, wall = payload
        outcomes[i] = Outcome(variants[i], result, error, wall)
        done += 1
        if on_done is not None:
            on_done(outcomes[i], done, total)

    if scheduler is not None:
        _run_dask(variants, scheduler, finish)
    elif jobs == 1 or total == 1:
        for i, v in enumerate(variants):
            finish(i, run_variant(v.case))
    else:
        workers = min(jobs, total)
        threads = max(1, (os.cpu_count() or 1) // workers)
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                   initializer=_limit_threads, initargs=(threads,))
        try:
            pending = {pool.submit(run_variant, v.case): i for i, v in enumerate(variants)}
            while pending:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in ready:
                    i = pending.pop(fut)
                    try:
                        payload = fut.result()
                    except BrokenProcessPool:
                        payload = (None, WORKER_DIED, 0.0)
                    finish(i, payload)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    return outcomes  # type: ignore[return-value]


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


def _run_dask(variants: Sequence[Variant], scheduler: Any, finish) -> None:
    import uuid

    client, owned = dask_client(scheduler)
    from distributed import as_completed
    tag = uuid.uuid4().hex[:8]
    try:
        futures = {client.submit(run_variant, v.case, key=f"sccdem-{tag}-{v.index}-{v.name}",
                                 pure=False): i for i, v in enumerate(variants)}
        try:
            for fut in as_completed(futures, loop=client.loop):
                finish(futures[fut], fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        if owned:
            client.close()
