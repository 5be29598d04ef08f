"""The force pass: gravity, every listed pair, every active wall. One code path for 2D and 3D.

Inside the kernels every vector is three scalars (x, y, z); a 2D state stores (x, z) and one
rotation about y, mapped to y = 0 where the arrays are read and written — so 2D allocates no
third axis and the contact mechanics are written once. The reads and writes are spelled out
in the loops rather than put behind helpers: a jitted helper taking an array, called in the
inner loop, costs reference counting (measured ~20 % of the pair loop here). That is why
this module is longer than the ~400 lines the others keep to: the pair and wall loops stay
one flat Numba kernel for speed, and their 2D/3D and per-law branches look alike on purpose.

Per-pair history lives in arrays aligned with the half list (``hist_t`` tangential spring,
``hist_r`` rolling spring, ``hist_b`` bridge state), per-wall history in (N, W, ·) arrays.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from ..contact.bingham import bingham_interaction, bingham_rolling, bingham_tangential, paste_area
from ..contact.dispatch import normal_interaction
from ..contact.params import LAW_BINGHAM, LAW_HOOKE, LAW_TAGS, LAW_TWO_PHASE
from ..walls import wall_distance

# Float division by zero must not raise inside the hot loop (Numba's default Python error
# model adds a branch per division); NaN/Inf are caught by the guards instead. Fast-math
# without 'nnan'/'ninf', so the NaN checks stay valid.
FAST = {"contract", "arcp", "nsz", "afn"}

STATUS_OK = 0
STATUS_NONFINITE = 1     # NaN or Inf in a position, velocity or force
STATUS_OVERLAP = 2       # core overlap beyond the guard fraction of the smaller radius


@njit(cache=True, inline="always")
def _tangential(p, law, dt, k, mu, fn, m_eff, nx, ny, nz, vtx, vty, vtz, tx, ty, tz):
    """Tangential spring with history, rotated into the contact plane and capped by Coulomb
    (LAMMPS gran/hooke/history semantics). Returns (F_t, new spring)."""
    tx += vtx * dt
    ty += vty * dt
    tz += vtz * dt
    rsht = tx * nx + ty * ny + tz * nz
    shr2 = tx * tx + ty * ty + tz * tz     # |ξ|² before the projection, as LAMMPS tests it
    tx -= rsht * nx
    ty -= rsht * ny
    tz -= rsht * nz
    kt = p.kt_ratio * k
    if kt <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    ct = 0.0
    if p.tangential_damping != 0.0:
        beta = p.hooke_beta if law == LAW_HOOKE else p.beta_core
        ct = p.tangential_damping * 2.0 * beta * math.sqrt(m_eff * kt)
    fsx = -(kt * tx + ct * vtx)
    fsy = -(kt * ty + ct * vty)
    fsz = -(kt * tz + ct * vtz)
    fs2 = fsx * fsx + fsy * fsy + fsz * fsz
    cap = mu * abs(fn)
    if fs2 > cap * cap:
        # sliding: rescale the spring so that |F_t| = μ|F_n|
        if shr2 != 0.0:
            ratio = cap / math.sqrt(fs2)
            dx, dy, dz = ct * vtx / kt, ct * vty / kt, ct * vtz / kt
            tx = ratio * (tx + dx) - dx
            ty = ratio * (ty + dy) - dy
            tz = ratio * (tz + dz) - dz
            fsx *= ratio
            fsy *= ratio
            fsz *= ratio
        else:
            fsx = fsy = fsz = 0.0
    return fsx, fsy, fsz, tx, ty, tz


@njit(cache=True, inline="always")
def _rolling(dt, k, mu_r, r_star, fn, nx, ny, nz, wx, wy, wz, rx, ry, rz):
    """Elastic–plastic rolling resistance (Ai et al. 2011, model C without damping): a rolling
    spring k_r = 2.25·k·μ_r²·R*² on the relative rotation, capped at μ_r·R*·|F_n|; the twist
    component (along n) is projected out. Returns (torque on i, new spring)."""
    rx += wx * dt
    ry += wy * dt
    rz += wz * dt
    q = rx * nx + ry * ny + rz * nz
    rx -= q * nx
    ry -= q * ny
    rz -= q * nz
    kr = 2.25 * k * mu_r * mu_r * r_star * r_star
    mx, my, mz = -kr * rx, -kr * ry, -kr * rz
    mm = math.sqrt(mx * mx + my * my + mz * mz)
    cap = mu_r * r_star * abs(fn)
    if mm > cap and mm > 0.0:
        s = cap / mm
        mx *= s
        my *= s
        mz *= s
        rx, ry, rz = -mx / kr, -my / kr, -mz / kr
    return mx, my, mz, rx, ry, rz


@njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _pairs(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
           nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0, row1,
           own_end, spill_f, spill_t):
    """The pairs of rows row0 … row1 − 1, adding into ``force``/``torque``; False when the
    overlap guard tripped. A partner j ≥ ``own_end`` (a row another thread owns) gets its
    share in ``spill_f``/``spill_t`` instead (the serial pass: own_end = N, never).

    Written out flat (no per-contact helper taking the history arrays): measured 1.4–1.8×
    faster than the same arithmetic behind an inlined helper, on the settle benchmark."""
    n, dim = pos.shape
    rdim = omega.shape[1]
    for i in range(row0, row1):
        if dim == 3:
            xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        else:
            xi, yi, zi = pos[i, 0], 0.0, pos[i, 1]
        ri, di, mi = radius[i], layer[i], mass[i]
        for k in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[k]
            if dim == 3:
                xj, yj, zj = pos[j, 0], pos[j, 1], pos[j, 2]
            else:
                xj, yj, zj = pos[j, 0], 0.0, pos[j, 1]
            dx, dy, dz = xi - xj, yi - yj, zi - zj
            r2 = dx * dx + dy * dy + dz * dz
            rj = radius[j]
            h = di + layer[j]
            touch = ri + rj + h
            if r2 >= touch * touch:
                if hist_b[k] == 0:      # state 0 ⇒ zero history (contact.dispatch): nothing to do
                    continue
                if law == LAW_HOOKE:    # the contact just ended; a bridged pair goes on (zone C)
                    hist_b[k] = 0
                    for a in range(dim):
                        hist_t[k, a] = 0.0
                    for a in range(rdim):
                        hist_r[k, a] = 0.0
                    continue
            r = math.sqrt(r2)
            s_n = r - ri - rj
            if -s_n > max_overlap_fraction * min(ri, rj):
                status[0], status[1], status[2] = STATUS_OVERLAP, i, j
                return False
            inv = 1.0 / r
            nx, ny, nz = dx * inv, dy * inv, dz * inv
            mj = mass[j]
            m_eff = mi * mj / (mi + mj)
            r_star = ri * rj / (ri + rj)
            if dim == 3:
                vix, viy, viz = vel[i, 0], vel[i, 1], vel[i, 2]
            else:
                vix, viy, viz = vel[i, 0], 0.0, vel[i, 1]
            if dim == 3:
                vjx, vjy, vjz = vel[j, 0], vel[j, 1], vel[j, 2]
            else:
                vjx, vjy, vjz = vel[j, 0], 0.0, vel[j, 1]
            vx, vy, vz = vix - vjx, viy - vjy, viz - vjz
            vn = vx * nx + vy * ny + vz * nz
            if law == LAW_BINGHAM:
                fn, kk, cap, ct, f_y, active, new_b = bingham_interaction(
                    p, s_n, h, r_star, paste_area(p, r_star, ri + rj), m_eff, -vn, hist_b[k], False)
                mu, mu_r = 0.0, p.mu_roll
            else:
                fn, kk, mu, mu_r, active, new_b = normal_interaction(law, p, s_n, h, r_star, m_eff,
                                                                     -vn, hist_b[k], False)
                cap, ct, f_y = 0.0, 0.0, 0.0
            if not active:
                hist_b[k] = 0
                for a in range(dim):
                    hist_t[k, a] = 0.0
                for a in range(rdim):
                    hist_r[k, a] = 0.0
                continue
            hist_b[k] = new_b
            # lever arms to the middle of the gap; relative tangential velocity at the contact
            li = ri + 0.5 * s_n
            lj = rj + 0.5 * s_n
            if dim == 3:
                wix, wiy, wiz = omega[i, 0], omega[i, 1], omega[i, 2]
            else:
                wix, wiy, wiz = 0.0, omega[i, 0], 0.0
            if dim == 3:
                wjx, wjy, wjz = omega[j, 0], omega[j, 1], omega[j, 2]
            else:
                wjx, wjy, wjz = 0.0, omega[j, 0], 0.0
            sx, sy, sz = li * wix + lj * wjx, li * wiy + lj * wjy, li * wiz + lj * wjz
            vtx = vx - vn * nx - (sy * nz - sz * ny)
            vty = vy - vn * ny - (sz * nx - sx * nz)
            vtz = vz - vn * nz - (sx * ny - sy * nx)
            if dim == 3:
                tx, ty, tz = hist_t[k, 0], hist_t[k, 1], hist_t[k, 2]
            else:
                tx, ty, tz = hist_t[k, 0], 0.0, hist_t[k, 1]
            if law == LAW_BINGHAM:
                fsx, fsy, fsz, tx, ty, tz = bingham_tangential(dt, p.kt_ratio * kk, cap, ct,
                                                               nx, ny, nz, vtx, vty, vtz, tx, ty, tz)
            else:
                fsx, fsy, fsz, tx, ty, tz = _tangential(p, law, dt, kk, mu, fn, m_eff, nx, ny, nz,
                                                        vtx, vty, vtz, tx, ty, tz)
            if dim == 3:
                hist_t[k, 0] = tx
                hist_t[k, 1] = ty
                hist_t[k, 2] = tz
            else:
                hist_t[k, 0] = tx
                hist_t[k, 1] = tz
            fx, fy, fz = fn * nx + fsx, fn * ny + fsy, fn * nz + fsz
            if dim == 3:
                force[i, 0] += fx
                force[i, 1] += fy
                force[i, 2] += fz
            else:
                force[i, 0] += fx
                force[i, 1] += fz
            fj = force if j < own_end else spill_f
            tj = torque if j < own_end else spill_t
            if dim == 3:
                fj[j, 0] += -fx
                fj[j, 1] += -fy
                fj[j, 2] += -fz
            else:
                fj[j, 0] += -fx
                fj[j, 1] += -fz
            # torque of F_t: −l (n × F_t) on both
            cx, cy, cz = ny * fsz - nz * fsy, nz * fsx - nx * fsz, nx * fsy - ny * fsx
            if dim == 3:
                torque[i, 0] += -li * cx
                torque[i, 1] += -li * cy
                torque[i, 2] += -li * cz
            else:
                torque[i, 0] += -li * cy
            if dim == 3:
                tj[j, 0] += -lj * cx
                tj[j, 1] += -lj * cy
                tj[j, 2] += -lj * cz
            else:
                tj[j, 0] += -lj * cy
            if mu_r > 0.0:
                if dim == 3:
                    rx, ry, rz = hist_r[k, 0], hist_r[k, 1], hist_r[k, 2]
                else:
                    rx, ry, rz = 0.0, hist_r[k, 0], 0.0
                if law == LAW_BINGHAM:
                    mx, my, mz, rx, ry, rz = bingham_rolling(dt, kk, mu_r, r_star, f_y, nx, ny, nz,
                                                             wix - wjx, wiy - wjy, wiz - wjz,
                                                             rx, ry, rz)
                else:
                    mx, my, mz, rx, ry, rz = _rolling(dt, kk, mu_r, r_star, fn, nx, ny, nz,
                                                      wix - wjx, wiy - wjy, wiz - wjz, rx, ry, rz)
                if dim == 3:
                    hist_r[k, 0] = rx
                    hist_r[k, 1] = ry
                    hist_r[k, 2] = rz
                else:
                    hist_r[k, 0] = ry
                if dim == 3:
                    torque[i, 0] += mx
                    torque[i, 1] += my
                    torque[i, 2] += mz
                else:
                    torque[i, 0] += my
                if dim == 3:
                    tj[j, 0] += -mx
                    tj[j, 1] += -my
                    tj[j, 2] += -mz
                else:
                    tj[j, 0] += -my
    return True


# The pair loop compiled once per law, outside the force kernels: the serial pass and the
# parallel chunks call the same compiled loop (inlined at both, the kernel held two copies of
# it and took twice as long to compile; the call costs nothing beside a chunk of pairs).

@njit(cache=True, error_model="numpy", fastmath=FAST)
def hooke_pairs(p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0, row1,
                own_end, spill_f, spill_t):
    return _pairs(LAW_HOOKE, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                  nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0, row1,
                  own_end, spill_f, spill_t)


@njit(cache=True, error_model="numpy", fastmath=FAST)
def two_phase_pairs(p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                    nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0,
                    row1, own_end, spill_f, spill_t):
    return _pairs(LAW_TWO_PHASE, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                  nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0, row1,
                  own_end, spill_f, spill_t)


@njit(cache=True, error_model="numpy", fastmath=FAST)
def bingham_pairs(p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                  nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0, row1,
                  own_end, spill_f, spill_t):
    return _pairs(LAW_BINGHAM, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                  nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status, row0, row1,
                  own_end, spill_f, spill_t)


_PAIRS_OF_LAW = {LAW_HOOKE: hooke_pairs, LAW_TWO_PHASE: two_phase_pairs,
                 LAW_BINGHAM: bingham_pairs}


def law_pairs(law, *args):
    """The pair loop of ``law`` on ``args`` (``_pairs``'s, without the law). In a kernel whose
    law is a constant (the per-law force kernels below) the overload calls that law's loop."""
    return _PAIRS_OF_LAW[law](*args)


@overload(law_pairs)
def _law_pairs_for_constant(law, *args):
    if not isinstance(law, types.IntegerLiteral):
        return None
    loop = _PAIRS_OF_LAW[law.literal_value]

    def call(law, *args):
        return loop(*args)
    return call


@njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _walls(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
           w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
           max_overlap_fraction, status, w_force, lo, hi):
    """Every active wall against its candidate elements among rows lo … hi − 1
    (``w_idx[w_start[w]:w_start[w+1]]``,
    those within reach at the last build: ``neighbors.build_wall_candidates``): the wall is a
    grain of infinite radius and mass (R* = R_i, h = δ_i, m* = m_i); its velocity enters the
    relative velocity. ``w_force`` (W, 3) N receives the force each wall exerts on the
    elements (x, y, z; the reaction on the wall is its negative)."""
    n, dim = pos.shape
    rdim = omega.shape[1]
    nw = w_type.shape[0]
    for w in range(nw):
        w_force[w, 0] = 0.0
        w_force[w, 1] = 0.0
        w_force[w, 2] = 0.0
        if w_active[w] == 0:
            continue
        wt = w_type[w]
        g0, g1, g2 = w_geom[w, 0], w_geom[w, 1], w_geom[w, 2]
        g3, g4, g5 = w_geom[w, 3], w_geom[w, 4], w_geom[w, 5]
        ox, oy, oz = w_offset[w, 0], w_offset[w, 1], w_offset[w, 2]
        for q in range(w_start[w], w_start[w + 1]):
            i = w_idx[q]
            if i < lo or i >= hi:       # another thread's row (the parallel pass)
                continue
            if dim == 3:
                xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
            else:
                xi, yi, zi = pos[i, 0], 0.0, pos[i, 1]
            ri, di = radius[i], layer[i]
            d, nx, ny, nz = wall_distance(wt, g0, g1, g2, g3, g4, g5, ox, oy, oz, xi, yi, zi)
            s_n = d - ri
            if s_n >= di:
                if hw_b[i, w] == 0:
                    continue
                if law == LAW_HOOKE:
                    hw_b[i, w] = 0
                    for a in range(dim):
                        hw_t[i, w, a] = 0.0
                    for a in range(rdim):
                        hw_r[i, w, a] = 0.0
                    continue
            if -s_n > max_overlap_fraction * ri:
                status[0], status[1], status[2] = STATUS_OVERLAP, i, -2 - w
                return
            m_eff = mass[i]
            if dim == 3:
                vix, viy, viz = vel[i, 0], vel[i, 1], vel[i, 2]
            else:
                vix, viy, viz = vel[i, 0], 0.0, vel[i, 1]
            vx, vy, vz = vix - w_vel[w, 0], viy - w_vel[w, 1], viz - w_vel[w, 2]
            vn = vx * nx + vy * ny + vz * nz
            if law == LAW_BINGHAM:
                fn, kk, cap, ct, f_y, active, new_b = bingham_interaction(
                    p, s_n, di, ri, paste_area(p, ri, 2.0 * ri), m_eff, -vn, hw_b[i, w], True)
                mu, mu_r = 0.0, p.mu_roll
            else:
                fn, kk, mu, mu_r, active, new_b = normal_interaction(law, p, s_n, di, ri, m_eff, -vn,
                                                                     hw_b[i, w], True)
                cap, ct, f_y = 0.0, 0.0, 0.0
            if not active:
                hw_b[i, w] = 0
                for a in range(dim):
                    hw_t[i, w, a] = 0.0
                for a in range(rdim):
                    hw_r[i, w, a] = 0.0
                continue
            hw_b[i, w] = new_b
            li = ri + s_n          # lever arm to the wall surface
            if dim == 3:
                wix, wiy, wiz = omega[i, 0], omega[i, 1], omega[i, 2]
            else:
                wix, wiy, wiz = 0.0, omega[i, 0], 0.0
            sx, sy, sz = li * wix, li * wiy, li * wiz
            vtx = vx - vn * nx - (sy * nz - sz * ny)
            vty = vy - vn * ny - (sz * nx - sx * nz)
            vtz = vz - vn * nz - (sx * ny - sy * nx)
            if dim == 3:
                tx, ty, tz = hw_t[i, w, 0], hw_t[i, w, 1], hw_t[i, w, 2]
            else:
                tx, ty, tz = hw_t[i, w, 0], 0.0, hw_t[i, w, 1]
            if law == LAW_BINGHAM:
                fsx, fsy, fsz, tx, ty, tz = bingham_tangential(dt, p.kt_ratio * kk, cap, ct,
                                                               nx, ny, nz, vtx, vty, vtz, tx, ty, tz)
            else:
                fsx, fsy, fsz, tx, ty, tz = _tangential(p, law, dt, kk, mu, fn, m_eff, nx, ny, nz,
                                                        vtx, vty, vtz, tx, ty, tz)
            if dim == 3:
                hw_t[i, w, 0], hw_t[i, w, 1], hw_t[i, w, 2] = tx, ty, tz
            else:
                hw_t[i, w, 0], hw_t[i, w, 1] = tx, tz
            # the wall's share is read back from the element's force: the element's arithmetic
            # stays exactly what it was before walls reported forces (bit-identical runs)
            if dim == 3:
                f0, f1, f2 = force[i, 0], force[i, 1], force[i, 2]
                force[i, 0] += fn * nx + fsx
                force[i, 1] += fn * ny + fsy
                force[i, 2] += fn * nz + fsz
                w_force[w, 0] += force[i, 0] - f0
                w_force[w, 1] += force[i, 1] - f1
                w_force[w, 2] += force[i, 2] - f2
            else:
                f0, f2 = force[i, 0], force[i, 1]
                force[i, 0] += fn * nx + fsx
                force[i, 1] += fn * nz + fsz
                w_force[w, 0] += force[i, 0] - f0
                w_force[w, 2] += force[i, 1] - f2
            cx, cy, cz = ny * fsz - nz * fsy, nz * fsx - nx * fsz, nx * fsy - ny * fsx
            if dim == 3:
                torque[i, 0] += -li * cx
                torque[i, 1] += -li * cy
                torque[i, 2] += -li * cz
            else:
                torque[i, 0] += -li * cy
            if mu_r > 0.0:
                if dim == 3:
                    rx, ry, rz = hw_r[i, w, 0], hw_r[i, w, 1], hw_r[i, w, 2]
                else:
                    rx, ry, rz = 0.0, hw_r[i, w, 0], 0.0
                if law == LAW_BINGHAM:
                    mx, my, mz, rx, ry, rz = bingham_rolling(dt, kk, mu_r, ri, f_y, nx, ny, nz,
                                                             wix, wiy, wiz, rx, ry, rz)
                else:
                    mx, my, mz, rx, ry, rz = _rolling(dt, kk, mu_r, ri, fn, nx, ny, nz,
                                                      wix, wiy, wiz, rx, ry, rz)
                if dim == 3:
                    hw_r[i, w, 0], hw_r[i, w, 1], hw_r[i, w, 2] = rx, ry, rz
                else:
                    hw_r[i, w, 0] = ry
                if dim == 3:
                    torque[i, 0] += mx
                    torque[i, 1] += my
                    torque[i, 2] += mz
                else:
                    torque[i, 0] += my


# The wall loop compiled once per law too, called from the force pass's serial path and from
# each parallel chunk.

@njit(cache=True, error_model="numpy", fastmath=FAST)
def hooke_walls(
        p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom, w_offset,
        w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, max_overlap_fraction, status,
        w_force, lo, hi):
    _walls(LAW_HOOKE,
           p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom, w_offset,
           w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, max_overlap_fraction, status,
           w_force, lo, hi)


@njit(cache=True, error_model="numpy", fastmath=FAST)
def two_phase_walls(
        p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom, w_offset,
        w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, max_overlap_fraction, status,
        w_force, lo, hi):
    _walls(LAW_TWO_PHASE,
           p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom, w_offset,
           w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, max_overlap_fraction, status,
           w_force, lo, hi)


@njit(cache=True, error_model="numpy", fastmath=FAST)
def bingham_walls(
        p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom, w_offset,
        w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, max_overlap_fraction, status,
        w_force, lo, hi):
    _walls(LAW_BINGHAM,
           p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom, w_offset,
           w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b, max_overlap_fraction, status,
           w_force, lo, hi)


@njit(cache=True, inline="always")
def law_walls(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom,
              w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
              max_overlap_fraction, status, w_force, lo, hi):
    """The wall loop of ``law`` (a constant where this is inlined: the other branches go)."""
    if law == LAW_HOOKE:
        hooke_walls(p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom,
                    w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                    max_overlap_fraction, status, w_force, lo, hi)
    elif law == LAW_TWO_PHASE:
        two_phase_walls(p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type,
                        w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                        max_overlap_fraction, status, w_force, lo, hi)
    else:
        bingham_walls(p, dt, pos, vel, omega, radius, layer, mass, force, torque, w_type, w_geom,
                      w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                      max_overlap_fraction, status, w_force, lo, hi)


#: the cost of a listed pair whose surfaces (paste layers included) met at the last build,
#: in listed pairs apart: a contact costs 45 ns (Hooke) to 200 ns (the two-phase laws in 3D)
#: against 4 ns for a pair apart (docs/performance-log.md, "Where the time goes")
LIVE_PAIR_WEIGHT = 10


@njit(cache=True)
def balanced_chunks(nb_start, nb_j, pos_at_build, radius, layer, nc):
    """The chunk table (2, C + 1) int64 of the parallel pass for C = ``nc`` chunks: row 0 the
    chunks' rows — chunk c owns rows [0, c] … [0, c + 1] − 1 in the pair pass and in the kicks
    (``integrate.kick_drift_chunks``), so a thread mostly reads what it wrote — and row 1, per
    chunk, one past the last row its spills reach (set by the force pass, read by
    ``take_spills``). The rows are balanced by the pairs' expected cost: a pair costs 1, or
    1 + ``LIVE_PAIR_WEIGHT`` when its surfaces met at the last build
    (|x_ij| < R_i + R_j + δ_i + δ_j at ``pos_at_build``). Chunks of equal pair count (as
    before 2026-12-18) put the contacts unevenly — a deposit's dense rows beside the rows of
    elements still falling. Everything it reads is fixed between two builds (and saved in a
    checkpoint), so the chunks are too: a resumed run cuts the rows where the first did."""
    n, dim = pos_at_build.shape
    chunks = np.zeros((2, nc + 1), np.int64)
    chunks[0, nc] = n
    if nc <= 1:
        chunks[1, 0] = n
        return chunks
    cost = np.empty(n + 1)
    cost[0] = 0.0
    for i in range(n):
        acc = 0.0
        for k in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[k]
            d2 = 0.0
            for a in range(dim):
                d = pos_at_build[i, a] - pos_at_build[j, a]
                d2 += d * d
            touch = radius[i] + radius[j] + layer[i] + layer[j]
            acc += 1.0 + (LIVE_PAIR_WEIGHT if d2 < touch * touch else 0.0)
        cost[i + 1] = cost[i] + acc
    for c in range(1, nc):
        chunks[0, c] = min(max(np.searchsorted(cost, cost[n] * c / nc), chunks[0, c - 1]), n)
    for c in range(nc):
        chunks[1, c] = chunks[0, c + 1]     # no spills yet
    return chunks


@njit(cache=True, inline="always")
def take_spills(c, chunks, fbuf, tbuf, force, torque):
    """Add into chunk c's own rows what the earlier chunks' pairs spilled there (their
    ``fbuf``/``tbuf``), chunk after chunk — run by chunk c's thread, in the kick that follows
    the force pass, so the rows stay in the cache of the core that owns them (a row another
    core writes and this one reads back costs ~250 ns a cache line here). Row by row the sum
    is the one the force pass would make: its own pairs and walls first, then the spills in
    chunk order."""
    lo, hi = chunks[0, c], chunks[0, c + 1]
    dim = force.shape[1]
    rdim = torque.shape[1]
    for cp in range(c):
        for i in range(max(lo, chunks[0, cp + 1]), min(hi, chunks[1, cp])):
            for a in range(dim):
                force[i, a] += fbuf[cp, i, a]
            for a in range(rdim):
                torque[i, a] += tbuf[cp, i, a]


@njit(cache=True)
def merge_spills(chunks, fbuf, tbuf, force, torque):
    """Every chunk's ``take_spills``, serially: the forces complete after a force pass called
    alone (``compute_forces`` leaves the spills in the buffers when C > 1)."""
    for c in range(1, chunks.shape[1] - 1):
        take_spills(c, chunks, fbuf, tbuf, force, torque)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FAST)
