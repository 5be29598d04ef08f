"""The paste's pressure field (scc_dem/paste/pressure.py, docs/model.md §6b): hydrostatic
under a free surface, falling to zero at an open outlet, and taking its share β of the
weight off the contacts."""

import numpy as np
import pytest

from scc_dem.contact import LAW_HOOKE, hooke_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.paste.pressure import (PastePressure, centre_index_bounds, element_forces,
                                    mark_paste, solve_head, wall_faces)
from scc_dem.walls import Plane, Segment, WallSet

D = 1.0e-3


def _lattice(dim, width, height, spacing=D):
    axes = [np.arange(spacing / 2, width, spacing)] * (dim - 1) + [np.arange(spacing / 2, height, spacing)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def _box(dim, width):
    up = (0.0,) * (dim - 1) + (1.0,)
    w = WallSet(dim).add("floor", Plane((0.0,) * dim, up))
    for a in range(dim - 1):
        n = [0.0] * dim
        n[a] = 1.0
        w.add(f"lo{a}", Plane((0.0,) * dim, tuple(n)))
        p = [0.0] * dim
        p[a] = width
        n[a] = -1.0
        w.add(f"hi{a}", Plane(tuple(p), tuple(n)))
    return w


def _field(pos, walls, cell, sweeps=3000):
    dim = pos.shape[1]
    lo, hi = centre_index_bounds(pos, cell)
    shape = hi - lo + 1
    paste = mark_paste(pos, cell, lo, shape)
    mask = wall_faces(paste, cell, lo, dim, walls.type, walls.geom, walls.offset, walls.active)
    head = np.zeros(tuple(shape))
    change = solve_head(paste, mask, head, cell, dim, sweeps, 1.8)
    return lo, hi, paste, mask, head, change


@pytest.mark.parametrize("dim", [2, 3])
def test_head_is_hydrostatic_under_a_free_surface(dim):
    width, height, cell = 12 * D, 20 * D, 1.5 * D
    pos = _lattice(dim, width, height)
    lo, hi, paste, mask, head, change = _field(pos, _box(dim, width), cell)
    assert change < 1e-12
    top = (hi[2] + 1) * cell                      # the free surface: the top cells' upper faces
    zc = (lo[2] + np.arange(head.shape[2]) + 0.5) * cell
    assert np.allclose(head, (top - zc)[None, None, :], rtol=0, atol=1e-12)
    f = element_forces(pos, paste, mask, head, cell, lo, 0.9 * 9.81, np.full(len(pos), 2.0))
    up = np.zeros(dim)
    up[-1] = 0.9 * 9.81 * 2.0                      # β·m·g, upwards, on every element
    assert np.allclose(f, up[None, :], rtol=1e-9, atol=1e-12)


def test_head_falls_to_zero_at_an_open_outlet():
    """A 2D bin whose floor has a hole: the paste drains there, so above the hole the
    pressure gradient pushes the elements down and out, while far from it they are buoyed
    as at rest."""
    width, height, cell = 30 * D, 20 * D, 1.5 * D
    pos = _lattice(2, width, height)
    hole = (13.5 * D, 16.5 * D)
    walls = (WallSet(2).add("left_floor", Segment((0.0, 0.0), (hole[0], 0.0)))
             .add("right_floor", Segment((hole[1], 0.0), (width, 0.0)))
             .add("lo", Plane((0.0, 0.0), (1.0, 0.0))).add("hi", Plane((width, 0.0), (-1.0, 0.0))))
    lo, hi, paste, mask, head, change = _field(pos, walls, cell, sweeps=6000)
    assert change < 1e-10
    f = element_forces(pos, paste, mask, head, cell, lo, 9.81, np.ones(len(pos)))
    above_hole = (pos[:, 0] > hole[0]) & (pos[:, 0] < hole[1]) & (pos[:, 1] < cell)
    far = (pos[:, 0] < 3 * D) & (pos[:, 1] < cell)
    assert np.all(f[above_hole, 1] < 0.0)          # pushed out through the outlet
    assert np.all(f[far, 1] > 0.5 * 9.81)          # buoyed, as at rest
    # the head under the surface is below the hydrostatic value everywhere: it drains
    top = (hi[2] + 1) * cell
    zc = (lo[2] + np.arange(head.shape[2]) + 0.5) * cell
    assert np.all(head[paste == 1] <= np.broadcast_to(top - zc, head.shape)[paste == 1] + 1e-12)


def _column_sim(share):
    """A 2D column of grains in a frictionless bin, let come to rest."""
    dim, width = 2, 6 * D
    kn, m = 2000.0, 1.0e-6
    pos = _lattice(dim, width, 12 * D, spacing=1.02 * D)
    pos[:, 0] += np.where((np.arange(len(pos)) // 6) % 2 == 0, 0.0, 0.1 * D)[: len(pos)]
    st = make_state(pos, 0.5 * D, mass=m)
    p = hooke_params(kn, 0.3, 0.0)
    walls = _box(dim, width + 0.2 * D)
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_HOOKE, p, ts, gravity=(0.0, -9.81))
    if share:
        PastePressure(share, cell=1.5 * D, every_steps=5).attach(sim)
    sim.run(until=0.3)
    return sim, float(np.sum(st.mass)) * 9.81


@pytest.mark.parametrize("share", [0.0, 0.6])
def test_contacts_carry_only_the_buoyant_weight(share):
    sim, weight = _column_sim(share)
    assert sim.state.kinetic_energy() < 1e-6 * weight * D     # at rest
    floor = sim.wall_force[0][2]
    assert floor == pytest.approx((1.0 - share) * weight, rel=0.03)


def test_state_dict_round_trip():
    sim, _ = _column_sim(0.5)
    op = sim.operations[0]
    assert isinstance(op, PastePressure)
    again = PastePressure(0.5, cell=1.5 * D)
    again.load_state_dict(op.state_dict())
    assert np.array_equal(again.head, op.head) and np.array_equal(again.lo, op.lo)
    assert again.solves == op.solves


def test_share_must_be_below_one():
    with pytest.raises(ValueError):
        PastePressure(1.0, cell=D)


def test_paper_mix_share_is_the_paste_share_of_the_weight():
    """Mix A with the Table 2 paste: ρ = V_s ρ_s + V_pt ρ_p, the grains' buoyant weight
    V_s (ρ_s − ρ_p) g is all the contacts carry; β is the rest."""
    from pathlib import Path

    from scc_dem.case import load_case
    mix = load_case(Path(__file__).parents[1] / "cases" / "slump_N3.toml").mix_result
    rho_p = mix.paste_density_kg_m3
    rho = 0.5 * 2560.0 + 0.5 * rho_p
    assert mix.mixture_density_kg_m3 == pytest.approx(rho, rel=1e-9)
    assert mix.paste_weight_share == pytest.approx(1.0 - 0.5 * (2560.0 - rho_p) / rho, rel=1e-12)
    assert 0.90 < mix.paste_weight_share < 0.92


def test_a_void_inside_the_mass_is_not_a_free_surface():
    """A hole in the middle of a block (no element centre in a few cells) must not be a
    pressure sink: the head stays hydrostatic around it and no element is pushed more than
    its buoyant weight (an open hole had the neighbours kicked at many g)."""
    from scc_dem.paste.pressure import fill_enclosed_voids
    width, height, cell = 30 * D, 30 * D, 1.5 * D
    pos = _lattice(2, width, height)
    hole = (np.abs(pos[:, 0] - 15 * D) < 3 * D) & (np.abs(pos[:, 1] - 12 * D) < 3 * D)
    pos = pos[~hole]
    walls = _box(2, width)
    lo, hi = centre_index_bounds(pos, cell)
    lo, hi = lo - np.array([1, 0, 1]), hi + np.array([1, 0, 1])
    shape = hi - lo + 1
    paste = mark_paste(pos, cell, lo, shape)
    mask = wall_faces(paste, cell, lo, 2, walls.type, walls.geom, walls.offset, walls.active)
    assert fill_enclosed_voids(paste, mask, 2) >= 4
    head = np.zeros(tuple(shape))
    solve_head(paste, mask, head, cell, 2, 4000, 1.8)
    f = element_forces(pos, paste, mask, head, cell, lo, 9.81, np.ones(len(pos)))
    assert np.all(np.abs(f[:, 1] - 9.81) < 1e-6 * 9.81)      # β·m·g everywhere, as at rest
    assert np.all(np.abs(f[:, 0]) < 1e-6 * 9.81)


def test_the_void_search_is_kept_while_the_paste_cells_stand_still(monkeypatch):
    """The void search (and the solve's stencil) run again only when the paste cells (or the
    faces) changed; the field kept is the one a fresh search gives, before and after the
    elements move."""
    import scc_dem.paste.pressure as pp
    calls = []
    search = pp.fill_enclosed_voids
    monkeypatch.setattr(pp, "fill_enclosed_voids", lambda *a: calls.append(1) or search(*a))
    width = 20 * D
    pos = _lattice(2, width, 20 * D)
    hole = (np.abs(pos[:, 0] - 10 * D) < 3 * D) & (np.abs(pos[:, 1] - 8 * D) < 3 * D)
    st = make_state(pos[~hole], 0.5 * D, mass=1.0e-6)
    walls = _box(2, width)
    p = hooke_params(2000.0, 0.3, 0.0)
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_HOOKE, p, ts, gravity=(0.0, -9.81))

    def fresh():
        op = PastePressure(0.5, cell=1.5 * D)
        op.attach(sim)
        op.update(sim)
        return op
    op = PastePressure(0.5, cell=1.5 * D)
    op.attach(sim)
    op.update(sim)
    op.update(sim)
    assert len(calls) == 1 and op.voids_filled >= 4
    ref = fresh()
    assert np.array_equal(op.paste, ref.paste) and op.voids_filled == ref.voids_filled
    for kept, built in zip(op._stencil, pp._stencil(op.paste, op.mask, op.cell, 2)):
        assert np.array_equal(kept, built)          # the solve's stencil kept with it
    st.position[:40, 1] += 6 * D                    # the two left columns rise 6 diameters
    op.update(sim)
    assert len(calls) == 3                          # (one for fresh())
    ref = fresh()
    assert np.array_equal(op.paste, ref.paste) and op.voids_filled == ref.voids_filled
    np.testing.assert_array_equal(op.head.shape, ref.head.shape)


def test_wall_faces_are_retested_when_a_wall_moves():
    """The field keeps the wall-cut faces while the grid and the walls stay put and tests
    them anew when a wall has moved: after a moving side wall has crossed a column of
    cells, the kept mask is what a fresh test of every face gives."""
    dim, width = 2, 6 * D
    pos = _lattice(dim, width, 8 * D, spacing=1.02 * D)
    st = make_state(pos, 0.5 * D, mass=1.0e-6)
    walls = _box(dim, width + 0.2 * D)
    walls.add("plate", Segment((2.0 * D, 3.0 * D), (2.0 * D, 9.0 * D)))
    p = hooke_params(2000.0, 0.3, 0.0)
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_HOOKE, p, ts, gravity=(0.0, -9.81))
    op = PastePressure(0.5, cell=1.5 * D, every_steps=5)
    op.attach(sim)

    def fresh():
        return wall_faces(op.paste, op.cell, op.lo, dim, walls.type, walls.geom, walls.offset,
                          walls.active)
    op.update(sim)
    before = op.mask.copy()
    assert np.array_equal(before, fresh())
    walls.offset[walls._index("plate")[0], 0] += 2.0 * D      # the plate moves 1.3 cells
    op.update(sim)
    assert not np.array_equal(op.mask, before)
    assert np.array_equal(op.mask, fresh())


