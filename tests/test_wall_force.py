"""Walls report the force they exert on the elements (Simulation.wall_force, wall_impulse):
a grain at rest on a floor is held up by exactly its weight."""

import numpy as np
import pytest

from scc_dem.contact import LAW_HOOKE, hooke_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.walls import Plane, WallSet

G, KN, R, M = 9.81, 1000.0, 1.0e-3, 1.0e-5


@pytest.mark.parametrize("dim", [2, 3])
def test_floor_carries_the_weight_of_a_resting_grain(dim):
    p = hooke_params(KN, 0.3, 0.5)
    delta = M * G / KN
    pos = [(0.0,) * (dim - 1) + (R - delta,)]
    st = make_state(pos, R, mass=M)
    walls = (WallSet(dim).add("floor", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
             .add("roof", Plane((0.0,) * (dim - 1) + (0.1,), (0.0,) * (dim - 1) + (-1.0,))))
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_HOOKE, p, ts, gravity=(0.0,) * (dim - 1) + (-G,))
    sim.run(until=0.01)
    assert sim.wall_force[0] == pytest.approx([0.0, 0.0, M * G], rel=1e-9, abs=1e-15)
    assert np.all(sim.wall_force[1] == 0.0)          # the roof touches nothing
    i0, t0 = sim.wall_impulse.copy(), sim.time
    sim.run(until=0.02)
    mean = (sim.wall_impulse - i0) / (sim.time - t0)
    assert mean[0] == pytest.approx([0.0, 0.0, M * G], rel=1e-9, abs=1e-15)