def _force_pass(law, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                nb_start, nb_j, hist_t, hist_r, hist_b, walls, max_overlap_fraction, status,
                fbuf, tbuf, w_force, chunks):
    """Gravity, every pair and every wall into force/torque; serial, or in C = fbuf.shape[0] > 1
    chunks of rows (``chunks``: ``balanced_chunks``, set once per list build) run in
    parallel. A chunk owns its rows: it sets
    their gravity, adds its pairs and its rows' walls into them directly (each element's wall
    history is its own; each chunk reports its walls' forces apart, summed in chunk order);
    a pair reaching a later chunk's row j
    (the half list has j > i) adds j's share into the chunk's buffer ``fbuf[c]``, of which
    only the rows past the chunk's end that its pairs reach are zeroed (their end goes to
    ``chunks[1, c]``). The spills are left in the buffers: the owner of each row adds them
    (``take_spills``, in chunk order) in the kick that follows, or ``merge_spills`` — so
    results depend on C, never on thread scheduling, and no thread zeroes or reads a
    full-length buffer (issue 10; docs/performance-log.md)."""
    # the walls' arrays come as one tuple: a call with more than 30 arguments compiles to a
    # *args call (CPython's stack guideline), which Numba cannot inline
    w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b = walls
    n, dim = pos.shape
    rdim = omega.shape[1]
    nc = fbuf.shape[0]
    if nc <= 1:
        for i in range(n):
            m = mass[i]
            if dim == 3:
                force[i, 0], force[i, 1], force[i, 2] = m * gx, m * gy, m * gz
                torque[i, 0], torque[i, 1], torque[i, 2] = 0.0, 0.0, 0.0
            else:
                force[i, 0], force[i, 1] = m * gx, m * gz
                torque[i, 0] = 0.0
        # rows from np.int64(0), not the literal 0: the chunks' call types its rows as int64,
        # and one signature means one compiled pair loop
        if law_pairs(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                     nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status,
                     np.int64(0), n, n, force, torque):
            law_walls(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                      w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r,
                      hw_b, max_overlap_fraction, status, w_force, 0, n)
        return
    bounds = chunks[0]
    nw = w_type.shape[0]
    wf = np.zeros((nc, nw, 3))
    oks = np.ones(nc, np.bool_)
    for c in prange(nc):
        lo, hi = bounds[c], bounds[c + 1]
        for i in range(lo, hi):
            m = mass[i]
            if dim == 3:
                force[i, 0], force[i, 1], force[i, 2] = m * gx, m * gy, m * gz
            else:
                force[i, 0], force[i, 1] = m * gx, m * gz
            for a in range(rdim):
                torque[i, a] = 0.0
        top = hi
        for k in range(nb_start[lo], nb_start[hi]):
            if nb_j[k] >= top:
                top = nb_j[k] + 1
        chunks[1, c] = top           # one past the last row its spills reach
        fb = fbuf[c]
        tb = tbuf[c]
        for i in range(hi, top):
            for a in range(dim):
                fb[i, a] = 0.0
            for a in range(rdim):
                tb[i, a] = 0.0
        oks[c] = law_pairs(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                           nb_start, nb_j, hist_t, hist_r, hist_b, max_overlap_fraction, status,
                           lo, hi, hi, fb, tb)
        if oks[c]:
            law_walls(law, p, dt, pos, vel, omega, radius, layer, mass, force, torque,
                      w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r,
                      hw_b, max_overlap_fraction, status, wf[c], lo, hi)
    if oks.all():
        for w in range(nw):
            for a in range(3):
                acc = 0.0
                for c in range(nc):
                    acc += wf[c, w, a]
                w_force[w, a] = acc


