"""What the slump scene measures (``measure``; docs/measurements.md): spread D (3D the mean
of the two perpendicular diameters through the cone axis, 2D the deposit's extent), D/D0,
the height at the cone axis, slump H_s = H0 − height and H_s/H0 (D0, H0 the cone's bottom
diameter and height: 200 and 300 mm for the Abrams cone), t500 (3D; from the start of the
lift), the final height profile, and the spread and height over time (observables)."""
from __future__ import annotations

import numpy as np

from ... import measure
from .geometry import ConeGeometry

#: t500's threshold (EN 12350-8), m.
T500_DIAMETER = 0.5


def observables(geom: ConeGeometry):
    """``observables(snapshot) -> dict`` of the spread and the deposit height, for the
    Recorder."""
    dim, centre = geom.dimension, geom.centre

    def observe(snap):
        p, r = snap.position, snap.outer_radius
        mask = measure.deposit_mask(p, r, dim)
        return {"spread_diameter": measure.spread_diameter(p, r, dim, centre if dim == 3 else None,
                                                           mask=mask),
                "deposit_height": measure.deposit_height(p, r, dim, centre, mask=mask)}
    return observe


def final_measurements(pos, r_out, dim, geom: ConeGeometry, test):
    """The deposit at the end: (result keys, profile positions m, profile heights m)."""
    mask = measure.deposit_mask(pos, r_out, dim)
    kw = dict(mask=mask)
    extents = measure.spread_extents(pos, r_out, dim, geom.centre if dim == 3 else None, **kw)
    spread = float(np.mean(extents))
    height = measure.deposit_height(pos, r_out, dim, geom.centre, **kw)
    prof_x, prof_h = measure.height_profile(pos, r_out, dim, geom.centre, **kw)
    d0, h0 = 2.0 * geom.bottom_radius, geom.height
    half_plate = 0.5 * test.si("base_plate_size_mm")
    p, r = pos[mask], r_out[mask]
    horizontal = p[:, :dim - 1]
    ran_off = bool(np.any(np.abs(horizontal) + r[:, None] > half_plate))
    out = {
        "spread_diameter_mm": spread * 1e3,
        "relative_spread": spread / d0,
        "slump_mm": (h0 - height) * 1e3,
        "relative_slump": (h0 - height) / h0,
        "final_height_mm": height * 1e3,
    }
    if dim == 3:
        out["spread_extents_mm"] = [e * 1e3 for e in extents]
    out.update({"ran_off_plate": ran_off, "stray_elements": int((~mask).sum())})
    return out, prof_x, prof_h


def t500(history: dict, start_time: float, dim: int) -> float | None:
    """t500, s, from the recorded spread (3D only; None in 2D or when never reached)."""
    if dim == 3 and "spread_diameter" in history:
        return measure.t500(np.asarray(history["time"]), np.asarray(history["spread_diameter"]),
                            T500_DIAMETER, start_time=start_time)
    return None
