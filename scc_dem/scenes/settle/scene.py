"""The peer benchmark scene 'settle' (../shared/bench/peers/README.md), runnable as a case: the run.

20 × 20 × 50 spheres on a jittered simple-cubic lattice fall into a box (floor and four side
walls, no lid) under the Hooke law, for a fixed number of steps at a fixed time step. The
initial state is generated exactly as the peers' gen_init.py does (numpy default_rng with the
jitter seed; x and y jittered, z not), so all codes start from the same positions.
"""
from __future__ import annotations

import numpy as np

from ...case import Case
from ...results import base_results
from ...walls import Plane, WallSet
from ..common import Elements, make_simulation
from ..recording import Recorder

KIND = "settle"


def initial_positions(test) -> np.ndarray:
    a = test.si("lattice_spacing_mm")
    nx, ny, nz = test.lattice_nx, test.lattice_ny, test.lattice_nz
    rng = np.random.default_rng(test.jitter_seed)
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    x = (i.ravel() + 0.5) * a
    y = (j.ravel() + 0.5) * a
    z = test.si("first_layer_height_mm") + k.ravel() * a
    jit = test.si("jitter_mm")
    dxy = rng.uniform(-jit, jit, size=(x.size, 2))
    return np.column_stack([x + dxy[:, 0], y + dxy[:, 1], z])


def run(case: Case, log=None, progress=None) -> dict:
    """Run the settle scene; returns the result object (mean height, kinetic energy)."""
    test = case.test
    pos = initial_positions(test)
    n = len(pos)
    r = 0.5 * test.si("grain_diameter_mm")
    radius = np.full(n, r)
    mass = np.full(n, test.grain_density_kg_m3 * 4.0 / 3.0 * np.pi * r**3)
    elements = Elements(radius, np.zeros(n), mass)
    L = test.si("box_size_mm")
    walls = WallSet(3)
    walls.add("floor", Plane((0, 0, 0), (0, 0, 1)))
    walls.add("x_low", Plane((0, 0, 0), (1, 0, 0)))
    walls.add("x_high", Plane((L, 0, 0), (-1, 0, 0)))
    walls.add("y_low", Plane((0, 0, 0), (0, 1, 0)))
    walls.add("y_high", Plane((0, L, 0), (0, -1, 0)))
    sim = make_simulation(case, pos, elements, walls, sample_height=float(pos[:, 2].max()), log=log)
    recorder = Recorder(case, sim, KIND, (0.0, 0.0, 0.0), (L, L, float(pos[:, 2].max())),
                        observables=lambda s: {"mean_height": float(np.mean(s.position[:, 2]))})
    status, wall = recorder.run(sim, progress, steps=test.steps)
    res = base_results(case, KIND, sim, wall, status.ended_by, recorder, case.simulation.seed)
    res.update({
        "mean_height_m": float(np.mean(sim.state.position[:, 2])),
        "kinetic_energy_j": sim.state.kinetic_energy(),
        "neighbor_rebuilds": int(sim.rebuilds),
        "kinetic_energy_history_j": {str(int(round(t / sim.dt))): float(v) for t, v in
                                     zip(recorder.history["time"], recorder.history["kinetic_energy"])
                                     if int(round(t / sim.dt)) % 2000 == 0},
    })
    recorder.finish(res)
    return res


def end_time(case: Case) -> float:
    """Simulated time the run reaches, s (for the progress bar)."""
    return case.test.steps * (case.simulation.time_step_s or 1e-5)
