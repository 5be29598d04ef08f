"""sccdem: discrete-element simulation of fresh self-compacting concrete.

Two-phase elements (a grain core wrapped in a paste layer) characterised from the mix
composition by the excess-paste theory, run through the slump-flow and V-funnel tests.
"""

__version__ = "0.1.0"

from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()   # before any kernel module is imported; imports no Numba
