"""Checkpoints: a run split in two with save/restore through a checkpoint file reaches a
result bit-identical to the same run uninterrupted (engine half: state, pair list with the
springs and bridge states, wall history, walls moved by the schedule, observers)."""
import numpy as np
import pytest

from scc_dem.contact import LAW_TWO_PHASE, two_phase_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.output.checkpoint import checkpoint_path, read_checkpoint, write_checkpoint
from scc_dem.walls import Plane, Segment, WallSet

R, LAYER = 1e-3, 1e-4
END = 0.06


def _build(dim: int, threads: int = 1, adaptive_skin: bool = False, reorder_every: int = 0):
    """A heap of cohesive two-phase grains between two walls, on a floor; at t = 0.02 s the
    right wall starts to move away and at 0.04 s it is removed; an observer records the
    kinetic energy. ``adaptive_skin``: a skin so thin that the list is rebuilt every few
    steps, free to grow 20-fold (Simulation's adaptive skin)."""
    rng = np.random.default_rng(7)
    a = 2.3 * (R + LAYER)
    grid = np.stack(np.meshgrid(*[np.arange(4)] * (dim - 1), np.arange(5), indexing="ij"), -1)
    pos = (grid.reshape(-1, dim) + 0.5) * a
    pos[:, :-1] -= 2 * a
    pos += rng.uniform(-0.1, 0.1, pos.shape) * a
    radius = R * rng.uniform(0.8, 1.0, len(pos))
    if reorder_every:           # rows out of cell order, for the re-sort to change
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


FINAL = ("position", "velocity", "angular_velocity", "force", "torque")


@pytest.mark.parametrize("dim,adaptive_skin,reorder", [(2, False, 0), (3, False, 0), (2, True, 0),
                                                      (3, True, 0), (2, True, 2), (3, True, 2)])
def test_engine_run_split_by_a_checkpoint_is_bit_identical(tmp_path, dim, adaptive_skin, reorder):
    whole, e_whole = _build(dim, adaptive_skin=adaptive_skin, reorder_every=reorder)
    skins = []                  # (step, skin) through the run
    whole.attach(lambda snap: skins.append((whole.step, whole.skin)), every_steps=50)
    saved = {}

    def progress(sim):          # checkpoint at a chunk boundary past the wall's start
        if "file" not in saved and sim.time > (0.006 if adaptive_skin else 0.025):
            saved["file"] = write_checkpoint(checkpoint_path(tmp_path / "run.h5"),
                                             sim.checkpoint_state(),
                                             scene={"energies": len(e_whole)})
            saved["step"] = sim.step
    whole.run(until=END, progress=progress)
    assert saved, "no checkpoint was taken"
    assert whole.rebuilds > 0
    assert (whole.checkpoint_state()["pairs/bridge"] == 2).any()   # bridges were carried

    ck = read_checkpoint(saved["file"])
    assert ck["step"] == saved["step"] and ck["scene"]["energies"] > 0
    resumed, e_resumed = _build(dim, adaptive_skin=adaptive_skin, reorder_every=reorder)
    resumed.attach(lambda snap: None, every_steps=50)
    resumed.restore_state(ck["engine"])
    assert resumed.step == saved["step"]
    resumed.run(until=END)
    assert resumed.step == whole.step
    for name in FINAL:
        np.testing.assert_array_equal(getattr(resumed.state, name), getattr(whole.state, name),
                                      err_msg=name)
    a, b = whole.checkpoint_state(), resumed.checkpoint_state()
    for key in a:
        if key != "rebuilds":
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert e_resumed == e_whole[ck["scene"]["energies"]:]
    if reorder:                 # the rows were re-sorted, before the checkpoint and after it
        assert not np.array_equal(ck["engine"]["elements/tag"], np.arange(whole.state.n))
        assert not np.array_equal(ck["engine"]["elements/tag"], whole.element_tag)
    if adaptive_skin:           # the skin moved, before the checkpoint and after it
        before = {k for step, k in skins if step <= saved["step"]}
        after = {k for step, k in skins if step > saved["step"]}
        assert len(before) >= 2 and after - {ck["engine"]["skin"]}, (before, after)


def test_restore_refuses_a_different_simulation(tmp_path):
    sim, _ = _build(2)
    sim.run(until=0.005)
    saved = sim.checkpoint_state()
    other, _ = _build(2)
    other.attach(lambda snap: None, every_steps=10)
    with pytest.raises(ValueError, match="observers"):
        other.restore_state(saved)
