"""What the V-funnel scene measures beyond the discharge watch (docs/vfunnel.md): the EN 206
class of a flow time, the steady discharge rate, whether one can see down through the
outlet, the bulk density of the settled filling, Beverloo's reference rate for the same
outlet (``references``), and the verdict in words."""
from __future__ import annotations

import numpy as np

from ... import references
from .geometry import FunnelGeometry

#: EN 206 V-funnel classes: VF1 t_v < 9.0 s, VF2 9.0 s ≤ t_v ≤ 25.0 s (docs/vfunnel.md).
VF1_BELOW_S = 9.0
VF2_UP_TO_S = 25.0
#: The steady discharge rate is the slope of the discharged mass between these fractions
#: of the total (the middle of the discharge: past the start-up, before the tail).
STEADY_WINDOW = (0.2, 0.7)
#: Beverloo's constants used for the reference rate (references.beverloo_mass_flow_rate).
BEVERLOO_C = 1.03
BEVERLOO_K = 1.5


def vf_class(flow_time_s: float | None) -> str | None:
    """EN 206 V-funnel class of a flow time: "VF1" below 9.0 s, "VF2" from 9.0 to 25.0 s,
    None above 25 s or without a time (blocked, not finished)."""
    if flow_time_s is None:
        return None
    if flow_time_s < VF1_BELOW_S:
        return "VF1"
    if flow_time_s <= VF2_UP_TO_S:
        return "VF2"
    return None


def steady_discharge_rate(times, mass_left, total_mass: float, window=STEADY_WINDOW):
    """Mass-flow rate, kg/s, in the middle of the discharge: the least-squares slope of the
    discharged mass M − m_left(t) over the samples where it lies between window[0] and
    window[1] of the total. None when fewer than 3 samples fall in the window."""
    t = np.asarray(times, float)
    out = total_mass - np.asarray(mass_left, float)
    sel = (out >= window[0] * total_mass) & (out <= window[1] * total_mass)
    if sel.sum() < 3:
        return None
    slope = np.polyfit(t[sel], out[sel], 1)[0]
    return float(slope)


def outlet_clear(pos, outer_radius, geom: FunnelGeometry, gate_level: float = 0.0,
                 samples: int = 64) -> bool:
    """True when one can see vertically down through the outlet past every element above the
    gate level (EN 12350-9 stops its clock at the first such view): some point of the outlet
    cross-section — sampled on a grid of ``samples`` points across the width (and as many
    along the depth in 3D) — lies outside every element's horizontal outline (2D: the
    interval x ± r; 3D: the disc of radius r about (x, y))."""
    above = pos[:, -1] > gate_level
    p, r = pos[above], np.asarray(outer_radius)[above]
    half = 0.5 * geom.outlet_width
    near = np.abs(p[:, 0]) < half + r
    p, r = p[near], r[near]
    xs = (np.arange(samples) + 0.5) / samples * geom.outlet_width - half
    if geom.dimension == 2:
        points = xs[:, None]
    else:
        ys = (np.arange(samples) + 0.5) / samples * geom.depth
        points = np.stack([g.ravel() for g in np.meshgrid(xs, ys, indexing="ij")], axis=1)
    covered = np.zeros(len(points), bool)
    for k in range(0, len(p), 256):          # 256 elements × the grid at a time
        c, rc = p[k:k + 256, : geom.dimension - 1], r[k:k + 256]
        d2 = ((points[None, :, :] - c[:, None, :]) ** 2).sum(axis=2)
        covered |= (d2 <= (rc * rc)[:, None]).any(axis=0)
        if covered.all():
            return False
    return True


def bulk_density(pos, mass, geom: FunnelGeometry, thickness: float | None) -> float | None:
    """Bulk density of the settled filling, kg/m³: the mass of the elements whose centres
    lie in a window over the upper outlet and the lower taper (|x| < w_o/2, h_o/2 < z <
    h_o + h_t/4, clipped to the fill height) over the window's volume (2D: area × the disc
    thickness). Away from the free surface; the side walls' loose layer weighs in as it
    does at the outlet. None when the window holds nothing."""
    z0 = 0.5 * geom.outlet_height
    z1 = min(geom.outlet_height + 0.25 * geom.taper_height, 0.8 * geom.fill_height)
    half = 0.5 * geom.outlet_width
    if z1 <= z0:
        return None
    sel = (np.abs(pos[:, 0]) < half) & (pos[:, -1] > z0) & (pos[:, -1] < z1)
    if not sel.any():
        return None
    volume = geom.outlet_width * (z1 - z0) * (geom.depth if geom.dimension == 3 else thickness)
    return float(np.sum(mass[sel]) / volume)


def beverloo_rate(bulk_density: float | None, geom: FunnelGeometry, core_diameter: float,
                  g: float, thickness: float | None) -> float | None:
    """Beverloo's rate, kg/s, for the funnel's outlet and the settled bulk density (2D: per
    unit depth times the disc thickness); None without a bulk density."""
    if bulk_density is None:
        return None
    dim = geom.dimension
    rate = references.beverloo_mass_flow_rate(
        bulk_density, geom.outlet_width, core_diameter, dim,
        outlet_length=geom.depth if dim == 3 else None, g=g, C=BEVERLOO_C, k=BEVERLOO_K)
    if dim == 2:
        rate *= thickness      # per unit depth → the slab of disc thickness
    return rate


def verdict(ended_by, flow_time, cls, mass_left, total_mass, clear, flow_time_mass=None) -> str:
    if ended_by == "empty" and flow_time is None:
        return (f"self-compacting: empty by mass after {flow_time_mass:.2f} s, but the outlet "
                f"stayed covered from above (no t_v, no VF class)")
    if ended_by == "empty":
        return (f"self-compacting: empty after t_v = {flow_time:.2f} s, "
                + (f"class {cls}" if cls else "slower than VF2 (> 25 s): no VF class"))
    if ended_by == "blocked":
        where = ("stuck to the walls, the outlet clear" if clear else "arched over the outlet")
        return (f"not self-compacting: blocked with {mass_left:.4g} kg "
                f"({100 * mass_left / total_mass:.1f} %) left in the funnel, {where}")
    if ended_by == "gate_closed":
        return "no verdict: the gate stayed shut (control run)"
    return (f"no verdict: still discharging at max_time_s with {mass_left:.4g} kg "
            f"({100 * mass_left / total_mass:.1f} %) left")
