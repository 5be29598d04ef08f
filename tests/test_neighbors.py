"""Neighbour search against its O(N²) definition, history transfer across rebuilds, and an
engine run with the Verlet list equal to one whose list holds every pair."""

import numpy as np
import pytest

from scc_dem.contact import LAW_HOOKE, hooke_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.neighbors import (MAX_CELLS_PER_ELEMENT, PAIR_BUFFER_PER_ELEMENT,
                                      brute_force_pairs, build_cell_list,
                                      build_neighbor_list, needs_rebuild, pairs_of, transfer_history)
from scc_dem.engine.timestep import choose_time_step
from scc_dem.walls import Plane, WallSet


def cloud(dim, n, box, seed, r_min=0.5e-3, r_max=1.5e-3):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, box, (n, dim)), rng.uniform(r_min, r_max, n)


def check_list(pos, radius, reach, nb_start, nb_j):
    """The CSR half list holds exactly the brute-force pairs, each once, in the row of the
    smaller index."""
    n = len(radius)
    assert nb_start[0] == 0 and nb_start[-1] == len(nb_j) and np.all(np.diff(nb_start) >= 0)
    assert len(nb_start) == n + 1
    rows = np.repeat(np.arange(n), np.diff(nb_start))
    assert np.all(nb_j > rows)                             # half list: j > i
    got = pairs_of(nb_start, nb_j)
    assert len(got) == len(nb_j)                           # no duplicates
    assert got == brute_force_pairs(pos, radius, reach)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("reach", [0.0, 0.1e-3, 1.0e-3, 4.0e-3])
def test_list_equals_brute_force_on_polydisperse_clouds(dim, reach):
    n = 400
    box = 0.03 if dim == 2 else 0.012                      # dense enough for many contacts
    pos, radius = cloud(dim, n, box, seed=17 + dim)
    cell = 2 * radius.max() + reach
    nb_start, nb_j = build_neighbor_list(pos, radius, reach, cell)
    check_list(pos, radius, reach, nb_start, nb_j)
    assert len(nb_j) > n // 4                              # the case is not trivially empty


@pytest.mark.parametrize("impl", ["jit", "python"])
@pytest.mark.parametrize("dim", [2, 3])
def test_more_pairs_than_the_scan_buffer_are_all_listed(dim, impl):
    """A packing with more pairs per element than the one-pass buffer holds (a reach of
    several diameters) is scanned again at its size: still exactly the brute-force list."""
    fn = build_neighbor_list if impl == "jit" else build_neighbor_list.py_func
    n = 300
    pos, radius = cloud(dim, n, 0.02 if dim == 2 else 0.01, seed=5)
    reach = 6e-3
    nb_start, nb_j = fn(pos, radius, reach, 2 * radius.max() + reach)
    assert len(nb_j) > PAIR_BUFFER_PER_ELEMENT * n + 64        # the second scan ran
    check_list(pos, radius, reach, nb_start, nb_j)


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_size_larger_than_needed_is_still_exact(dim):
    pos, radius = cloud(dim, 200, 0.01, seed=3)
    reach = 0.2e-3
    for cell in (2 * radius.max() + reach, 3.7e-3, 0.02):
        check_list(pos, radius, reach, *build_neighbor_list(pos, radius, reach, cell))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("far", [1.0, 1e3])
def test_sparse_cloud_with_far_outliers_caps_the_grid(dim, far):
    """A compact cloud plus a few far outliers (grains that escaped): the grid would need
    (span/cell)^D cells; the cap makes the cells larger instead, and the list stays exact."""
    pos, radius = cloud(dim, 300, 0.01, seed=5)
    outliers = np.array([[far, -far, far], [-far, far, 0.5 * far], [far, far, -far]])[:, :dim]
    pos[:3] = outliers
    pos[3] = outliers[0] + np.r_[2.0e-3, np.zeros(dim - 1)]   # an outlier with a neighbour
    reach = 0.3e-3
    cell = 2 * radius.max() + reach
    *_, size, ncell = build_cell_list(pos, cell)
    assert ((2 * far) / cell) ** dim > MAX_CELLS_PER_ELEMENT * len(pos)  # the cap must act …
    assert size > cell                                                   # … and it did
    assert np.prod(ncell[:dim]) <= MAX_CELLS_PER_ELEMENT * len(pos) + 27
    nb_start, nb_j = build_neighbor_list(pos, radius, reach, cell)
    check_list(pos, radius, reach, nb_start, nb_j)
    assert (0, 3) in pairs_of(nb_start, nb_j)