# One compiled kernel per law, each with its law as a compile-time constant: the compiler
# prunes the other laws' branches from the inlined pair and wall loops, and a run compiles only
# the kernel of the law it uses. (One kernel branching over the three laws held three copies of
# the loops and took ~5 min to compile — half of a cold CI run, paid again in every new cache.)
# Their arguments are ``compute_forces``'s, without the law.

@njit(cache=True, error_model="numpy", fastmath=FAST, parallel=True)
def hooke_forces(p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                 nb_start, nb_j, hist_t, hist_r, hist_b,
                 w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                 max_overlap_fraction, status, fbuf, tbuf, w_force, chunks):
    walls = (w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b)
    _force_pass(LAW_HOOKE, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                nb_start, nb_j, hist_t, hist_r, hist_b, walls, max_overlap_fraction, status,
                fbuf, tbuf, w_force, chunks)


@njit(cache=True, error_model="numpy", fastmath=FAST, parallel=True)
def two_phase_forces(p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                     nb_start, nb_j, hist_t, hist_r, hist_b,
                     w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                     max_overlap_fraction, status, fbuf, tbuf, w_force, chunks):
    walls = (w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b)
    _force_pass(LAW_TWO_PHASE, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force,
                torque, nb_start, nb_j, hist_t, hist_r, hist_b, walls, max_overlap_fraction, status,
                fbuf, tbuf, w_force, chunks)


