"""The parallel pair pass (simulation threads > 1) against the serial one."""
import numpy as np
import pytest

from scc_dem.contact import LAW_HOOKE, LAW_TWO_PHASE, hooke_params, two_phase_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.walls import Plane, WallSet


def _column(law, threads, steps=4000):
    """A jittered column of 6 x 6 x 12 grains falling into a box (3D)."""
    rng = np.random.default_rng(7)
    a, r = 1.7e-3, 0.7e-3
    k, j, i = np.meshgrid(np.arange(12), np.arange(6), np.arange(6), indexing="ij")
    pos = np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a, 1e-3 + k.ravel() * a])
    pos[:, :2] += rng.uniform(-5e-5, 5e-5, (len(pos), 2))
    layer = 0.0 if law == LAW_HOOKE else 0.08e-3
    st = make_state(pos, r, layer, density=2560.0)
    walls = WallSet(3)
    walls.add("floor", Plane((0, 0, 0), (0, 0, 1)))
    walls.add("x0", Plane((0, 0, 0), (1, 0, 0))).add("x1", Plane((6 * a, 0, 0), (-1, 0, 0)))
    walls.add("y0", Plane((0, 0, 0), (0, 1, 0))).add("y1", Plane((0, 6 * a, 0), (0, -1, 0)))
    p = (hooke_params(2000.0, 0.3, 0.5) if law == LAW_HOOKE
         else two_phase_params(k_a=2000.0, cs=200.0, alpha0=1.0, alpha1=1.0))
    ts = choose_time_step(law, p, st.radius, st.layer, st.mass, safety=0.1)
    sim = Simulation(st, walls, law, p, ts, gravity=(0, 0, -9.81), threads=threads)
    sim.run(steps=steps)
    return st


def test_parallel_pass_matches_serial_and_repeats_exactly():
    for law in (LAW_HOOKE, LAW_TWO_PHASE):
        serial = _column(law, 1)
        par = _column(law, 2)
        again = _column(law, 2)
        # same chunking -> bit-identical; other summation order -> round-off apart only,
        # while the grains have moved by millimetres
        assert np.array_equal(par.position, again.position)
        moved = np.abs(serial.position[:, 2] - (1e-3 + np.repeat(np.arange(12), 36) * 1.7e-3)).max()
        assert moved > 1e-3
        assert np.abs(par.position - serial.position).max() < 1e-9