def test_outliers_km_away_in_every_axis_do_not_overflow_the_grid():
    """Outliers ~100 km away along all three axes make (span/cell)³ ≈ 10²⁴ cells, beyond int64;
    the grid-size cap must still find a finite grid (it computes the cell count in integers,
    which overflow: today this raises 'negative dimensions not allowed')."""
    pos, radius = cloud(3, 100, 0.01, seed=6)
    pos[:3] = [[1e5, -1e5, 1e5], [-1e5, 1e5, 5e4], [1e5, 1e5, -1e5]]
    reach = 0.3e-3
    nb_start, nb_j = build_neighbor_list(pos, radius, reach, 2 * radius.max() + reach)
    check_list(pos, radius, reach, nb_start, nb_j)


def test_kernels_as_plain_python():
    """The neighbour kernels run as plain Python (coverage) and agree with the compiled ones."""
    pos, radius = cloud(2, 60, 0.01, seed=9)
    reach = 0.5e-3
    cell = 2 * radius.max() + reach
    a = build_neighbor_list(pos, radius, reach, cell)
    b = build_neighbor_list.py_func(pos, radius, reach, cell)
    assert pairs_of(*a) == pairs_of(*b) == brute_force_pairs(pos, radius, reach)
    c1, c2 = build_cell_list(pos, cell), build_cell_list.py_func(pos, cell)
    for x, y in zip(c1, c2):
        assert np.array_equal(np.asarray(x), np.asarray(y))
    assert needs_rebuild.py_func(pos, pos, 1e-4, W0, W0) is False


W0 = np.zeros((1, 3))    # one wall that has not moved


def test_needs_rebuild_at_half_skin():
    pos = np.zeros((5, 3))
    moved = pos.copy()
    moved[2, 1] = 0.9e-4
    assert not needs_rebuild(moved, pos, 1e-4, W0, W0)
    moved[2, 1] = 1.1e-4
    assert needs_rebuild(moved, pos, 1e-4, W0, W0)
    moved[2, 1] = np.nan
    assert needs_rebuild(moved, pos, 1e-4, W0, W0)                  # NaN forces a rebuild (and the guard)
    wall_moved = np.array([[0.0, 0.0, 1.1e-4]])
    assert needs_rebuild(pos, pos, 1e-4, wall_moved, W0)            # a wall that moved too


def test_wall_candidates_hold_every_element_within_reach():
    """The walls' candidate lists against the direct definition (d − R < reach)."""
    from scc_dem.engine.neighbors import build_wall_candidates
    from scc_dem.walls import Plane, Segment, WallSet, wall_distance
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 0.02, (400, 2))
    radius = rng.uniform(5e-4, 1e-3, 400)
    ws = WallSet(2).add("floor", Plane((0, 0), (0, 1))).add("slope", Segment((0, 0.005), (0.02, 0.015)))
    reach = 1e-3
    start, idx = build_wall_candidates(pos, radius, reach, ws.type, ws.geom, ws.offset, ws.active)
    for w in range(len(ws)):
        g = ws.geom[w]
        want = {i for i in range(400)
                if wall_distance.py_func(ws.type[w], *g, 0.0, 0.0, 0.0, pos[i, 0], 0.0, pos[i, 1])[0]
                - radius[i] < reach}
        assert set(idx[start[w]:start[w + 1]].tolist()) == want and want
    ws.remove("slope")
    start, idx = build_wall_candidates(pos, radius, reach, ws.type, ws.geom, ws.offset, ws.active)
    assert start[2] == start[1]          # a removed wall has no candidates


def _csr(pairs, n):
    """CSR half list of a set of (i, j) pairs, rows shuffled (the order of a later rebuild is not
    the order of the first)."""
    rng = np.random.default_rng(11)
    rows = [[] for _ in range(n)]
    for i, j in pairs:
        rows[i].append(j)
    start = np.zeros(n + 1, np.int64)
    cols = []
    for i, r in enumerate(rows):
        r = list(rng.permutation(r)) if r else []
        cols += r
        start[i + 1] = start[i] + len(r)
    return start, np.array(cols, np.int64)


