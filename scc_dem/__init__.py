"""sccdem: discrete-element simulation of fresh self-compacting concrete.

Two-phase elements (a grain core wrapped in a paste layer) characterised from the mix
composition by the excess-paste theory, run through the slump-flow and V-funnel tests.
"""

__version__ = "0.1.0"

import os as _os

# One BLAS thread unless the user asks for more, set before NumPy loads its OpenBLAS. The
# engine does no BLAS-sized linear algebra, but an N-long np.dot woke OpenBLAS's thread pool
# and its threads busy-wait between calls: measured, each 3D slump process kept a second
# thread at ~40 % of a core, so two runs side by side (one per core, as sweeps and studies
# run them) had four busy threads on two cores. One thread also keeps a sum's order, hence
# its round-off, independent of the machine's core count.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()   # before any kernel module is imported; imports no Numba