def test_importing_sccdem_keeps_numpys_blas_to_one_thread_unless_asked():
    """An OpenBLAS pool busy-waits between calls; sccdem sets one BLAS thread before NumPy
    loads (scc_dem/__init__.py), and leaves a value the user set alone."""
    import os
    import subprocess
    import sys

    code = ("import scc_dem, os, numpy as np; a = np.ones(200_000); "
            "[np.dot(a, a) for _ in range(20)]; "
            "print(os.environ['OPENBLAS_NUM_THREADS'], len(os.listdir('/proc/self/task')))")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "1"
    if os.path.isdir("/proc/self/task"):
        assert int(out[1]) == 1, "an N-long dot started a BLAS thread"
    env["OPENBLAS_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "2"


def test_the_energies_are_plain_sums():
    """Kinetic and potential energy against their definitions (no BLAS in the sums)."""
    rng = np.random.default_rng(3)
    st = make_state(rng.random((50, 3)), 1e-3, 0.0, density=2500.0)
    st.velocity[:] = rng.normal(size=(50, 3))
    st.angular_velocity[:] = rng.normal(size=(50, 3))
    ke = 0.5 * sum(st.mass[i] * st.velocity[i] @ st.velocity[i]
                   + st.inertia[i] * st.angular_velocity[i] @ st.angular_velocity[i]
                   for i in range(50))
    assert st.kinetic_energy() == pytest.approx(ke, rel=1e-12)
    g = np.array([0.0, 0.0, -9.81])
    assert st.potential_energy(g) == pytest.approx(
        sum(st.mass[i] * 9.81 * st.position[i, 2] for i in range(50)), rel=1e-12)


def test_owned_chunks_give_the_serial_forces_for_any_chunk_count():
    """The parallel force pass (chunks owning their rows, spills past a chunk's end, each
    chunk's walls in its chunk) gives the serial pass's forces, torques, wall forces and
    histories to round-off, for 2 and 3 chunks, on a packed column with walls and bridges."""
    from scc_dem.contact import LAW_BINGHAM

    rng = np.random.default_rng(3)
    a, r = 1.7e-3, 0.7e-3
    k, j, i = np.meshgrid(np.arange(10), np.arange(5), np.arange(5), indexing="ij")
    pos = np.column_stack([(i.ravel() + 0.5) * a, (j.ravel() + 0.5) * a, 1e-3 + k.ravel() * a])
    pos[:, :2] += rng.uniform(-5e-5, 5e-5, (len(pos), 2))
    st = make_state(pos, r, 0.08e-3, density=2560.0)
    walls = WallSet(3)
    walls.add("floor", Plane((0, 0, 0), (0, 0, 1)))
    walls.add("x0", Plane((0, 0, 0), (1, 0, 0))).add("x1", Plane((5 * a, 0, 0), (-1, 0, 0)))
    walls.add("y0", Plane((0, 0, 0), (0, 1, 0))).add("y1", Plane((0, 5 * a, 0), (0, -1, 0)))
    p = two_phase_params(k_a=2000.0, cs=200.0, alpha0=1.0, alpha1=1.0, alpha_yield=1.0,
                         viscosity=1.0, mu_roll=0.1)
    ts = choose_time_step(LAW_BINGHAM, p, st.radius, st.layer, st.mass, safety=0.1)
    sim = Simulation(st, walls, LAW_BINGHAM, p, ts, gravity=(0, 0, -9.81))
    sim.run(steps=6000)             # landed: bridges, wall contacts
    assert np.count_nonzero(sim._hist_b) > 50 and np.count_nonzero(sim._hw_b) > 5
    from scc_dem.engine.forces import balanced_chunks
    rows = np.repeat(np.arange(len(pos)), np.diff(sim._nb_start))
    bridged = sim._hist_b != 0
    for chunks in (2, 3):       # some bridged pairs reach across a chunk's end: the spills
        ends = balanced_chunks(sim._nb_start, sim._nb_j, sim._pos_at_build, st.radius, st.layer,
                               chunks)[0, 1:-1]
        assert any(np.any(bridged & (rows < e) & (sim._nb_j >= e)) for e in ends)
    names = ("_hist_t", "_hist_r", "_hist_b", "_hw_t", "_hw_r", "_hw_b")
    saved = {n: getattr(sim, n).copy() for n in names}
    got = {}
    for chunks in (1, 2, 3):
        for n in names:
            getattr(sim, n)[...] = saved[n]
        sim.threads, sim._fbuf = chunks, None
        sim._forces()
        got[chunks] = (st.force.copy(), st.torque.copy(), sim.wall_force.copy(),
                       [getattr(sim, n).copy() for n in names])
    f1, t1, w1, h1 = got[1]
    assert np.abs(f1).max() > 0 and np.abs(t1).max() > 0 and np.abs(w1).max() > 0
    for chunks in (2, 3):
        f, t, w, h = got[chunks]
        assert np.allclose(f, f1, rtol=0, atol=1e-12 * np.abs(f1).max())
        assert np.allclose(t, t1, rtol=0, atol=1e-12 * np.abs(t1).max())
        assert np.allclose(w, w1, rtol=0, atol=1e-12 * np.abs(w1).max())
        for x, y in zip(h, h1):
            assert np.allclose(x, y, rtol=0, atol=1e-12 * max(np.abs(y).max(), 1e-300))


def test_threads_auto_is_the_cores_this_process_may_use_and_the_result_says_so(tmp_path):
    """``simulation.threads = "auto"`` passes validation and resolves to the cores the process
    may run on, capped by Numba's thread count (a sweep worker's share); other strings and
    counts below 1 are refused with the key named; a run's result records the count it used."""
    import os

    import numba

    from scc_dem.case import load_case
    from scc_dem.engine.simulation import resolve_threads
    from scc_dem.errors import CaseError
    from scc_dem.scenes import scene

    case = "cases/bench_settle.toml"
    assert load_case(case, ["simulation.threads=auto"]).simulation.threads == "auto"
    for bad, word in (("all", 'an integer or "auto"'), ("0", 'or "auto"'), ("1.5", "integer")):
        with pytest.raises(CaseError) as err:
            load_case(case, [f"simulation.threads={bad}"])
        assert "simulation.threads" in str(err.value) and word in str(err.value)
    cores = len(os.sched_getaffinity(0))
    assert resolve_threads("auto") == min(cores, numba.get_num_threads())
    assert resolve_threads(3) == 3 and resolve_threads(1) == 1
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)            # as a sweep worker with one core to itself
        assert resolve_threads("auto") == 1
    finally:
        numba.set_num_threads(old)
    res = scene("settle").run(load_case(case, [
        "simulation.threads=auto", "test.steps=20", "test.lattice_nz=4",
        f"output.directory={tmp_path}"]))
    assert res["threads"] == resolve_threads("auto") and res["steps"] == 20
