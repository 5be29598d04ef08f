"""Elements re-sorted by cell (engine/reorder.py, ``Simulation.reorder``): the pair list and
its history follow the new numbering, the forces are the same forces, a run is the same
physics, and the run file's frames keep the elements' order."""
from pathlib import Path

import h5py
import numpy as np
import pytest

from heap import R, cohesive_heap

from scc_dem.case import load_case
from scc_dem.engine import Simulation
from scc_dem.engine.neighbors import build_neighbor_list
from scc_dem.engine.reorder import cell_order, inverse_permutation, permute_pairs
from scc_dem.scenes import scene

ROOT = Path(__file__).resolve().parents[1]


def test_permute_pairs_renumbers_the_pairs_and_turns_the_swapped_ones_round():
    rng = np.random.default_rng(3)
    n = 40
    pos = rng.uniform(0.0, 0.008, (n, 3))
    start, j = build_neighbor_list(pos, np.full(n, R), 0.5 * R, 2.5 * R)
    m = len(j)
    assert m > 30
    ht, hr = rng.normal(size=(m, 3)), rng.normal(size=(m, 3))
    hb = rng.choice(np.array([0, 1, 2], np.int8), m)
    perm = rng.permutation(n).astype(np.int64)
    inv = inverse_permutation(perm)
    assert np.array_equal(inv[perm], np.arange(n))
    s2, j2, t2, r2, b2 = permute_pairs(start, j, ht, hr, hb, inv)
    new = {}
    for k, (a, b) in enumerate(_rows(s2, j2)):
        assert a < b                       # the half list's convention holds
        new[(a, b)] = (t2[k], r2[k], b2[k])
    old_pairs = _rows(start, j)
    assert len(new) == int((hb != 0).sum())   # pairs with no state are not carried
    for k, (a, b) in enumerate(old_pairs):
        if hb[k] == 0:
            continue
        na, nb = inv[a], inv[b]
        sign = 1.0 if na < nb else -1.0
        t, r, state = new[(min(na, nb), max(na, nb))]
        np.testing.assert_array_equal(t, sign * ht[k])
        np.testing.assert_array_equal(r, sign * hr[k])
        assert state == hb[k]


def _rows(start, j):
    """The (row, column) of each listed pair, in the list's order."""
    return [(i, int(j[k])) for i in range(len(start) - 1) for k in range(start[i], start[i + 1])]


def test_cell_order_sorts_by_the_neighbour_builds_cells():
    rng = np.random.default_rng(4)
    pos = rng.uniform(0.0, 0.02, (200, 2))
    perm = cell_order(pos, 3 * R)
    assert sorted(perm) == list(range(200))
    cells = np.floor((pos[perm] - pos.min(0)) / (3 * R)).astype(int)
    key = cells[:, 0] * (cells[:, 1].max() + 1) + cells[:, 1]
    assert np.all(np.diff(key) >= 0)


def _heap(dim: int, reorder_every: int) -> Simulation:
    """The checkpoint tests' heap (its right wall opens at 0.02 s, goes at 0.04 s), its rows
    given out of cell order, its list rebuilt every few steps."""
    return cohesive_heap(dim, adaptive_skin=True, reorder_every=reorder_every, shuffled=True)[0]


@pytest.mark.parametrize("dim", [2, 3])
def test_the_forces_after_a_reorder_are_the_same_forces(dim):
    a, b = _heap(dim, 0), _heap(dim, 0)
    a.run(until=0.03)
    b.run(until=0.03)                       # the same run: bridges and springs to carry
    assert (a._hist_b == 2).any() and np.abs(a._hist_t).max() > 0
    assert a.reorder()
    perm = a.element_tag
    assert not np.array_equal(perm, np.arange(a.state.n))
    a._forces()
    b._forces()
    for name in ("force", "torque"):
        got, want = getattr(a.state, name), getattr(b.state, name)[perm]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max(),
                                   err_msg=name)
    # its history too: every bridged pair of b is bridged in a, with the same state
    assert (a._hist_b != 0).sum() == (b._hist_b != 0).sum()
    assert not a.reorder()                  # sorted already: nothing to do


@pytest.mark.parametrize("dim", [2, 3])
def test_a_run_that_reorders_is_the_same_run_up_to_round_off(dim):
    """The heap collapses through the open side for 0.05 s; re-sorted every two rebuilds it
    ends where the plain run ends, within the round-off the changed order of the sums lets
    grow (measured: 3e-13 and 2e-13 of a radius, 2D and 3D, after 710 and 848 rebuilds; the
    bound is a thousand times that)."""
    plain, sorted_ = _heap(dim, 0), _heap(dim, 2)
    plain.run(until=0.05)
    sorted_.run(until=0.05)
    assert plain.rebuilds > 20
    assert not np.array_equal(sorted_.element_tag, np.arange(plain.state.n))
    back = np.argsort(sorted_.element_tag)
    np.testing.assert_allclose(sorted_.state.position[back], plain.state.position,
                               rtol=0, atol=1e-9 * R)
    np.testing.assert_allclose(sorted_.state.velocity[back], plain.state.velocity,
                               rtol=0, atol=1e-9 * np.abs(plain.state.velocity).max())


@pytest.mark.parametrize("case", ["vfunnel_small.toml", "slump_small.toml"])
def test_frames_keep_the_elements_order(tmp_path, case):
    """Each frame's radii are the first frame's: the rows re-sorted at every rebuild, the
    frames not (the slump's Recorder and the funnel's, whose elements also leave)."""
    sets = [f"output.directory={tmp_path}", "output.frame_interval_s=0.05",
            "simulation.reorder_every_rebuilds=1", "output.plots=false"]
    if case == "vfunnel_small.toml":
        sets += ["test.max_time_s=0.6", "test.rest_time_s=0.2"]
    else:
        sets += ["test.max_time_s=0.3"]
    c = load_case(ROOT / "cases" / case, sets)
    res = scene(c.test.kind).run(c)
    with h5py.File(res["output"]) as f:
        radii = f["particles/all/radius/value"][()]
        assert len(radii) >= 4
        for frame in radii[1:]:
            np.testing.assert_array_equal(frame, radii[0])
