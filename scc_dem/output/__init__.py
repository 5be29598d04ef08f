"""Run output: the HDF5 trajectory/observables/results file and its XDMF description.

See docs/output.md for the file layout.
"""

from scc_dem.output.hdf5 import FIELDS, KNOWN_UNITS, SCHEMA_VERSION, RunWriter, field_shape, read_run
from scc_dem.output.xdmf import write_xdmf

__all__ = ["FIELDS", "KNOWN_UNITS", "SCHEMA_VERSION", "RunWriter", "field_shape", "read_run", "write_xdmf"]
