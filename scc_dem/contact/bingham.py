"""The two-phase element with a yield-stress (Bingham) paste: the default law.

Why: with Coulomb friction on every contact (the paper's law, ``two_phase``) the assembly's
shear strength grows with the pressure (≈ μ·ρgH, kilopascals at the bottom of the cone) while
the paste bond adds a few pascals, so the mixture behaves as a frictional pile and the spread
hardly depends on the paste (PHYSICS §4, measured in slice 1). Fresh SCC is a yield-stress
fluid: where only the paste layers of two elements touch, the contact yields at the paste's
stress times the contact area, whatever the normal force; friction acts only where the cores
touch (as in Ramyar & Cusatis' discrete fresh-concrete model, J. Eng. Mech. 148(2), 2022,
which keeps friction only between aggregate cores).

Normal: the four zones of ``two_phase`` (F_B0 = α0·Cs·A, F_B1 = α1·Cs·A, Lian's S_rup), with
the paste contact area

    A = πR*²                       (3D; against a wall R* = R_i)
    A = πR*² · t / (R_i + R_j)     (2D discs of thickness t; wall: R_j = R_i)

so that in 2D a contact carries the force its share of a slab of thickness t carries in 3D
(on a lattice of spacing 2R a 3D contact serves an area (2R)², a 2D one 2R·t).

Tangential, on every contact of the bridge (zones A, B, C):

    F_t = F_e − c_t·v_t                 v_t the relative tangential velocity at the contact
    dF_e = −k_t·v_t·dt,  |F_e| ≤ F_cap   (an elastic–plastic element; F_e is the stored history)
    F_cap = F_y + μ·k_A·max(0, −S_n)     F_y = α_y·Cs·A: the paste's yield; μ = μ_core (μ_wall
                                         against a wall) on the part of the load the cores carry
    c_t = η·A/h + 2β√(m*·k_t)            the paste film of thickness h sheared at v_t/h, and the
                                         contact dashpot of the restitution coefficient

so a sheared paste contact gives τ = τ_y + η·γ̇ per unit area (Bingham). The stored quantity is
the elastic force itself, not a spring elongation: when a contact changes zone its stiffness
jumps (k_A/k_B ~ 10²–10⁴) and a stored elongation would turn into a force jump; the force
is continuous (incremental form, as LIGGGHTS stores its shear history).

Against a wall, the paste's yield F_y — and, in zones B and C, the contact's tangential
dashpot, which damps the spring capped at it — is scaled by ``wall_yield_share``, and the
bridge's pull (the attractive part of the normal force) by ``wall_cohesion_share`` (1: a wall
holds the paste as a grain does; 0, 0: the paste slips on a dampened wall, as EN 12350-9
prepares the funnel). The film's drag η·A/h stays, scaled by ``wall_film_share`` (default 1):
the slipping paste slides over a viscous layer (a Navier slip law) whose viscosity is that
share of the paste's; where the cores touch (zone A) their friction μ_wall and the dashpot
stay. Measured in the 2D V-funnel (docs/vfunnel.md): with the dashpot unshared a
file of elements crept down the walls at 8–20 mm/s after the outlet had cleared; with the
film's drag shared too the funnel drained in 2.5 s for both N1 and N4, the walls frictionless.

Rolling: dM = −k_r·ω_rel·dt, |M| ≤ μ_r·R*·F_y, k_r = 2.25·μ_r²·R*²·k (Ai et al. 2011 model
C, with the paste's yield instead of the normal force in the cap: the paste bridge resists
rolling, and that resistance does not grow with pressure either — measured with the
rheometer, a cap that grew with the cores' load made the assembly twice as frictional).
"""
from __future__ import annotations

import math

from numba import njit

from .two_phase import ZONE_A, ZONE_D, two_phase_elastic_area


@njit(cache=True, inline="always")
def paste_area(p, r_star, r_sum):
    """Paste contact area A, m²: πR*² in 3D, πR*²·t/(R_i + R_j) in 2D (t = ``thickness_2d``)."""
    a = math.pi * r_star * r_star
    if p.thickness_2d > 0.0:
        a *= p.thickness_2d / r_sum
    return a


