"""What the slump scene measures (``measure``; docs/measurements.md): spread D (EN 12350-8:
3D the mean of the largest diameter and the one perpendicular to it, both reported; 2D the
deposit's extent), D/D0, the height at the cone axis, slump H_s = H0 − height and H_s/H0
(D0, H0 the cone's bottom diameter and height: 200 and 300 mm for the Abrams cone), t500
(3D; from the start of the lift until the flow front first touches the 500 mm circle about
the cone axis, in any direction; the circle scales with the cone: 500 mm × D0/200 mm), the
final height profile, and the spread, the front and the height over time (observables)."""
from __future__ import annotations

import numpy as np

from ... import measure
from .geometry import ConeGeometry

#: t500's circle (EN 12350-8), m, for the Abrams cone's 200 mm base; a cone of another
#: size scales it by its base diameter (``t500_circle``).
T500_DIAMETER = 0.5
ABRAMS_BOTTOM_DIAMETER = 0.2


def t500_circle(geom: ConeGeometry) -> float:
    """Diameter of t500's circle for this cone, m: 500 mm × D0 / 200 mm."""
    return T500_DIAMETER * (2.0 * geom.bottom_radius) / ABRAMS_BOTTOM_DIAMETER


def observables(geom: ConeGeometry):
    """``observables(snapshot) -> dict`` of the spread D, the front diameter (the smallest
    circle about the cone axis holding the deposit: t500's watch) and the deposit height,
    for the Recorder."""
    dim, centre = geom.dimension, geom.centre

    def observe(snap):
        p, r = snap.position, snap.outer_radius
        mask = measure.deposit_mask(p, r, dim)
        return {"spread_diameter": measure.spread_diameter(p, r, dim, mask=mask),
                "front_diameter": measure.front_diameter(p, r, dim, centre, mask=mask),
                "deposit_height": measure.deposit_height(p, r, dim, centre, mask=mask)}
    return observe


def deposit_shape(geom: ConeGeometry):
    """``f(snapshot) -> (front diameter, height at the axis, spread D)``, m: what
    ``schedule.FlowCeased`` watches for the deposit at rest."""
    observe = observables(geom)

    def shape(snap):
        o = observe(snap)
        return o["front_diameter"], o["deposit_height"], o["spread_diameter"]
    return shape


def final_measurements(pos, r_out, dim, geom: ConeGeometry, test):
    """The deposit at the end: (result keys, profile positions m, profile heights m)."""
    mask = measure.deposit_mask(pos, r_out, dim)
    kw = dict(mask=mask)
    extents = measure.spread_extents(pos, r_out, dim, geom.centre if dim == 3 else None, **kw)
    diameters = measure.spread_diameters(pos, r_out, dim, **kw)
    spread = diameters.mean
    height = measure.deposit_height(pos, r_out, dim, geom.centre, **kw)
    prof_x, prof_h = measure.height_profile(pos, r_out, dim, geom.centre, **kw)
    d0, h0 = 2.0 * geom.bottom_radius, geom.height
    half_plate = 0.5 * test.si("base_plate_size_mm")
    p, r = pos[mask], r_out[mask]
    horizontal = p[:, :dim - 1]
    ran_off = bool(np.any(np.abs(horizontal) + r[:, None] > half_plate))
    out = {
        "spread_diameter_mm": spread * 1e3,
        "spread_diameter_max_mm": diameters.largest * 1e3,
        "spread_diameter_perpendicular_mm": (diameters.perpendicular * 1e3
                                             if diameters.perpendicular is not None else None),
        "relative_spread": spread / d0,
        "slump_mm": (h0 - height) * 1e3,
        "relative_slump": (h0 - height) / h0,
        "final_height_mm": height * 1e3,
    }
    if dim == 3:
        # the two diameters along the axes through the cone axis (D used to be their mean)
        out["spread_extents_mm"] = [e * 1e3 for e in extents]
        out["spread_diameter_angle_deg"] = float(np.degrees(diameters.angle))
    out["t500_circle_mm"] = t500_circle(geom) * 1e3
    out.update({"ran_off_plate": ran_off, "stray_elements": int((~mask).sum())})
    return out, prof_x, prof_h


def t500(history: dict, start_time: float, dim: int, geom: ConeGeometry | None = None
         ) -> float | None:
    """t500, s, from the recorded front diameter: the first time the flow front touches
    ``t500_circle(geom)`` (500 mm without ``geom``) in any direction. 3D only; None in 2D
    or when never reached."""
    if dim == 3 and "front_diameter" in history:
        circle = t500_circle(geom) if geom is not None else T500_DIAMETER
        return measure.t500(np.asarray(history["time"]), np.asarray(history["front_diameter"]),
                            circle, start_time=start_time)
    return None
