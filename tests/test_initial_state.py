"""`[initial] state = "FILE"`: a run starts from the packing of an earlier run file or of a
LAMMPS data file (atom_style sphere), both written here by the test."""
import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from scc_dem.case import load_case
from scc_dem.cli import app
from scc_dem.output import RunWriter, read_run
from scc_dem.scenes.slump.geometry import ConeGeometry, fill

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
SHORT_SLUMP = ["--set", "test.fill_settle_time_s=0.02", "--set", "test.lift_time_s=0.02",
               "--set", "test.max_time_s=0.02", "--set", "output.frame_interval_s=0.01",
               "--set", "output.fields=[\"position\", \"velocity\", \"radius\"]"]


def _run(case, out, *sets):
    res = runner.invoke(app, ["run", case, "--json", "--quiet", "--set",
                              f"output.directory={out}", *sets])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_start_from_an_earlier_run_file(tmp_path):
    """A packing written as a run file (fewer, smaller elements than the scene's own fill,
    moving) is where the new run's first frame starts, velocities and radii included."""
    case = load_case(ROOT / "cases" / "slump_small.toml")
    geom = ConeGeometry(case)
    elements, pos, _ = fill(case, geom, np.random.default_rng(5))
    keep = slice(0, len(pos) - 20)
    pos, radius = pos[keep], 0.9 * elements.radius[keep]
    vel = np.random.default_rng(6).normal(0.0, 0.01, pos.shape)
    path = tmp_path / "packing.h5"
    with RunWriter(path, dimension=2, n_particles=len(pos), fields=["position", "velocity",
                   "radius"], kind="slump", case_given={}, case_resolved={}, box_lo=[-1, 0],
                   box_hi=[1, 1], creator_version="test") as w:
        w.write_frame(0, 0.0, {"position": pos + 1.0, "velocity": 0 * vel, "radius": radius})
        w.write_frame(7, 0.1, {"position": pos, "velocity": vel, "radius": radius})
    res = _run("cases/slump_small.toml", tmp_path / "out", "--set", f"initial.state={path}",
               *SHORT_SLUMP)
    assert res["elements"] == len(pos)
    first = read_run(res["output"])["frame"](0)
    np.testing.assert_array_equal(first["position"], pos)      # the last frame of the file
    np.testing.assert_array_equal(first["velocity"], vel)
    np.testing.assert_array_equal(first["radius"], radius)


LAMMPS = """LAMMPS data file written by the test (atom_style sphere)

{n} atoms
1 atom types

0.0 0.034 xlo xhi
0.0 0.034 ylo yhi
0.0 0.1 zlo zhi

Atoms # sphere

{atoms}

Velocities

{velocities}
"""


def test_start_from_a_lammps_data_file(tmp_path):
    rng = np.random.default_rng(2)
    n = 12
    grid = np.stack(np.meshgrid(np.arange(3), np.arange(2), np.arange(2), indexing="ij"), -1)
    pos = (grid.reshape(-1, 3) + 0.5) * 2.2e-3 + np.array([5e-3, 5e-3, 1e-3])
    diameter = rng.uniform(1.4e-3, 1.7e-3, n)
    vel = rng.normal(0.0, 0.01, (n, 3))
    omega = rng.normal(0.0, 1.0, (n, 3))
    order = rng.permutation(n)                     # rows in any order: sorted by id
    num = lambda v: repr(float(v))                  # noqa: E731 (shortest exact decimal)
    atoms = "\n".join(f"{i + 1} 1 {num(diameter[i])} 2560 {' '.join(map(num, pos[i]))} 0 0 0"
                      for i in order)
    velocities = "\n".join(f"{i + 1} {' '.join(map(num, (*vel[i], *omega[i])))}"
                           for i in order)
    path = tmp_path / "start.data"
    path.write_text(LAMMPS.format(n=n, atoms=atoms, velocities=velocities))
    res = _run("cases/bench_settle.toml", tmp_path / "out", "--set", f"initial.state={path}",
               "--set", "test.steps=20", "--set", "output.frame_interval_s=0.001",
               "--set", "output.fields=[\"position\", \"velocity\", \"radius\", \"angular_velocity\"]")
    assert res["elements"] == n
    first = read_run(res["output"])["frame"](0)
    np.testing.assert_array_equal(first["position"], pos)
    np.testing.assert_array_equal(first["velocity"], vel)
    np.testing.assert_array_equal(first["angular_velocity"], omega)
    np.testing.assert_array_equal(first["radius"], 0.5 * diameter)


def test_bad_initial_states_exit_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.data"
    bad.write_text("title\n\n3 atoms\n\nAtoms # sphere\n\n1 1 0.001 2500 0 0\n")
    wrong_dim = tmp_path / "w.h5"
    with RunWriter(wrong_dim, dimension=3, n_particles=1, fields=["position"], kind="x",
                   case_given={}, case_resolved={}, box_lo=[0, 0, 0], box_hi=[1, 1, 1],
                   creator_version="t") as w:
        w.write_frame(0, 0.0, {"position": np.zeros((1, 3))})
    for state, words in ((tmp_path / "absent.h5", "no such file"),
                         (bad, "id type diameter density x y z"),
                         (wrong_dim, "is a 3D run, the case is 2D")):
        res = runner.invoke(app, ["run", "cases/slump_small.toml", "--set",
                                  f"output.directory={tmp_path}", "--set",
                                  f"initial.state={state}", *SHORT_SLUMP])
        assert res.exit_code == 2, res.output
        assert "initial.state" in res.stderr and words in res.stderr, res.stderr
        assert "Traceback" not in res.output
