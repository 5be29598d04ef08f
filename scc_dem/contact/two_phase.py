"""The paper's two-phase law: four zones of the normal force (PHYSICS §3).

S_n = |x_ij| − R_i − R_j (surface distance between the cores), h = δ_i + δ_j, R* = R_iR_j/(R_i+R_j).

  zone A  S_n < 0            F = F_B0 + k_A·(−S_n)
  zone B  0 ≤ S_n < h        F linear from F_B0 (S_n = 0) to −F_B1 (S_n = h)
  zone C  h ≤ S_n < S_rup    F = −F_B1·(S_rup − S_n)/(S_rup − h)   (bridge intact only)
  zone D  otherwise          F = 0

F_B0 = α0·Cs·πR*², F_B1 = α1·Cs·πR*²; S_rup after Lian et al. (1993). A bridge forms when the
layers first touch (S_n < h) and breaks at S_n ≥ S_rup; it is per-pair state. Against a wall
R* = R_i and h = δ_i.

Bridge state per pair (int8): 0 none; 1 forming (only with a cohesion ramp: the attraction
is scaled by (h − S_n)/(ramp·h) until the pair first reaches S_n ≤ h(1 − ramp)); 2 intact.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

ZONE_A = 0
ZONE_B = 1
ZONE_C = 2
ZONE_D = 3

BRIDGE_NONE = 0
BRIDGE_FORMING = 1
BRIDGE_INTACT = 2


@njit(cache=True, inline="always")
def two_phase_elastic(p, s_n, h, r_star, bridge):
    """Elastic part of the normal force, with the paste contact area πR*² (PHYSICS §3).

    Returns (force N, positive repulsive; local stiffness N/m; zone; new bridge state).
    The local stiffness is k_A in zone A and (F_B0 + F_B1)/h in zones B and C (the slope that
    sets the time step and the damping); 0 in zone D.
    """
    return two_phase_elastic_area(p, s_n, h, r_star, math.pi * r_star * r_star, bridge)


@njit(cache=True, inline="always")
def two_phase_elastic_area(p, s_n, h, r_star, area, bridge):
    """``two_phase_elastic`` with the paste contact area given (m²): F_B0 = α0·Cs·area,
    F_B1 = α1·Cs·area (the 2D discs of the yield-stress law use a thickness-consistent area,
    contact.bingham.paste_area); R* still sets the bridge volume and rupture distance."""
    fb0 = p.alpha0 * p.cs * area
    fb1 = p.alpha1 * p.cs * area
    k_b = (fb0 + fb1) / h if h > 0.0 else 0.0
    if s_n < 0.0:
        return fb0 + p.k_a * (-s_n), p.k_a, ZONE_A, BRIDGE_INTACT
    if s_n < h:
        new = bridge
        if bridge == BRIDGE_NONE:
            new = BRIDGE_FORMING if p.ramp > 0.0 else BRIDGE_INTACT
        f = fb0 - (fb0 + fb1) * s_n / h
        if new == BRIDGE_FORMING:
            if s_n <= h * (1.0 - p.ramp):
                new = BRIDGE_INTACT
            elif f < 0.0:
                f *= (h - s_n) / (p.ramp * h)
        return f, k_b, ZONE_B, new
    if bridge == BRIDGE_INTACT:
        vb = 2.0 * math.pi * r_star * (0.5 * h) ** 2
        # np.cbrt, not vb ** (1/3): a cube root costs a fraction of a general power
        s_rup = h + p.rupture_factor * np.cbrt(vb)
        if s_n < s_rup:
            return -fb1 * (s_rup - s_n) / (s_rup - h), k_b, ZONE_C, BRIDGE_INTACT
    return 0.0, 0.0, ZONE_D, BRIDGE_NONE


def two_phase_force(p, s_n, h, r_star, bridge=BRIDGE_INTACT):
    """Python-level convenience: the static force at S_n for a pair with the given bridge state."""
    return two_phase_elastic.py_func(p, s_n, h, r_star, bridge)[0]