@njit(cache=True, error_model="numpy", fastmath=FAST, parallel=True)
def bingham_forces(p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                   nb_start, nb_j, hist_t, hist_r, hist_b,
                   w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                   max_overlap_fraction, status, fbuf, tbuf, w_force, chunks):
    walls = (w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b)
    _force_pass(LAW_BINGHAM, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque,
                nb_start, nb_j, hist_t, hist_r, hist_b, walls, max_overlap_fraction, status,
                fbuf, tbuf, w_force, chunks)


#: the force kernel of each law, by its ``LAW_*`` number
FORCE_KERNELS = {LAW_HOOKE: hooke_forces, LAW_TWO_PHASE: two_phase_forces,
                 LAW_BINGHAM: bingham_forces}
_KERNEL_OF_TAG = {type(LAW_TAGS[law]): kernel for law, kernel in FORCE_KERNELS.items()}


def law_forces(law_tag, *args):
    """The force kernel of the law ``law_tag`` (a ``contact.params.LAW_TAGS`` value) on ``args``
    (``compute_forces``'s, without the law). Inside a kernel the choice is made when the caller
    is compiled — the caller holds a call to that one kernel (the overload below)."""
    _KERNEL_OF_TAG[type(law_tag)](*args)


@overload(law_forces)
def _law_forces_for_tag(law_tag, *args):
    kernel = _KERNEL_OF_TAG.get(getattr(law_tag, "instance_class", None))
    if kernel is None:
        return None

    def call(law_tag, *args):
        kernel(*args)
    return call


