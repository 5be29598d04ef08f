#!/usr/bin/env python3
"""Are the machine's cores independent, or SMT siblings sharing one core's execution units?
(docs/performance-log.md, "Why two threads do not pay yet").

    .venv/bin/python benchmarks/cores_check.py alone
    .venv/bin/python benchmarks/cores_check.py A & .venv/bin/python benchmarks/cores_check.py B; wait
    .venv/bin/python benchmarks/cores_check.py latency      # core-to-core latency (needs gcc)

Three one-thread kernels, each for a few seconds: BLAS dgemm (saturates the FMA ports), a
dependent floating-point chain (latency-bound) and a sum over an L2-resident array (loads).
Run alone, then two copies at once: on two real cores each copy keeps its rate; on the two
hardware threads of one core the dgemm rate of each falls to about half.
"""
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402


@njit(cache=True)
def chain(n):
    x = 1.0
    for _ in range(n):
        x = x * 1.0000001 + 1e-9
    return x


@njit(cache=True)
def sweep(a, reps):
    s = 0.0
    for _ in range(reps):
        for i in range(a.size):
            s += a[i] * 1.0001
    return s


def rate(fn, secs=4.0):
    t0 = time.perf_counter()
    k = 0
    while time.perf_counter() - t0 < secs:
        fn()
        k += 1
    return k / (time.perf_counter() - t0)


def latency(repeats: int = 5) -> int:
    """Compile and run core_latency.c (a cache line bounced between CPUs 0 and 1)."""
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    src = Path(__file__).with_name("core_latency.c")
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        print("no C compiler (gcc) on PATH: the latency check needs one", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "core_latency"
        subprocess.run([cc, "-O2", "-pthread", str(src), "-o", str(exe)], check=True)
        for _ in range(repeats):
            print(subprocess.run([str(exe)], capture_output=True, text=True,
                                 check=True).stdout.strip(), flush=True)
    return 0


def main() -> int:
    tag = sys.argv[1] if len(sys.argv) > 1 else ""
    if tag == "latency":
        return latency()
    a = np.random.rand(32768)
    m1, m2 = np.random.rand(400, 400), np.random.rand(400, 400)
    chain(10), sweep(a, 1), m1 @ m2                     # compile and warm up
    print(tag, f"dgemm {rate(lambda: m1 @ m2) * 2 * 400 ** 3 / 1e9:.2f} GFLOP/s", flush=True)
    print(tag, f"chain {rate(lambda: chain(20_000_000)) * 20:.1f} M iterations/s", flush=True)
    print(tag, f"sweep {rate(lambda: sweep(a, 200)) * 200 * a.size / 1e9:.2f} G elements/s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
