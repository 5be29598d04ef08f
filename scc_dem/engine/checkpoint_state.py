"""A simulation's checkpoint as data: ``checkpoint_state`` takes everything the rest of the
run depends on, ``restore_state`` puts it back (``Simulation.checkpoint_state`` and
``Simulation.restore_state`` call these; ``output/checkpoint.py`` writes it to a file)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .simulation import Simulation

#: The State's arrays a checkpoint holds (all of them: elements may have been removed).
STATE_ARRAYS = ("position", "velocity", "angular_velocity", "force", "torque", "radius",
                "layer", "mass", "inertia")


def checkpoint_state(sim: Simulation) -> dict:
    """Everything the rest of the run depends on, as copies of arrays and plain numbers:
    the state's arrays and each row's element tag, step, rebuild count (and the count at
    the last reorder), the Verlet skin and its tuner's window, the neighbour grid's cell, the
    pair list with its history (tangential and rolling springs, bridge states), the wall
    history, the walls' lists, offsets, velocities and flags, the walls' force on the
    elements at the last step and its time integral (``Simulation.wall_force``,
    ``wall_impulse``: a servo reads them), the energy guard's scale, how many scheduled
    events have fired and how many are still pending (with their times), and when each
    observer last ran. ``restore_state`` puts it back.

    The scheduled actions and observers themselves are code, not data: the run to be
    resumed re-creates them, in the same order (a scene does so by building itself
    again), before ``restore_state``. Taken between chunks (from an observer), the
    resumed run then takes the same chunks and reaches a bit-identical result. A scene
    whose schedule grows as it goes (the rheometer schedules each shear stage's event when
    the stage starts) re-creates only the events still to come, or the last ones: the
    restore keeps the last ``events/pending`` of the re-created schedule."""
    s, w = sim.state, sim.walls
    arrays = {f"state/{k}": getattr(s, k) for k in STATE_ARRAYS}
    arrays.update({
        "pairs/start": sim._nb_start, "pairs/j": sim._nb_j,
        "pairs/tangential_spring": sim._hist_t, "pairs/rolling_spring": sim._hist_r,
        "pairs/bridge": sim._hist_b, "pairs/position_at_build": sim._pos_at_build,
        "walls/candidate_start": sim._w_start, "walls/candidate_index": sim._w_idx,
        "walls/offset_at_build": sim._w_offset_at_build,
        "walls/tangential_spring": sim._hw_t, "walls/rolling_spring": sim._hw_r,
        "walls/bridge": sim._hw_b,
        "walls/offset": w.offset, "walls/velocity": w.velocity, "walls/active": w.active,
        "walls/force": sim.wall_force, "walls/impulse": sim.wall_impulse,
        "elements/tag": sim.element_tag,
        "events/pending_times": np.array([e[0] for e in sim._schedule], float),
        "observers/last": np.array([-1 if o["last"] is None else o["last"]
                                    for o in sim._observers], np.int64),
    })
    out = {k: np.array(v, copy=True) for k, v in arrays.items()}
    out.update({"step": int(sim.step), "rebuilds": int(sim.rebuilds), "dt": sim.dt,
                "energy_scale": float(sim._energy_scale),
                "events_fired": int(sim._events_fired),
                "walls_pending_rebuild": bool(sim._walls_version != w.version),
                "threads": int(sim.threads), "skin": float(sim.skin),
                "rebuilds_at_reorder": int(sim._rebuilds_at_reorder),
                "cell_size": float(sim.cell_size),
                "skin_window": [int(v) for v in sim._skin_window]})
    return out


def restore_state(sim: Simulation, saved: dict) -> None:
    """Put back what ``checkpoint_state`` returned (see there). The simulation must have
    been set up as the saved one was: same walls, same time step, the same scheduled
    events and observers in the same order."""
    if float(saved["dt"]) != sim.dt:
        raise ValueError(f"checkpoint time step {saved['dt']!r} differs from {sim.dt!r}")
    if len(saved["walls/active"]) != len(sim.walls):
        raise ValueError("checkpoint walls differ from the simulation's")
    if len(saved["observers/last"]) != len(sim._observers):
        raise ValueError(f"checkpoint has {len(saved['observers/last'])} observers, the "
                         f"simulation {len(sim._observers)}")
    _restore_schedule(sim, saved)           # checks first, so a refusal changes nothing
    c = np.ascontiguousarray
    s, w = sim.state, sim.walls
    for k in STATE_ARRAYS:
        setattr(s, k, c(saved[f"state/{k}"]))
    sim._nb_start, sim._nb_j = c(saved["pairs/start"]), c(saved["pairs/j"])
    sim._hist_t, sim._hist_r = c(saved["pairs/tangential_spring"]), c(saved["pairs/rolling_spring"])
    sim._hist_b, sim._pos_at_build = c(saved["pairs/bridge"]), c(saved["pairs/position_at_build"])
    sim._w_start, sim._w_idx = c(saved["walls/candidate_start"]), c(saved["walls/candidate_index"])
    sim._w_offset_at_build = c(saved["walls/offset_at_build"])
    sim._hw_t, sim._hw_r = c(saved["walls/tangential_spring"]), c(saved["walls/rolling_spring"])
    sim._hw_b = c(saved["walls/bridge"])
    w.offset, w.velocity = c(saved["walls/offset"]), c(saved["walls/velocity"])
    w.active = c(saved["walls/active"])
    w.version += 1
    sim._walls_version = w.version - 1 if saved["walls_pending_rebuild"] else w.version
    for ob, last in zip(sim._observers, saved["observers/last"]):
        ob["last"] = None if last < 0 else int(last)
    if "walls/impulse" in saved:            # (earlier checkpoints lack them)
        sim.wall_force = c(saved["walls/force"])
        sim.wall_impulse = c(saved["walls/impulse"])
    sim.step = int(saved["step"])
    sim.time = sim.step * sim.dt
    sim.rebuilds = int(saved["rebuilds"])
    sim._energy_scale = float(saved["energy_scale"])
    if "skin" in saved:                     # (earlier checkpoints: the skin never moved)
        sim.skin = float(saved["skin"])
        sim._set_reach()
        sim._skin_window = tuple(int(v) for v in saved["skin_window"])
    if "cell_size" in saved:
        # the grid the run had: set from the largest radius when the skin last changed, which
        # elements removed since (the funnel's) may no longer hold — recomputed here, the
        # lists would be built on another grid, in another order
        sim.cell_size = float(saved["cell_size"])
    if "elements/tag" in saved:             # (earlier checkpoints: never reordered)
        sim.element_tag = c(saved["elements/tag"])
        sim._rebuilds_at_reorder = int(saved["rebuilds_at_reorder"])
    else:
        sim.element_tag = np.arange(s.n, dtype=np.int64)
    sim._status[:] = 0
    sim._fbuf = None


def _restore_schedule(sim: Simulation, saved: dict) -> None:
    """Drop the events of the re-created schedule that had fired: all but the last
    ``len(events/pending_times)``, whose times must be the saved ones. (A checkpoint without
    the pending times: the first ``events_fired`` of a schedule re-created whole.)"""
    if "events/pending_times" in saved:
        pending = np.asarray(saved["events/pending_times"], float)
        drop = len(sim._schedule) - len(pending)
        if drop < 0 or any(e[0] != t for e, t in zip(sim._schedule[drop:], pending)):
            raise ValueError("checkpoint's schedule differs from the simulation's")
        sim._events_fired = int(saved["events_fired"])
    else:
        drop = int(saved["events_fired"]) - sim._events_fired
        if drop < 0 or drop > len(sim._schedule):
            raise ValueError("checkpoint's schedule differs from the simulation's")
        sim._events_fired += drop
    del sim._schedule[:drop]
