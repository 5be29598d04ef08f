"""Checkpoints: a run split in two with save/restore through a checkpoint file reaches a
result bit-identical to the same run uninterrupted (engine half: state, pair list with the
springs and bridge states, wall history, walls moved by the schedule, observers)."""
import numpy as np
import pytest
from heap import cohesive_heap as _build

from scc_dem.output.checkpoint import checkpoint_path, read_checkpoint, write_checkpoint

END = 0.06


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
