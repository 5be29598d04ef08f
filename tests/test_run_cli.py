"""`sccdem run` and `sccdem plot` through typer's runner, on a tiny settle scene."""
import json

import h5py
import pytest
from typer.testing import CliRunner

from scc_dem.cli import app

runner = CliRunner()
CASE = "cases/bench_settle.toml"
TINY = ["--set", "test.lattice_nx=3", "--set", "test.lattice_ny=3", "--set", "test.lattice_nz=3",
        "--set", "test.steps=300", "--set", "output.frame_interval_s=0.001"]


def _run(tmp_path, *extra):
    return runner.invoke(app, ["run", CASE, *TINY, "--set", f"output.directory={tmp_path}", *extra])


def test_run_json_prints_only_the_result(tmp_path):
    res = _run(tmp_path, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["kind"] == "settle" and out["elements"] == 27 and out["steps"] == 300
    assert out["ended_by"] == "steps"
    # 27 grains fall from at most 1 + 2·1.7 mm onto the floor: the mean height drops
    assert 0 < out["mean_height_m"] < 1e-3 + 1.7e-3
    assert out["time_step_s"] == pytest.approx(1e-5)
    assert 0 < out["time_step_s"] / out["critical_time_step_s"] < 1
    with h5py.File(out["output"]) as f:
        assert f.attrs["complete"]
        assert f["particles/all/position/value"].shape[1:] == (27, 3)
        assert "angular_velocity" not in f["particles/all"]     # not asked for: not written
    assert json.loads((tmp_path / "bench_settle.json").read_text())["steps"] == 300


def test_run_is_reproducible(tmp_path):
    a = json.loads(_run(tmp_path / "a", "--json").stdout)
    b = json.loads(_run(tmp_path / "b", "--json").stdout)
    assert a["mean_height_m"] == b["mean_height_m"]
    assert a["kinetic_energy_j"] == b["kinetic_energy_j"]


def test_time_step_above_the_limit_is_refused(tmp_path):
    res = _run(tmp_path, "--set", "simulation.time_step_s=1e-3")
    assert res.exit_code == 2
    assert "simulation.time_step_s" in res.stderr and "stable limit" in res.stderr
    assert "Traceback" not in res.output
    assert not (tmp_path / "bench_settle.h5").exists()


def test_forced_unstable_step_stops_with_a_message_and_a_readable_file(tmp_path):
    res = _run(tmp_path, "--set", "simulation.time_step_s=2e-4",
               "--set", "simulation.force_time_step=true", "--set", "test.steps=2000")
    assert res.exit_code == 3              # a stability stop, distinct from bad input (2)
    assert "unstable" in res.stderr and "Traceback" not in res.output
    # a run that stopped early keeps its partial file (the final name is for complete runs)
    with h5py.File(tmp_path / "bench_settle.partial.h5", "r", swmr=True) as f:
        assert not f.attrs["complete"]
        assert f["particles/all/position/value"].shape[0] >= 1


def test_plot_command(tmp_path):
    out = json.loads(_run(tmp_path, "--json").stdout)
    res = runner.invoke(app, ["plot", out["output"], "--out", str(tmp_path / "png")])
    assert res.exit_code == 0, res.output
    files = res.stdout.split()
    assert files and all(f.endswith(".png") for f in files)


def test_plot_of_a_missing_file_exits_2(tmp_path):
    res = runner.invoke(app, ["plot", str(tmp_path / "nope.h5")])
    assert res.exit_code == 2 and "no such run file" in res.stderr