@njit(cache=True, inline="always")
def bingham_interaction(p, s_n, h, r_star, area, m_eff, vn, bridge, wall):
    """Normal force and the tangential law's limits for one contact.

    s_n: core surface distance, m; h: layer sum, m; area: paste contact area, m²; m_eff: kg;
    vn: approach speed, m/s (> 0 approaching); bridge: per-pair state; wall: against a wall.
    Returns (F_n N (positive repulsive, damping included), k_local N/m, F_cap N, c_t N·s/m,
    F_y N, active, new pair state)."""
    if s_n >= h and bridge == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, False, 0
    f, k, zone, new = two_phase_elastic_area(p, s_n, h, r_star, area, bridge)
    if zone == ZONE_D:
        return 0.0, 0.0, 0.0, 0.0, 0.0, False, 0
    f_y = p.alpha_yield * p.cs * area
    if wall:
        # a wall's own share of the paste's shear and pull (paste.wall_yield_share,
        # wall_cohesion_share): a dampened steel wall lets the paste slip on it
        f_y *= p.wall_yield_share
        if f < 0.0:
            f *= p.wall_cohesion_share
    inv_h = 1.0 / h if h > 0.0 else 0.0
    film = p.viscosity * area * inv_h
    if wall:
        # the wall's slip layer has its own share of the film's viscosity
        # (paste.wall_film_share: a dampened funnel's layer is wetter than the paste)
        film *= p.wall_film_share
    # one square root serves both dashpots: √(m*·k_t) = √k_ratio·√(m*·k)
    root = math.sqrt(m_eff * k)
    dashpot = p.tangential_damping * 2.0 * p.beta_core * math.sqrt(p.kt_ratio) * root
    if wall and zone != ZONE_A:
        # off the cores the tangential spring is capped at the wall's share of F_y, and the
        # contact's dashpot (which damps that spring, it is not the paste's) goes with it; the
        # film's drag stays: a slipping paste slides over a viscous layer (Navier slip)
        dashpot *= p.wall_yield_share
    ct = film + dashpot
    if zone == ZONE_A:
        c = 2.0 * p.beta_core * root
        mu = p.mu_wall if wall else p.mu_core
        cap = f_y + mu * p.k_a * (-s_n)
    else:
        if p.viscosity > 0.0:
            # Reynolds squeeze film between the layers, evaluated at the layer thickness
            c = 6.0 * math.pi * p.viscosity * r_star * r_star * inv_h
        else:
            c = 2.0 * p.beta_paste * root
        cap = f_y
    return f + c * vn, k, cap, ct, f_y, True, new


@njit(cache=True, inline="always")
def bingham_tangential(dt, kt, cap, ct, nx, ny, nz, vtx, vty, vtz, ex, ey, ez):
    """The tangential force F_t = F_e − c_t·v_t and the new stored elastic force F_e.

    (ex, ey, ez): the stored F_e, N, turned into the current contact plane with its magnitude
    kept, then incremented by −k_t·v_t·dt and capped at F_cap."""
    en = ex * nx + ey * ny + ez * nz
    m0 = ex * ex + ey * ey + ez * ez
    ex -= en * nx
    ey -= en * ny
    ez -= en * nz
    m1 = ex * ex + ey * ey + ez * ez
    if m1 > 0.0:
        s = math.sqrt(m0 / m1)
        ex *= s
        ey *= s
        ez *= s
    ex -= kt * vtx * dt
    ey -= kt * vty * dt
    ez -= kt * vtz * dt
    m2 = ex * ex + ey * ey + ez * ez
    if m2 > cap * cap:
        s = cap / math.sqrt(m2) if m2 > 0.0 else 0.0
        ex *= s
        ey *= s
        ez *= s
    return ex - ct * vtx, ey - ct * vty, ez - ct * vtz, ex, ey, ez


@njit(cache=True, inline="always")
def bingham_rolling(dt, k, mu_r, r_star, cap, nx, ny, nz, wx, wy, wz, mx, my, mz):
    """Rolling torque on i and the new stored torque: dM = −k_r·ω_rel·dt with the twist (the
    component along n) removed, |M| ≤ μ_r·R*·cap (the caller passes F_y)."""
    q = mx * nx + my * ny + mz * nz
    mx -= q * nx
    my -= q * ny
    mz -= q * nz
    q = wx * nx + wy * ny + wz * nz
    wx -= q * nx
    wy -= q * ny
    wz -= q * nz
    kr = 2.25 * k * mu_r * mu_r * r_star * r_star
    mx -= kr * wx * dt
    my -= kr * wy * dt
    mz -= kr * wz * dt
    lim = mu_r * r_star * cap
    mm = mx * mx + my * my + mz * mz
    if mm > lim * lim:
        s = lim / math.sqrt(mm) if mm > 0.0 else 0.0
        mx *= s
        my *= s
        mz *= s
    return mx, my, mz, mx, my, mz


def bingham_static_limit(p, s_n, h, r_star, r_sum):
    """Python-level: the tangential cap F_cap (N) of a resting contact at S_n (for tests and
    docs)."""
    area = paste_area.py_func(p, r_star, r_sum)
    out = bingham_interaction.py_func(p, s_n, h, r_star, area, 1.0, 0.0, 2, False)
    return out[2]


__all__ = ["paste_area", "bingham_interaction", "bingham_tangential", "bingham_rolling",
           "bingham_static_limit", "ZONE_A"]