def compute_forces(law, *args):
    """Zero forces, add gravity (g = (gx, gy, gz) m/s²), every listed pair and every active wall.

    Walls: w_offset (W, 3) m and w_vel (W, 3) m/s (their current displacement and velocity;
    the wall's velocity enters the relative velocity, so a lifted cone drags on the grains).

    Writes force (N, D) N and torque (N, R) N·m; updates pair and wall histories in place.
    status (4,) int64: on trouble [code, element, other element or -1 (wall: −2 − w), 0].
    fbuf (C, N, D), tbuf (C, N, R): per-chunk buffers of the parallel pair pass; C = 1 (shape
    (1, 0, D) will do) runs serially. chunks (2, C + 1) int64: the chunk table
    (``balanced_chunks``; read, and its spill ends written, only when C > 1: the spills then
    stay in fbuf/tbuf until ``merge_spills`` or the next kick adds them). w_force (W, 3) N: the force each wall exerts on the
    elements at this step (set by the wall pass; left as it was if the pair pass tripped a
    guard).

    From Python: the kernel of ``law`` (``FORCE_KERNELS``) with the rest of the arguments:
    p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force, torque, nb_start, nb_j,
    hist_t, hist_r, hist_b, w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t,
    hw_r, hw_b, max_overlap_fraction, status, fbuf, tbuf, w_force, chunks."""
    FORCE_KERNELS[law](*args)
