"""The Simulation: owns the state, the walls, the contact law, the schedule and the observers.

A scene builds the state and walls, schedules its events (cone lift, gate opening) and attaches
its writers and monitors; ``run`` then advances in compiled chunks between events.
"""
from __future__ import annotations

import math
import os
import time as _time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..contact.params import LAW_HOOKE, LAW_TAGS, ContactParams, rupture_distance
from ..errors import StabilityError
from ..walls import WallSet, wall_distance
from . import checkpoint_state as _checkpoint
from .checkpoint_state import STATE_ARRAYS  # noqa: F401  (was defined here)
from .forces import (STATUS_NONFINITE, STATUS_OK, STATUS_OVERLAP, balanced_chunks, compute_forces,
                     merge_spills)
from .integrate import advance, all_finite
from .neighbors import build_neighbor_list, build_wall_candidates, transfer_history
from .operations import Operation
from .reorder import cell_order, inverse_permutation, permute_pairs
from .state import State
from .timestep import TimeStep

# Largest chunk of steps per compiled call: keeps progress and guards responsive.
MAX_CHUNK_STEPS = 2000
_NO_BUFFER = {2: np.zeros((1, 0, 2)), 3: np.zeros((1, 0, 3))}
_NO_BUFFER_ROT = {2: np.zeros((1, 0, 1)), 3: np.zeros((1, 0, 3))}
# Energy guard: the kinetic energy may never exceed this multiple of what the system can
# release (its initial kinetic energy plus the potential energy of its height span).
ENERGY_GUARD_FACTOR = 2.0
# The adaptive Verlet skin (``skin_max`` > ``skin``): every SKIN_WINDOW_STEPS steps the run
# reads how often the list was rebuilt in that window. A pour rebuilds every few steps (grains
# falling at metres a second through a skin of a tenth of a diameter), and a build costs what
# several steps of the pair pass do, while the pairs a wider skin adds are listed but apart
# (a few ns each): there the skin grows by SKIN_FACTOR, up to skin_max. A packing at rest
# rebuilds rarely, and there the skin shrinks back towards its start, so a wider list costs
# nothing where builds are already rare. The rule reads step and rebuild counts only, never
# the clock: a run stays reproducible from its seed (docs/engine.md, "The skin").
SKIN_WINDOW_STEPS = 400
SKIN_GROW_BELOW_STEPS = 16      # mean steps between rebuilds below which the skin grows
SKIN_SHRINK_ABOVE_STEPS = 100   # and above which it shrinks
SKIN_FACTOR = 1.5


@dataclass
class StepStatus:
    ended_by: str           # "until", "steps", or the reason given to request_stop
    steps: int
    time: float
    wall_time: float
    rebuilds: int


class Snapshot:
    """Named quantities of the current state, for writers and monitors (arrays are views:
    copy what you keep). Rows are in the engine's current order, which ``Simulation.reorder``
    changes: ``element_tag`` says which element each row is (a writer that keeps one order
    across frames sorts by it)."""

    def __init__(self, sim: "Simulation"):
        self._sim = sim
        self.step = sim.step
        self.time = sim.time

    def __getattr__(self, name):
        s = self._sim.state
        table = {
            "position": lambda: s.position, "velocity": lambda: s.velocity,
            "angular_velocity": lambda: s.angular_velocity, "radius": lambda: s.radius,
            "outer_radius": lambda: s.outer_radius, "mass": lambda: s.mass,
            "force": lambda: s.force, "kinetic_energy": s.kinetic_energy,
            "element_tag": lambda: self._sim.element_tag,
        }
        if name in table:
            return table[name]()
        raise AttributeError(name)

    def get(self, name):
        return getattr(self, name)


def resolve_threads(threads) -> int:
    """The step's thread count for ``simulation.threads``: an integer as given; "auto" as many
    as this process may use — the cores it may run on (its CPU affinity), at most Numba's
    thread count, which a ``sweep --jobs`` worker sets to its share of the cores
    (``sweep.run``), so a sweep's runs stay at one thread per process on a machine with one
    core per worker."""
    if threads != "auto":
        return max(1, int(threads))
    import numba
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:          # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, numba.get_num_threads()))


