"""Where Numba keeps the compiled kernels: a user cache folder keyed by the kernels' source.

- The folder is ``$NUMBA_CACHE_DIR`` when the user set it, else ``$XDG_CACHE_HOME/sccdem``,
  else ``~/.cache/sccdem`` — never inside the installed package, which may be read-only
  (a system or container install) and would then recompile on every run.
- Below it, one subfolder per hash of every kernel source file. Numba invalidates a cached
  kernel only when *its own* file changes: a kernel in ``integrate.py`` that inlines
  ``forces.compute_forces`` would keep the old compiled force loop after ``forces.py`` is
  edited. Keying the folder by all kernel sources makes any edit start from a fresh cache
  (and old folders can be deleted freely).

``configure()`` runs when ``scc_dem`` is imported and does not import Numba (``sccdem
--version``, ``check`` and ``mix`` stay fast): it sets ``NUMBA_CACHE_DIR`` for the Numba
import to come — child processes inherit it, and it is recognised there as already keyed —
or, when Numba is already imported, its ``config.CACHE_DIR``.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

_PKG = Path(__file__).resolve().parent
_KERNEL_SOURCES = ("engine", "contact", "walls.py")


def kernel_source_hash() -> str:
    """Hash of the kernel sources: ``contact/`` and ``walls.py`` whole, and the modules of
    ``engine/`` that hold kernels (``@njit``); not ``engine/simulation.py`` and the other
    Python-only orchestration, whose edits need no recompilation."""
    h = hashlib.sha1()
    for name in _KERNEL_SOURCES:
        p = _PKG / name
        files = sorted(p.rglob("*.py")) if p.is_dir() else [p]
        for f in files:
            text = f.read_bytes()
            if name == "engine" and b"@njit" not in text:
                continue
            h.update(f.name.encode())
            h.update(text)
    return h.hexdigest()[:12]


def user_cache_base() -> Path:
    """The folder the keyed cache folders go under (see the module docstring)."""
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given:
        return Path(given)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "sccdem"


def cache_dir() -> Path:
    """The cache folder of the kernels as they are now."""
    key = kernel_source_hash()
    base = user_cache_base()
    return base if base.name == key else base / key   # inherited from a parent process


def cache_is_cold() -> bool:
    """True when no kernel has been compiled into the cache folder yet (the first run)."""
    d = cache_dir()
    return not (d.is_dir() and any(d.rglob("*.nbi")))


#: Threading layers in the order tried for ``simulation.threads`` > 1, unless the user chose
#: one: OpenMP before TBB, because TBB's finalisation can hang the interpreter at exit after
#: parallel kernels ran (numba/numba#10556; seen here in a test process with Debian's
#: libtbb 2021.8). Numba falls back along the list when a layer is missing.
THREADING_LAYER_PRIORITY = ("omp", "tbb", "workqueue")


def configure() -> None:
    d = str(cache_dir())
    layer_chosen = ("NUMBA_THREADING_LAYER" in os.environ
                    or "NUMBA_THREADING_LAYER_PRIORITY" in os.environ)
    if "numba" in sys.modules:
        import numba
        numba.config.CACHE_DIR = d
        if not layer_chosen:
            numba.config.THREADING_LAYER_PRIORITY = list(THREADING_LAYER_PRIORITY)
    else:
        os.environ["NUMBA_CACHE_DIR"] = d
        if not layer_chosen:
            os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = " ".join(THREADING_LAYER_PRIORITY)
