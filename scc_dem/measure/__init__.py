"""What the slump-flow and V-funnel tests measure, as pure numpy functions:
``deposit.py`` (the deposit's geometry), ``history.py`` (over time, and the monitors).

Conventions: SI units; ``pos`` is (N, 2) with columns (x, z) in 2D and (N, 3) with
columns (x, y, z) in 3D, the vertical always last; ``outer_radius`` is each element's
outer radius R + δ (grain core plus paste layer, m), an (N,) array or a scalar; the
base plate is the plane z = ``base_level`` (default 0). Definitions and the reasons
for them are in docs/measurements.md.

Deposit geometry: :func:`deposit_mask`, :func:`spread_diameters` (EN 12350-8: the
largest diameter and the one at right angles to it), :func:`spread_diameter`,
:func:`spread_extents`, :func:`front_diameter`, :func:`deposit_height`,
:func:`height_profile`.
Histories and monitors: :func:`t500`, :func:`flow_ceased`, :class:`FlowCeasedMonitor`,
:class:`DepositRestMonitor`, :func:`mass_above`, :func:`flow_time`, :class:`DischargeMonitor`.
The analytic references the results are compared with (the Roussel–Coussot pancake, the
slump regime, Beverloo's discharge) are in ``references.py``.
"""

from .deposit import (GAP_DIAMETERS, BAND_DIAMETERS, CELL_DIAMETERS, WINDOW_DIAMETERS,
                      DIRECTIONS, deposit_mask, spread_extents, SpreadDiameters,
                      spread_diameters, spread_diameter, front_diameter, deposit_height,
                      height_profile)
from .history import (t500, flow_ceased, FlowCeasedMonitor, DepositRestMonitor, mass_above,
                      flow_time, DischargeMonitor)

__all__ = ["GAP_DIAMETERS", "BAND_DIAMETERS", "CELL_DIAMETERS", "WINDOW_DIAMETERS",
           "DIRECTIONS", "deposit_mask", "spread_extents", "SpreadDiameters",
           "spread_diameters", "spread_diameter", "front_diameter", "deposit_height",
           "height_profile", "t500", "flow_ceased", "FlowCeasedMonitor", "DepositRestMonitor",
           "mass_above",
           "flow_time", "DischargeMonitor"]