class Simulation:
    """One DEM run.

    ``run`` does, for each chunk of steps up to the next event:
      1. scheduled actions due now (in time order; e.g. start lifting the cone, open the gate);
      2. observers due now (writers, monitors), in the order attached;
      3. the compiled chunk (``integrate.advance``: kick, drift, neighbours, forces, kick);
      4. guards: the kernel's status (NaN/Inf, runaway overlap) and the energy guard.
    A monitor ends the run early with ``request_stop(reason)``.
    """

    def __init__(self, state: State, walls: WallSet, law: int, params: ContactParams,
                 time_step: TimeStep, gravity=None, skin: float | None = None,
                 max_overlap_fraction: float = 0.25, threads: int = 1,
                 skin_max: float | None = None, reorder_every: int = 0):
        self.state = state
        #: each row's element as the Simulation was given them (a writer's frames keep that
        #: order whatever ``reorder`` and ``remove_elements`` did since)
        self.element_tag = np.arange(state.n, dtype=np.int64)
        # re-sort the elements by cell every ``reorder_every`` rebuilds (0: never; ``reorder``)
        self.reorder_every = max(0, int(reorder_every))
        self._rebuilds_at_reorder = 0
        self._reorder_listeners: list = []
        self.walls = walls
        self.law = int(law)
        self.params = params
        self.time_step = time_step
        self.dt = float(time_step.dt)
        dim = state.dimension
        g = np.zeros(3)
        g[2] = -9.81
        if gravity is not None:
            gv = np.asarray(gravity, float)
            g = np.array([gv[0], 0.0, gv[1]]) if dim == 2 else gv.astype(float)
        self.gravity3 = g
        self.gravity = g if dim == 3 else g[[0, 2]]
        outer_max = float(np.max(state.outer_radius))
        self.skin = 0.1 * 2 * outer_max if skin is None else float(skin)
        # the skin adapts between self.skin_min and self.skin_max (equal: a fixed skin)
        self.skin_min = self.skin
        self.skin_max = self.skin if skin_max is None else max(self.skin, float(skin_max))
        self._skin_window = (0, 0)          # (step, rebuilds) at the window's start
        self.interaction_range = self._interaction_range()
        self._set_reach()
        self.max_overlap_fraction = float(max_overlap_fraction)
        # threads > 1: the pair pass runs in that many chunks in parallel (results depend on
        # the chunk count, so it is the case's setting, not the machine's core count)
        self.threads = max(1, int(threads))
        if self.threads > 1:
            import numba
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        self.step = 0
        self.time = 0.0
        self.rebuilds = 0
        self._schedule: list = []
        self._events_fired = 0
        self.operations: list[Operation] = []
        self._observers: list = []
        self._stop_reason = None
        self._status = np.zeros(4, np.int64)
        self._alloc_walls()
        self._build_list()
        self._forces()
        self._energy_scale = self._releasable_energy()

    # ---------- set-up ----------
    def _interaction_range(self) -> float:
        s = self.state
        if self.law == LAW_HOOKE or float(np.max(s.layer)) == 0.0:
            return 0.0
        r_max = float(np.max(s.radius))
        h_max = 2.0 * float(np.max(s.layer))
        return rupture_distance(h_max, 0.5 * r_max, self.params.rupture_factor)

    def _set_reach(self):
        self.reach = self.interaction_range + self.skin
        self.cell_size = 2.0 * float(np.max(self.state.radius)) + self.reach

    def set_skin(self, skin: float) -> None:
        """Use the Verlet skin ``skin`` (m) from now on: the lists are rebuilt at once (a list
        built with a narrower reach may miss pairs the new criterion lets approach)."""
        self.skin = float(skin)
        self._set_reach()
        self._rebuild_lists()

    def _tune_skin(self) -> None:
        """The adaptive skin's rule (SKIN_WINDOW_STEPS above), at the end of a chunk."""
        step0, rebuilds0 = self._skin_window
        steps = self.step - step0
        if steps < SKIN_WINDOW_STEPS:
            return
        interval = steps / max(self.rebuilds - rebuilds0, 1)
        new = self.skin
        if interval < SKIN_GROW_BELOW_STEPS:
            new = min(self.skin_max, self.skin * SKIN_FACTOR)
        elif interval > SKIN_SHRINK_ABOVE_STEPS:
            new = max(self.skin_min, self.skin / SKIN_FACTOR)
        if new != self.skin:
            self.set_skin(new)
        self._skin_window = (self.step, self.rebuilds)

    def _alloc_walls(self):
        n, dim = self.state.n, self.state.dimension
        w = max(len(self.walls), 1)
        rdim = self.state.angular_velocity.shape[1]
        self._hw_t = np.zeros((n, w, dim))
        self._hw_r = np.zeros((n, w, rdim))
        self._hw_b = np.zeros((n, w), np.int8)
        self._nwalls = len(self.walls)
        # force of each wall on the elements at the last step, and its time integral (N, N·s)
        self.wall_force = np.zeros((len(self.walls), 3))
        self.wall_impulse = np.zeros((len(self.walls), 3))

    def _build_list(self):
        s = self.state
        self._nb_start, self._nb_j = build_neighbor_list(s.position, s.radius, self.reach, self.cell_size)
        m = len(self._nb_j)
        self._hist_t = np.zeros((m, s.dimension))
        self._hist_r = np.zeros((m, s.angular_velocity.shape[1]))
        self._hist_b = np.zeros(m, np.int8)
        self._pos_at_build = s.position.copy()
        self._build_wall_candidates()

    def _build_wall_candidates(self):
        wt, wg, wo, wv, wa = self._wall_arrays()
        s = self.state
        self._w_start, self._w_idx = build_wall_candidates(s.position, s.radius, self.reach,
                                                           wt, wg, wo, wa)
        self._w_offset_at_build = wo.copy()
        self._walls_version = self.walls.version

    def _rebuild_lists(self):
        """Rebuild the pair list (carrying history) and the walls' candidates now, from Python:
        after a scheduled action changed the walls, or elements were removed. Both lists then
        share one build position, which the half-skin criterion needs."""
        s = self.state
        new_start, new_j = build_neighbor_list(s.position, s.radius, self.reach, self.cell_size)
        self._hist_t, self._hist_r, self._hist_b = transfer_history(
            self._nb_start, self._nb_j, self._hist_t, self._hist_r, self._hist_b, new_start, new_j)
        self._nb_start, self._nb_j = new_start, new_j
        self._pos_at_build = s.position.copy()
        self._build_wall_candidates()
        self.rebuilds += 1

    def _buffers(self):
        s = self.state
        c = self.threads
        if c <= 1:
            return _NO_BUFFER[s.dimension], _NO_BUFFER_ROT[s.dimension]
        if getattr(self, "_fbuf", None) is None or self._fbuf.shape[1] != s.n:
            self._fbuf = np.zeros((c, s.n, s.dimension))
            self._tbuf = np.zeros((c, s.n, s.angular_velocity.shape[1]))
        return self._fbuf, self._tbuf

    def _wall_arrays(self):
        w = self.walls
        if len(w) != self._nwalls:
            raise RuntimeError("walls were added after the Simulation was created")
        if len(w) == 0:
            return (np.zeros(0, np.int64), np.zeros((0, 6)), np.zeros((0, 3)), np.zeros((0, 3)),
                    np.zeros(0, np.uint8))
        return w.type, w.geom, w.offset, w.velocity, w.active

    def _forces(self):
        s = self.state
        if self._walls_version != self.walls.version:
            self._rebuild_lists()
        wt, wg, wo, wv, wa = self._wall_arrays()
        gx, gy, gz = self.gravity3
        chunks = balanced_chunks(self._nb_start, self._nb_j, self._pos_at_build, s.radius,
                                 s.layer, self.threads)
        fbuf, tbuf = self._buffers()
        compute_forces(self.law, self.params, self.dt, gx, gy, gz, s.position, s.velocity,
                       s.angular_velocity, s.radius, s.layer, s.mass, s.force, s.torque,
                       self._nb_start, self._nb_j, self._hist_t, self._hist_r, self._hist_b,
                       wt, wg, wo, wv, wa, self._w_start, self._w_idx,
                       self._hw_t, self._hw_r, self._hw_b, self.max_overlap_fraction, self._status,
                       fbuf, tbuf, self.wall_force, chunks)
        if fbuf.shape[0] > 1:       # the force pass leaves the spills to the kicks
            merge_spills(chunks, fbuf, tbuf, s.force, s.torque)
        self._check_status()

    def _releasable_energy(self) -> float:
        s = self.state
        g = float(np.linalg.norm(self.gravity3))
        z = s.position[:, -1]
        span = float(z.max() - z.min()) + 2.0 * float(np.max(s.outer_radius)) if s.n else 0.0
        return s.kinetic_energy() + float(np.sum(s.mass)) * g * span + self._stored_elastic_energy()

    def _stored_elastic_energy(self) -> float:
        """Elastic energy the present core overlaps can release, at most ½·k_max·Σδ² over the
        listed pairs and the active walls, J (a run released from overlaps is not 'unstable')."""
        s = self.state
        rows = np.repeat(np.arange(s.n), np.diff(self._nb_start))
        dist = np.linalg.norm(s.position[rows] - s.position[self._nb_j], axis=1)
        ov = np.maximum(s.radius[rows] + s.radius[self._nb_j] - dist, 0.0)
        total = float(np.sum(ov * ov))
        wt, wg, wo, _, wa = self._wall_arrays()
        for w in range(len(wt)):
            if not wa[w]:
                continue
            for i in range(s.n):
                x = s.position[i]
                xyz = (x[0], 0.0, x[1]) if s.dimension == 2 else tuple(x)
                d = wall_distance(int(wt[w]), *map(float, wg[w]), *map(float, wo[w]), *map(float, xyz))[0]
                total += max(s.radius[i] - d, 0.0) ** 2
        return 0.5 * float(self.time_step.stiffness) * total

    # ---------- events ----------
    def schedule(self, at_time: float, action: Callable[["Simulation"], None], label: str = "") -> None:
        """Run ``action(sim)`` when the simulated time reaches ``at_time`` (s)."""
        self._schedule.append((float(at_time), label, action))
        self._schedule.sort(key=lambda e: e[0])
        self._note_operation(action)

    def attach(self, observer: Callable[[Snapshot], None], every_s: float | None = None,
               every_steps: int | None = None) -> None:
        """Call ``observer(snapshot)`` now and then every ``every_s`` seconds (or steps)."""
        if every_steps is None:
            every_steps = max(1, int(round((every_s or self.dt) / self.dt)))
        self._observers.append({"fn": observer, "every": int(every_steps), "last": None})
        self._note_operation(observer)

    def _note_operation(self, fn) -> None:
        """Keep, in attach order, the operations (``engine.operations``) whose methods were
        scheduled or attached: ``operations`` is what a checkpoint saves of the scene."""
        owner = getattr(fn, "__self__", None)
        if isinstance(owner, Operation) and not any(op is owner for op in self.operations):
            self.operations.append(owner)

    def request_stop(self, reason: str) -> None:
        self._stop_reason = reason

    def snapshot(self) -> Snapshot:
        return Snapshot(self)

    # ---------- checkpoints ----------
    def checkpoint_state(self) -> dict:
        """Everything the rest of the run depends on, as copies of arrays and plain numbers
        (``engine.checkpoint_state.checkpoint_state`` says what); ``restore_state`` puts it
        back, and a run resumed from it between chunks reaches a bit-identical result."""
        return _checkpoint.checkpoint_state(self)

    def restore_state(self, saved: dict) -> None:
        """Put back what ``checkpoint_state`` returned. The simulation must have been set up
        as the saved one was: same walls, same time step, the same scheduled events and
        observers in the same order."""
        _checkpoint.restore_state(self, saved)

    # ---------- running ----------
    def run(self, until: float | None = None, steps: int | None = None,
            progress: Callable[["Simulation"], None] | None = None) -> StepStatus:
        """Advance to time ``until`` (s) or by ``steps`` steps, or until a monitor stops the run."""
        if until is None and steps is None:
            raise ValueError("give until or steps")
        end = self.step + steps if steps is not None else int(math.ceil(until / self.dt - 1e-9))
        self._stop_reason = None
        t0, rb0, s0 = _time.perf_counter(), self.rebuilds, self.step
        s = self.state
        gx, gy, gz = self.gravity3
        while True:
            self._fire_events()
            if self._stop_reason is not None:
                break
            if self.step >= end:
                break
            nxt = min(end, self.step + MAX_CHUNK_STEPS)
            for ob in self._observers:
                nxt = min(nxt, ob["last"] + ob["every"])
            if self._schedule:
                nxt = min(nxt, max(self.step + 1, int(math.ceil(self._schedule[0][0] / self.dt - 1e-9))))
            n = max(1, nxt - self.step)
            if self._walls_version != self.walls.version:
                self._rebuild_lists()
            wt, wg, wo, wv, wa = self._wall_arrays()
            (done, rb, self._nb_start, self._nb_j, self._hist_t, self._hist_r, self._hist_b,
             self._w_start, self._w_idx) = advance(
                n, LAW_TAGS[self.law], self.params, self.dt, gx, gy, gz,
                s.position, s.velocity, s.angular_velocity, s.radius, s.layer, s.mass, s.inertia,
                s.force, s.torque, self._nb_start, self._nb_j, self._hist_t, self._hist_r,
                self._hist_b, self._pos_at_build, 0.5 * self.skin, self.reach, self.cell_size,
                wt, wg, wo, wv, wa, self._w_start, self._w_idx, self._w_offset_at_build,
                self._hw_t, self._hw_r, self._hw_b, self.max_overlap_fraction, self._status,
                *self._buffers(), self.wall_force, self.wall_impulse)
            self.step += int(done)
            self.time = self.step * self.dt
            self.rebuilds += int(rb)
            self._check_status()
            self._check_energy()
            if self.skin_max > self.skin_min:
                self._tune_skin()
            if self.reorder_every and self.rebuilds - self._rebuilds_at_reorder >= self.reorder_every:
                self.reorder()
            if progress is not None:
                progress(self)
        ended = self._stop_reason or ("steps" if steps is not None else "until")
        return StepStatus(ended_by=ended, steps=self.step - s0, time=self.time,
                          wall_time=_time.perf_counter() - t0, rebuilds=self.rebuilds - rb0)

    def _fire_events(self):
        while self._schedule and self._schedule[0][0] <= self.time + 0.5 * self.dt:
            _, _, action = self._schedule.pop(0)
            self._events_fired += 1
            action(self)
        snap = None
        # those that only look first, then those that change the state (Operation.MODIFIES_STATE)
        for modifying in (False, True):
            for ob in self._observers:
                owner = getattr(ob["fn"], "__self__", None)
                if bool(getattr(owner, "MODIFIES_STATE", False)) != modifying:
                    continue
                if ob["last"] is None or self.step - ob["last"] >= ob["every"]:
                    snap = snap or Snapshot(self)
                    ob["fn"](snap)
                    ob["last"] = self.step

    # ---------- guards ----------
    def _check_status(self):
        code = int(self._status[0])
        if code == STATUS_OK:
            if not (all_finite(self.state.velocity) and all_finite(self.state.position)):
                code = STATUS_NONFINITE
            else:
                return
        i, j = int(self._status[1]), int(self._status[2])
        where = f"at step {self.step} (t = {self.time:.6g} s)"
        if code == STATUS_NONFINITE:
            msg = f"unstable: a position or velocity became NaN/Inf {where}; reduce the time step"
        elif code == STATUS_OVERLAP:
            other = f"element {j}" if j >= 0 else f"wall '{self.walls.names[-2 - j]}'"
            msg = (f"unstable: core overlap of element {i} with {other} exceeds "
                   f"{self.max_overlap_fraction:g} of the radius {where}; the grain stiffness is too "
                   f"low for the load or the time step too large")
        else:
            msg = f"engine status {code} {where}"
        self._status[:] = 0
        raise StabilityError(msg)

    def _check_energy(self):
        ke = self.state.kinetic_energy()
        if ke > ENERGY_GUARD_FACTOR * self._energy_scale and ke > 0.0:
            i = int(np.argmax(np.einsum("ij,ij->i", self.state.velocity, self.state.velocity)))
            raise StabilityError(
                f"unstable: kinetic energy {ke:.3e} J exceeds {ENERGY_GUARD_FACTOR:g}x what the "
                f"system can release ({self._energy_scale:.3e} J) at step {self.step} "
                f"(t = {self.time:.6g} s); fastest element {i}")

    def allow_energy(self, joules: float) -> None:
        """Raise the energy guard's bound by ``joules``: work a scene does on purpose (a
        piston compressing the sample, a box shearing it) is not an instability."""
        self._energy_scale += float(joules)

    def rearm_energy_guard(self):
        """Re-measure the releasable energy (after the scene adds energy on purpose)."""
        self._energy_scale = self._releasable_energy()

    # ---------- topology changes ----------
    def on_reorder(self, listener: Callable[[np.ndarray], None]) -> None:
        """Call ``listener(perm)`` after each ``reorder`` (new row q holds the element that was
        in row ``perm[q]``): for whoever keeps per-element arrays of its own between calls."""
        self._reorder_listeners.append(listener)

    def given_order(self) -> np.ndarray:
        """The rows in the order the elements were given (their tags'): ``a[sim.given_order()]``
        puts a per-element array back beside the arrays the scene built the simulation from
        (its ``Elements``, minus any removed)."""
        return np.argsort(self.element_tag, kind="stable")

    def reorder(self) -> bool:
        """Re-sort the elements by the neighbour build's cells (``engine.reorder``), carrying
        every per-element array, the pair and wall history and the tags along, then rebuild
        the lists; the physics is the same (the sums' order, so the round-off, changes).
        Returns False when the elements were already in that order (nothing changed)."""
        self._rebuilds_at_reorder = self.rebuilds
        s = self.state
        perm = cell_order(s.position, self.cell_size)
        if np.array_equal(perm, np.arange(s.n)):
            return False
        inv = inverse_permutation(perm)
        for name in ("position", "velocity", "angular_velocity", "force", "torque", "radius",
                     "layer", "mass", "inertia"):
            setattr(s, name, np.ascontiguousarray(getattr(s, name)[perm]))
        self.element_tag = np.ascontiguousarray(self.element_tag[perm])
        (self._nb_start, self._nb_j, self._hist_t, self._hist_r,
         self._hist_b) = permute_pairs(self._nb_start, self._nb_j, self._hist_t, self._hist_r,
                                       self._hist_b, inv)
        self._hw_t = np.ascontiguousarray(self._hw_t[perm])
        self._hw_r = np.ascontiguousarray(self._hw_r[perm])
        self._hw_b = np.ascontiguousarray(self._hw_b[perm])
        self._rebuild_lists()
        self._rebuilds_at_reorder = self.rebuilds
        for listener in self._reorder_listeners:
            listener(perm)
        return True

    def remove_elements(self, keep: np.ndarray) -> int:
        """Drop the elements where ``keep`` is False (e.g. discharged from the funnel); pair and
        wall history of the others is kept. Returns how many were removed."""
        keep = np.asarray(keep, bool)
        removed = int((~keep).sum())
        if removed == 0:
            return 0
        s = self.state
        for name in ("position", "velocity", "angular_velocity", "force", "torque", "radius",
                     "layer", "mass", "inertia"):
            setattr(s, name, np.ascontiguousarray(getattr(s, name)[keep]))
        new_index = np.cumsum(keep) - 1
        counts = np.diff(self._nb_start)
        row = np.repeat(np.arange(len(counts)), counts)
        sel = keep[row] & keep[self._nb_j]
        new_row = new_index[row[sel]]
        self._nb_j = np.ascontiguousarray(new_index[self._nb_j[sel]])
        self._hist_t = np.ascontiguousarray(self._hist_t[sel])
        self._hist_r = np.ascontiguousarray(self._hist_r[sel])
        self._hist_b = np.ascontiguousarray(self._hist_b[sel])
        self._nb_start = np.zeros(s.n + 1, np.int64)
        np.cumsum(np.bincount(new_row, minlength=s.n), out=self._nb_start[1:])
        self._hw_t = np.ascontiguousarray(self._hw_t[keep])
        self._hw_r = np.ascontiguousarray(self._hw_r[keep])
        self._hw_b = np.ascontiguousarray(self._hw_b[keep])
        self._pos_at_build = np.ascontiguousarray(self._pos_at_build[keep])
        self.element_tag = np.ascontiguousarray(self.element_tag[keep])
        self._rebuild_lists()    # the walls' candidate lists hold old indices
        return removed
