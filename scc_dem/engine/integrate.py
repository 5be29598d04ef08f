"""Velocity-Verlet integration of translation and rotation, many steps per kernel call.

One step, in order (as LAMMPS fix nve/sphere, so the dashpot sees the half-kicked velocity):
  1. half kick   v += ½dt·F/m,  ω += ½dt·τ/I
  2. drift       x += dt·v;  walls move by dt·(their velocity)   (1 and 2 in one pass)
  3. neighbours  rebuild the pair list (carrying pair history over) and the walls' candidate
                 elements when some element or wall moved > skin/2 (with threads, the builds
                 split over them: ``neighbors.*_chunks``, the same lists to the element)
  4. forces      gravity + pairs + walls (``forces.compute_forces``)
  5. half kick   v += ½dt·F/m,  ω += ½dt·τ/I
Python calls ``advance`` for a chunk of steps between events (writers, schedule, guards), so the
interpreter is out of the hot loop. Inside a chunk the closing half kick of one step and the
opening half kick of the next are one kick (the same force: algebraically the same scheme, one
pass over the arrays fewer); the chunk ends with the closing half kick, so observers see
velocities in step with positions.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .forces import STATUS_NONFINITE, STATUS_OK, balanced_chunks, law_forces, take_spills
from .neighbors import (build_neighbor_list, build_neighbor_list_chunks, build_wall_candidates,
                        build_wall_candidates_chunks, transfer_history, transfer_history_chunks,
                        walls_moved)


@njit(cache=True, inline="always")
def _half_kick_rows(vel, omega, force, torque, mass, inertia, half_dt, lo, hi):
    dim = vel.shape[1]
    rdim = omega.shape[1]
    for i in range(lo, hi):
        a = half_dt / mass[i]
        for c in range(dim):
            vel[i, c] += a * force[i, c]
        b = half_dt / inertia[i]
        for c in range(rdim):
            omega[i, c] += b * torque[i, c]


@njit(cache=True)
def half_kick(vel, omega, force, torque, mass, inertia, half_dt):
    _half_kick_rows(vel, omega, force, torque, mass, inertia, half_dt, 0, vel.shape[0])


@njit(cache=True, inline="always")
def _kick_drift_rows(pos, vel, omega, force, torque, mass, inertia, kick_dt, dt, pos_at_build,
                     half_skin, lo, hi):
    dim = vel.shape[1]
    rdim = omega.shape[1]
    lim = half_skin * half_skin
    moved = False
    for i in range(lo, hi):
        a = kick_dt / mass[i]
        d2 = 0.0
        for c in range(dim):
            v = vel[i, c] + a * force[i, c]
            vel[i, c] = v
            x = pos[i, c] + dt * v
            pos[i, c] = x
            d = x - pos_at_build[i, c]
            d2 += d * d
        if not d2 <= lim:
            moved = True
        b = kick_dt / inertia[i]
        for c in range(rdim):
            omega[i, c] += b * torque[i, c]
    return moved


@njit(cache=True)
def kick_drift(pos, vel, omega, force, torque, mass, inertia, kick_dt, dt, pos_at_build, half_skin):
    """Kick by ``kick_dt`` then drift by ``dt``, in one pass over the arrays (steps 1 and 2;
    inside a chunk the previous step's closing half kick is folded in: kick_dt = dt). Returns
    True when some element has now moved more than half the skin since the last build, or is
    not finite (the neighbour criterion of ``neighbors.needs_rebuild``, in the same pass)."""
    return _kick_drift_rows(pos, vel, omega, force, torque, mass, inertia, kick_dt, dt,
                            pos_at_build, half_skin, 0, vel.shape[0])


@njit(cache=True, parallel=True)
def kick_drift_chunks(chunks, spills, fbuf, tbuf, pos, vel, omega, force, torque, mass, inertia,
                      kick_dt, dt, pos_at_build, half_skin):
    """``kick_drift`` with the rows split into the pair pass's chunks (``chunks``, from
    ``forces.balanced_chunks``: chunk c owns rows chunks[0, c] … chunks[0, c + 1] − 1), one per
    thread: each thread first adds, when ``spills``, what the last force pass left for its
    rows in the earlier chunks' buffers (``forces.take_spills``), then kicks and drifts the
    rows whose forces it summed, so the two cores exchange only the rows at the chunks' edges
    (a cache line between this machine's two cores costs ~250 ns one way;
    docs/performance-log.md). The chunks' "moved" flags are summed
    as a reduction (each thread its own copy), not written side by side into one array."""
    nc = chunks.shape[1] - 1
    moved = 0
    for c in prange(nc):
        if spills:
            take_spills(c, chunks, fbuf, tbuf, force, torque)
        moved += int(_kick_drift_rows(pos, vel, omega, force, torque, mass, inertia, kick_dt, dt,
                                      pos_at_build, half_skin, chunks[0, c], chunks[0, c + 1]))
    return moved > 0


@njit(cache=True, parallel=True)
def half_kick_chunks(chunks, fbuf, tbuf, vel, omega, force, torque, mass, inertia, half_dt):
    """``half_kick`` over the pair pass's chunks, each adding its spills first
    (``kick_drift_chunks``): the forces are complete again when it returns."""
    nc = chunks.shape[1] - 1
    for c in prange(nc):
        take_spills(c, chunks, fbuf, tbuf, force, torque)
        _half_kick_rows(vel, omega, force, torque, mass, inertia, half_dt, chunks[0, c],
                        chunks[0, c + 1])


@njit(cache=True)
def drift(pos, vel, dt):
    n, dim = pos.shape
    for i in range(n):
        for c in range(dim):
            pos[i, c] += dt * vel[i, c]


@njit(cache=True)
def all_finite(a):
    for v in a.ravel():
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def advance(n_steps, law_tag, p, dt, gx, gy, gz,
            pos, vel, omega, radius, layer, mass, inertia, force, torque,
            nb_start, nb_j, hist_t, hist_r, hist_b, pos_at_build, half_skin, reach, cell_size,
            w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, w_offset_at_build,
            hw_t, hw_r, hw_b, max_overlap_fraction, status, fbuf, tbuf, w_force, w_impulse):
    """Advance ``n_steps`` velocity-Verlet steps (see the module docstring for the order) under
    the law ``law_tag`` (``contact.params.LAW_TAGS[law]``: compiled once per law, for that law).

    Returns (steps done, rebuilds, nb_start, nb_j, hist_t, hist_r, hist_b, w_start, w_idx):
    the neighbour and wall-candidate lists and the history arrays are new objects after a
    rebuild. On trouble it stops after the force
    pass of the offending step with ``status`` set (see ``forces``). ``w_force`` (W, 3) N
    holds the walls' forces on the elements at the last step; ``w_impulse`` (W, 3) N·s
    accumulates them × dt, so a monitor reads a wall's mean force over any interval."""
    rebuilds = 0
    half = 0.5 * dt
    nc = fbuf.shape[0]      # > 1: the threads' chunks own their rows in the kicks too
    # the chunks' rows, set again at each rebuild (a function of the list and the positions
    # at its build only, so a chunk of steps begun anywhere between two builds cuts the same);
    # the force pass leaves its spills for the next kick to add (the forces this call starts
    # from are complete: the last call's closing half kick, or Simulation._forces, added them)
    chunks = balanced_chunks(nb_start, nb_j, pos_at_build, radius, layer, nc)
    for s in range(n_steps):
        # the closing half kick of step s−1 and the opening one of step s, as one kick
        if nc > 1:
            moved = kick_drift_chunks(chunks, s > 0, fbuf, tbuf, pos, vel, omega, force, torque,
                                      mass, inertia, half if s == 0 else dt, dt, pos_at_build,
                                      half_skin)
        else:
            moved = kick_drift(pos, vel, omega, force, torque, mass, inertia,
                               half if s == 0 else dt, dt, pos_at_build, half_skin)
        for w in range(w_type.shape[0]):
            for c in range(3):
                w_offset[w, c] += dt * w_vel[w, c]
        if moved or walls_moved(w_offset, w_offset_at_build, half_skin):
            if not all_finite(pos):
                status[0] = STATUS_NONFINITE
                return s, rebuilds, nb_start, nb_j, hist_t, hist_r, hist_b, w_start, w_idx
            # the lists are the same arrays whichever builds run (neighbors: the chunked
            # builds give the serial result); with threads they are built in parallel
            if nc > 1:
                new_start, new_j = build_neighbor_list_chunks(pos, radius, reach, cell_size, nc)
                hist_t, hist_r, hist_b = transfer_history_chunks(nb_start, nb_j, hist_t, hist_r,
                                                                 hist_b, new_start, new_j, nc)
                w_start, w_idx = build_wall_candidates_chunks(pos, radius, reach, w_type, w_geom,
                                                              w_offset, w_active, nc)
            else:
                new_start, new_j = build_neighbor_list(pos, radius, reach, cell_size)
                hist_t, hist_r, hist_b = transfer_history(nb_start, nb_j, hist_t, hist_r, hist_b,
                                                          new_start, new_j)
                w_start, w_idx = build_wall_candidates(pos, radius, reach, w_type, w_geom,
                                                       w_offset, w_active)
            nb_start, nb_j = new_start, new_j
            pos_at_build[:, :] = pos
            if nc > 1:
                chunks = balanced_chunks(nb_start, nb_j, pos_at_build, radius, layer, nc)
            w_offset_at_build[:, :] = w_offset
            rebuilds += 1
        law_forces(law_tag, p, dt, gx, gy, gz, pos, vel, omega, radius, layer, mass, force,
                   torque, nb_start, nb_j, hist_t, hist_r, hist_b,
                   w_type, w_geom, w_offset, w_vel, w_active, w_start, w_idx, hw_t, hw_r, hw_b,
                   max_overlap_fraction, status, fbuf, tbuf, w_force, chunks)
        for w in range(w_type.shape[0]):
            for c in range(3):
                w_impulse[w, c] += dt * w_force[w, c]
        if status[0] != STATUS_OK:
            return s + 1, rebuilds, nb_start, nb_j, hist_t, hist_r, hist_b, w_start, w_idx
    # closing half kick of the last step: velocities are in step with positions again
    if nc > 1:
        half_kick_chunks(chunks, fbuf, tbuf, vel, omega, force, torque, mass, inertia, half)
    else:
        half_kick(vel, omega, force, torque, mass, inertia, half)
    return n_steps, rebuilds, nb_start, nb_j, hist_t, hist_r, hist_b, w_start, w_idx
