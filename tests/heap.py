"""A small scene for the engine's tests: a heap of cohesive two-phase grains in a box that
opens on one side (tests/test_checkpoint.py, tests/test_reorder.py)."""
import numpy as np

from scc_dem.contact import LAW_TWO_PHASE, two_phase_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.walls import Plane, Segment, WallSet

R, LAYER = 1e-3, 1e-4


def cohesive_heap(dim: int, threads: int = 1, adaptive_skin: bool = False, reorder_every: int = 0,
                  shuffled: bool | None = None):
    """A heap of cohesive two-phase grains between two walls, on a floor; at t = 0.02 s the
    right wall starts to move away and at 0.04 s it is removed; an observer records the
    kinetic energy. ``adaptive_skin``: a skin so thin that the list is rebuilt every few
    steps, free to grow 20-fold (Simulation's adaptive skin). ``reorder_every``: the elements
    re-sorted by cell every that many rebuilds; ``shuffled`` (default: when they are): the rows
    given out of cell order, for a re-sort to change them."""
    rng = np.random.default_rng(7)
    a = 2.3 * (R + LAYER)
    grid = np.stack(np.meshgrid(*[np.arange(4)] * (dim - 1), np.arange(5), indexing="ij"), -1)
    pos = (grid.reshape(-1, dim) + 0.5) * a
    pos[:, :-1] -= 2 * a
    pos += rng.uniform(-0.1, 0.1, pos.shape) * a
    radius = R * rng.uniform(0.8, 1.0, len(pos))
    if bool(reorder_every) if shuffled is None else shuffled:
        pos = pos[rng.permutation(len(pos))]
    st = make_state(pos, radius, layer=LAYER, density=2500.0)
    walls = WallSet(dim)
    up = (0.0,) * (dim - 1) + (1.0,)
    walls.add("floor", Plane((0.0,) * dim, up))
    if dim == 2:
        walls.add("left", Segment((-2.2 * a, 0.0), (-2.2 * a, 20 * a)))
        walls.add("right", Segment((2.2 * a, 0.0), (2.2 * a, 20 * a)))
    else:
        walls.add("left", Plane((-2.2 * a, 0, 0), (1.0, 0, 0)))
        walls.add("right", Plane((2.2 * a, 0, 0), (-1.0, 0, 0)))
    p = two_phase_params(2e3, 20.0, alpha0=30.0, alpha1=30.0, restitution=0.3)
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass)
    g = (0.0, -9.81) if dim == 2 else (0.0, 0.0, -9.81)
    skin = dict(skin=0.002 * R, skin_max=0.2 * R) if adaptive_skin else {}
    sim = Simulation(st, walls, LAW_TWO_PHASE, p, ts, gravity=g, threads=threads,
                     reorder_every=reorder_every, **skin)
    v = (0.05, 0.0) if dim == 2 else (0.05, 0.0, 0.0)
    sim.schedule(0.02, lambda s: s.walls.move("right", v), "open")
    sim.schedule(0.04, lambda s: s.walls.remove("right"), "remove")
    energies = []
    sim.attach(lambda snap: energies.append(snap.kinetic_energy), every_s=0.003)
    return sim, energies
