"""Values that are each valid but contradict each other get one clear line (exit 2)."""
import pytest
from typer.testing import CliRunner

from scc_dem.cli import app

runner = CliRunner(env={"COLUMNS": "200"})


@pytest.mark.parametrize("case,sets,key,words", [
    ("slump_small", ["output.frame_interval_s=100"], "output.frame_interval_s",
     "longer than the run (10.8 s)"),
    ("vfunnel_small", ["output.frame_interval_s=1000"], "output.frame_interval_s",
     "longer than the run"),
    ("vfunnel_small", ["test.outlet_width_mm=1.5"], "test.outlet_width_mm",
     "narrower than the largest grain (1.7 mm)"),
    ("vfunnel_small", ["simulation.coarse_grain=20"], "simulation.coarse_grain",
     "elements across the outlet"),
    ("slump_small", ["simulation.coarse_grain=20"], "simulation.coarse_grain",
     "elements across the cone's top"),
    ("slump_small", ["test.cone_top_diameter_mm=1"], "test.cone_top_diameter_mm",
     "narrower than the largest grain"),
    ("slump_small", ["test.base_plate_size_mm=50"], "test.base_plate_size_mm",
     "the cone does not fit on the plate"),
    ("slump_small", ["simulation.neighbor_skin_max_fraction=0.05"],
     "simulation.neighbor_skin_max_fraction", "below neighbor_skin_fraction (0.1)"),
])
def test_contradictory_values_are_named(case, sets, key, words):
    args = ["check", f"cases/{case}.toml"]
    for s in sets:
        args += ["--set", s]
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    assert f"{key}: " in res.stderr and words in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.output


def test_every_example_case_is_consistent():
    from pathlib import Path
    for path in sorted(Path("cases").glob("*.toml")):
        res = runner.invoke(app, ["check", str(path), "--json"])
        assert res.exit_code == 0, (path, res.stderr)