@pytest.mark.parametrize("impl", ["jit", "python"])
@pytest.mark.parametrize("dim", [2, 3])
def test_history_follows_the_pair_across_a_rebuild(dim, impl):
    """History set per pair (value a function of (i, j)) lands on the same (i, j) in a new list
    whose rows are reordered, which lost some pairs and gained others; new pairs start at 0."""
    fn = transfer_history if impl == "jit" else transfer_history.py_func
    pos, radius = cloud(dim, 120, 0.012 if dim == 3 else 0.03, seed=21)
    reach = 0.5e-3
    old_start, old_j = build_neighbor_list(pos, radius, reach, 2 * radius.max() + reach)
    old_pairs = sorted(pairs_of(old_start, old_j))
    rdim = 3 if dim == 3 else 1
    rows = np.repeat(np.arange(len(radius)), np.diff(old_start))
    key = rows * 1000 + old_j
    old_t = np.stack([key + 0.25 * a for a in range(dim)], axis=1).astype(float)
    old_r = np.stack([-key - 0.5 * a for a in range(rdim)], axis=1).astype(float)
    old_b = (key % 3).astype(np.int8)
    # state 0 carries zero history (contact.dispatch): the transfer looks up only the others
    old_t[old_b == 0] = 0.0
    old_r[old_b == 0] = 0.0
    # new list: drop every fifth old pair, add pairs that were not there
    kept = [pq for q, pq in enumerate(old_pairs) if q % 5]
    added = [(i, j) for i in range(0, 100, 7) for j in (i + 3, i + 11) if (i, j) not in set(old_pairs)]
    new_start, new_j = _csr(set(kept) | set(added), len(radius))
    new_t, new_r, new_b = fn(old_start, old_j, old_t, old_r, old_b, new_start, new_j)
    assert new_t.shape == (len(new_j), dim) and new_r.shape == (len(new_j), rdim) and new_b.dtype == np.int8
    kept_set, n_checked = set(kept), 0
    for i in range(len(radius)):
        for k in range(new_start[i], new_start[i + 1]):
            j = int(new_j[k])
            if (i, j) in kept_set:
                kk = i * 1000 + j
                live = kk % 3 != 0
                assert list(new_t[k]) == [(kk + 0.25 * a) * live for a in range(dim)]
                assert list(new_r[k]) == [(-kk - 0.5 * a) * live for a in range(rdim)]
                assert new_b[k] == kk % 3
                n_checked += live
            else:
                assert not new_t[k].any() and not new_r[k].any() and new_b[k] == 0
    assert n_checked == sum((i * 1000 + j) % 3 != 0 for i, j in kept) > 20 and len(added) > 5


def _bouncing_grains(dim, steps=3000, **skin):
    """30 grains thrown about in a box on a floor under gravity for ``steps`` steps with the
    given skin settings: (the state at the end, the Simulation, the initial velocities)."""
    rng = np.random.default_rng(4)
    n, r = 30, 1e-3
    side = 0.016 if dim == 3 else 0.03
    grid = np.stack(np.meshgrid(*[np.arange(2.5 * r, side - 2 * r, 2.6 * r)] * dim, indexing="ij"), -1)
    pos = grid.reshape(-1, dim)[:n] + rng.uniform(-0.2 * r, 0.2 * r, (n, dim))
    vel = rng.normal(0.0, 0.2, (n, dim))
    radius = rng.uniform(0.8 * r, 1.2 * r, n)
    p = hooke_params(1000.0, 0.5, 0.4)
    st = make_state(pos, radius, density=2500.0, velocity=vel)
    walls = WallSet(dim).add("floor", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_HOOKE, p, ts, gravity=(0.0,) * (dim - 1) + (-9.81,), **skin)
    sim.run(steps=steps)
    return st, sim, vel


ALL_PAIRS_SKIN = 1.0                                   # m: larger than either box


@pytest.mark.parametrize("dim", [2, 3])
def test_verlet_list_run_equals_all_pairs_run(dim):
    """The same assembly run with the default skin (many rebuilds) and with a skin larger than
    the box (one list holding every pair, never rebuilt) ends in the same state: the list never
    misses a contact."""
    a, sim_a, vel = _bouncing_grains(dim)
    b, sim_b, _ = _bouncing_grains(dim, skin=ALL_PAIRS_SKIN)
    assert sim_a.rebuilds > 3 and sim_b.rebuilds == 0
    np.testing.assert_allclose(a.position, b.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-9 * np.abs(vel).max())
    # most grains collided: their velocity is not the free-flight one
    free = vel + np.r_[np.zeros(dim - 1), -9.81] * sim_a.time
    assert np.mean(np.linalg.norm(a.velocity - free, axis=1) > 0.02) > 0.5


@pytest.mark.parametrize("dim", [2, 3])
def test_the_adaptive_skin_grows_in_a_fast_flow_and_never_misses_a_contact(dim):
    """A skin so thin that the list is rebuilt every step or two grows (Simulation's
    adaptive skin: wider while rebuilds come every few steps), and the run still ends in the
    state of one whose list holds every pair: a changed skin rebuilds the list at once."""
    from scc_dem.engine.simulation import SKIN_FACTOR
    a, tuned, vel = _bouncing_grains(dim, skin=1e-6, skin_max=3e-4)
    b, _, _ = _bouncing_grains(dim, skin=ALL_PAIRS_SKIN)
    assert tuned.skin_min == 1e-6 and 1e-6 * SKIN_FACTOR <= tuned.skin <= 3e-4   # it grew
    np.testing.assert_allclose(a.position, b.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-9 * np.abs(vel).max())