@pytest.mark.parametrize("case_name,dim", [("slump_N3_3d", 3), ("slump_small", 2),
                                           ("vfunnel_small", 2), ("vfunnel_small", 3)])
def test_culled_wall_faces_are_every_face_tested(case_name, dim):
    """The cull (a wall tested only where a face's segment reaches its bounding box) changes
    nothing: the slump's cone and hopper at rest and lifted part-way and off-axis, the
    funnel's segments and planes, on grids over the whole scene at two cell sizes."""
    from pathlib import Path

    from scc_dem.case import load_case
    from scc_dem.scenes.slump.geometry import ConeGeometry
    from scc_dem.scenes.vfunnel.geometry import FunnelGeometry

    root = Path(__file__).resolve().parents[1]
    case = load_case(root / "cases" / f"{case_name}.toml", [f"simulation.dimension={dim}"])
    if case.test.kind == "slump":
        geom = ConeGeometry(case)
        walls, top = geom.walls(1.6 * geom.height), 1.6 * geom.height
        width = 2.5 * geom.bottom_radius
    else:
        geom = FunnelGeometry(case)
        walls, top = geom.walls(1.3 * geom.height), 1.3 * geom.height
        width = 0.7 * geom.top_width
    checked = 0
    for cell in (0.021 * top, 0.047 * top):
        hi_xy = int(width / cell) + 2
        lo = np.array([-hi_xy, -hi_xy if dim == 3 else 0, -2], np.int64)
        shape = (2 * hi_xy + 1, 2 * hi_xy + 1 if dim == 3 else 1, int(top / cell) + 4)
        paste = np.zeros(shape, np.uint8)
        for lift in (0.0, 0.013 * top, 0.37 * top):
            if case.test.kind == "slump":
                k = walls._index("cone")[0]
                walls.offset[k, -1] = lift
                walls.offset[k, 0] = 0.3 * lift          # off the grid's axis too
            args = (paste, cell, lo, dim, walls.type, walls.geom, walls.offset, walls.active)
            want = wall_faces(*args, cull=False)
            assert want.any()
            assert np.array_equal(wall_faces(*args), want)
            checked += 1
    assert checked == 6