def test_the_adaptive_skin_shrinks_back_at_rest_and_a_fixed_one_never_moves():
    """Where the list is rarely rebuilt (grains at rest) a widened skin shrinks back to where
    it started, and no further; skin_max equal to the skin (or not given) fixes it."""
    from scc_dem.engine.simulation import MAX_CHUNK_STEPS
    n, r = 20, 1e-3
    pos = np.stack([np.arange(n) * 3 * r + r, np.full(n, r)], -1)     # a row on the floor
    p = hooke_params(1000.0, 0.5, 0.4)

    def sim_of(**skin):
        st = make_state(pos, np.full(n, r), density=2500.0)
        ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
        return Simulation(st, WallSet(2), LAW_HOOKE, p, ts, gravity=(0.0, 0.0), **skin)

    sim = sim_of(skin=1e-5, skin_max=1e-4)
    sim.set_skin(1e-4)
    assert sim.reach == pytest.approx(sim.interaction_range + 1e-4)
    sim.run(steps=8 * MAX_CHUNK_STEPS)      # (no observers: the rule is read every chunk)
    assert sim.skin == 1e-5 and sim.rebuilds == 7            # six shrinks to the floor
    fixed = sim_of(skin=1e-5)
    assert fixed.skin_max == fixed.skin_min == 1e-5


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("reach", [0.1e-3, 6e-3])
def test_threaded_builds_give_the_serial_arrays_for_any_chunk_count(dim, reach):
    """The builds a run with threads > 1 uses (``*_chunks``) return exactly the serial
    arrays — the same pairs in the same order in every row, the same history, the same wall
    candidates — for 1, 2, 3 and 7 chunks: the thread count never changes the lists (a reach
    of 6 mm overflows the scan's buffer, so the rescan at the size found is covered too)."""
    from scc_dem.engine.neighbors import (build_neighbor_list_chunks, build_wall_candidates,
                                          build_wall_candidates_chunks, transfer_history_chunks)
    from scc_dem.walls import Segment
    n = 500
    pos, radius = cloud(dim, n, 0.03 if dim == 2 else 0.012, seed=31 + dim)
    cell = 2 * radius.max() + reach
    ref_start, ref_j = build_neighbor_list(pos, radius, reach, cell)
    # history on a list built from other positions, so that pairs come and go
    moved = pos + np.random.default_rng(2).normal(0.0, 4e-4, pos.shape)
    old_start, old_j = build_neighbor_list(moved, radius, reach, cell)
    rdim = 3 if dim == 3 else 1
    m = len(old_j)
    old_t = np.arange(m * dim, dtype=float).reshape(m, dim) + 1.0
    old_r = -np.arange(m * rdim, dtype=float).reshape(m, rdim) - 1.0
    old_b = (np.arange(m) % 3).astype(np.int8)
    ref_hist = transfer_history(old_start, old_j, old_t, old_r, old_b, ref_start, ref_j)
    if dim == 3:
        ws = WallSet(3).add("floor", Plane((0, 0, 0), (0, 0, 1))).add("side", Plane((0.012, 0, 0), (-1, 0, 0)))
    else:
        ws = WallSet(2).add("floor", Plane((0, 0), (0, 1))).add("slope", Segment((0, 0.005), (0.03, 0.015)))
    ref_w = build_wall_candidates(pos, radius, 1e-3, ws.type, ws.geom, ws.offset, ws.active)
    assert len(ref_w[1]) > 0 and np.any(ref_hist[2] != 0)
    for nc in (1, 2, 3, 7):
        start, nb_j = build_neighbor_list_chunks(pos, radius, reach, cell, nc)
        assert np.array_equal(start, ref_start) and np.array_equal(nb_j, ref_j)
        hist = transfer_history_chunks(old_start, old_j, old_t, old_r, old_b, start, nb_j, nc)
        for got, want in zip(hist, ref_hist):
            assert np.array_equal(got, want)
        w = build_wall_candidates_chunks(pos, radius, 1e-3, ws.type, ws.geom, ws.offset,
                                         ws.active, nc)
        assert np.array_equal(w[0], ref_w[0]) and np.array_equal(w[1], ref_w[1])
    check_list(pos, radius, reach, ref_start, ref_j)
