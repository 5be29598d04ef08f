"""The slump-flow scene: cone geometry and filling, the small case through `sccdem run` at two
pastes (a lower Cs spreads further), the run file, its XDMF description, plots, and the end
of the run (flow ceased or maximum time)."""
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from scc_dem.case import load_case
from scc_dem.cli import app
from scc_dem.plots import plot_run
from scc_dem.scenes.slump import geometry as slump_geometry
from scc_dem.scenes.slump import scene as slump
from scc_dem.scenes.common import element_count

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "cases" / "slump_small.toml"
runner = CliRunner(env={"COLUMNS": "200"})

SLUMP_KEYS = ("spread_diameter_mm", "relative_spread", "slump_mm", "relative_slump",
              "final_height_mm", "t500_s", "filled_height_mm", "ran_off_plate",
              "flow_ceased_at_s")
BASE_KEYS = ("case", "kind", "dimension", "elements", "steps", "time_step_s",
             "simulated_time_s", "wall_time_s", "particle_steps_per_s", "ended_by", "output",
             "seed", "version")


def run_cli(tmp_path, *sets):
    args = ["run", str(SMALL), "--json", "--set", f"output.directory={tmp_path}"]
    for s in sets:
        args += ["--set", s]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    """The small case with the stiffest and the softest paste of the paper (N1, N4)."""
    out = {}
    for cs in (37, 11):
        d = tmp_path_factory.mktemp(f"cs{cs}")
        out[cs] = run_cli(d, f"paste.characteristic_stress_pa={cs}", f"output.name=small_{cs}")
    return out


# ----------------------------------------------------------------------------- geometry, fill


def case_with(*sets, path=SMALL):
    return load_case(path, list(sets))


def test_abrams_cone_volume_and_section():
    c3 = case_with("simulation.dimension=3", path=ROOT / "cases" / "slump_N3_3d.toml")
    c2 = case_with("simulation.coarse_grain=1", path=ROOT / "cases" / "slump_N3.toml")
    assert slump_geometry.ConeGeometry(c3).measure == pytest.approx(5.498e-3, rel=1e-3)   # 5.50 L
    assert slump_geometry.ConeGeometry(c2).measure == pytest.approx(0.045)                # 200/100 × 300 mm
    # 2D at real size: ΣN·t·A elements, about 12 000 (the lead's estimate)
    assert element_count(c2, slump_geometry.ConeGeometry(c2).measure) == pytest.approx(12_000, rel=0.05)


@pytest.mark.parametrize("name,dim,grain", [("slump_N3", 2, 4), ("slump_small", 3, 8)])
def test_fill_puts_the_mix_count_inside_cone_and_hopper_without_contact(name, dim, grain):
    case = case_with(f"simulation.dimension={dim}", f"simulation.coarse_grain={grain}",
                     path=ROOT / "cases" / f"{name}.toml")
    geom = slump_geometry.ConeGeometry(case)
    elements, pos, top = slump_geometry.fill(case, geom, np.random.default_rng(3))
    n = element_count(case, geom.measure)
    assert len(pos) == n == len(elements.radius)
    r = elements.outer_radius
    z = pos[:, -1]
    rho = np.abs(pos[:, 0]) if dim == 2 else np.hypot(pos[:, 0], pos[:, 1])
    assert np.all(z - r > 0) and np.all(z + r < top)
    assert np.all(rho + r < geom.radius_at(z) + 1e-12)    # clear of the slanted wall and hopper
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert np.all(d > r[:, None] + r[None, :])             # no two elements touch
    # reproducible from the seed
    _, again, _ = slump_geometry.fill(case, geom, np.random.default_rng(3))
    np.testing.assert_array_equal(pos, again)


def test_hopper_only_when_the_cone_cannot_hold_the_lattice():
    c2 = case_with("simulation.coarse_grain=1", path=ROOT / "cases" / "slump_N3.toml")  # real size 2D: fits
    g2 = slump_geometry.ConeGeometry(c2)
    *_, top = slump_geometry.fill(c2, g2, np.random.default_rng(1))
    assert top == g2.height and "hopper" not in g2.walls(top).names
    c3 = case_with("simulation.coarse_grain=8", path=ROOT / "cases" / "slump_N3_3d.toml")
    g3 = slump_geometry.ConeGeometry(c3)
    *_, top = slump_geometry.fill(c3, g3, np.random.default_rng(1))
    walls = g3.walls(top)
    assert top > g3.height and walls.names.count("hopper") == 1


def test_end_time_is_fill_plus_lift_plus_max_time():
    c = case_with()
    t = c.test
    assert (t.fill_settle_time_s, t.lift_time_s, t.max_time_s) == (0.3, 0.5, 10.0)   # the file's
    assert slump.end_time(c) == pytest.approx(0.3 + 0.5 + 10.0)
    assert slump.end_time(case_with("test.max_time_s=2")) == pytest.approx(0.3 + 0.5 + 2.0)


# ----------------------------------------------------------------------------- the small case


def test_result_object_has_the_documented_keys(small_runs):
    res = small_runs[37]
    for key in BASE_KEYS + SLUMP_KEYS:
        assert key in res, key
    assert res["kind"] == "slump" and res["dimension"] == 2
    assert res["ended_by"] in ("flow_ceased", "max_time")
    assert res["t500_s"] is None                       # 2D: not measured
    assert res["relative_spread"] == pytest.approx(res["spread_diameter_mm"] / 100.0)
    assert res["relative_slump"] == pytest.approx(res["slump_mm"] / 150.0)
    assert res["slump_mm"] == pytest.approx(150.0 - res["final_height_mm"])
    assert "profile_height_m" not in res               # arrays live in the run file only
    # the fill's settling is timed apart from the recorded run, and is not free
    assert res["filled_to_brim"] and 0.0 < res["fill_wall_time_s"] < 600.0
    assert Path(res["json_file"]).is_file()
    assert json.loads(Path(res["json_file"]).read_text())["elements"] == res["elements"]


def test_the_cone_is_lifted_and_the_sample_spreads(small_runs):
    for res in small_runs.values():
        # wider than the cone's base; N1 least (396 mm at seed 1): in the half-size cone its
        # yield stress stands against half the standard cone's head
        assert res["relative_spread"] > 1.5
        assert res["final_height_mm"] < res["filled_height_mm"]
        assert 0 < res["relative_slump"] < 1
        assert not res["ran_off_plate"]
        assert res["mean_speed_at_lift_mm_s"] < 20     # the fill was at rest when lifted
        assert res["flow_ceased_at_s"] is None or res["flow_ceased_at_s"] >= res["lift_started_at_s"]
        # the deposit has stopped spreading: its diameter over the run's last 0.2 s (the
        # flow-ceased hold) moved by less than a millimetre (with the default law a lone
        # element jittering at the deposit's edge under the paste's pressure can hold the
        # mean speed near the flow-ceased threshold, so the run may go on to max_time; the
        # next test checks the flow-ceased ending itself)
        with h5py.File(res["output"], "r") as f:
            t = f["observables/spread_diameter/time"][:]
            d = f["observables/spread_diameter/value"][:]
        last = t >= t[-1] - 0.2
        assert 1e3 * float(np.ptp(d[last])) < 1.0
        assert 1e3 * float(d[-1]) == pytest.approx(res["spread_diameter_mm"], rel=0.05)


def test_the_run_ends_when_the_flow_has_ceased(tmp_path):
    """The flow-ceased ending, on the paper's law with the bond raised (the small case as it
    was before the calibrated defaults): it comes to rest within 1.5 s of the lift."""
    res = run_cli(tmp_path, "simulation.contact_law=two_phase", "paste.bond_alpha_0=30",
                  "paste.bond_alpha_1=30", "test.max_time_s=1.5")
    assert res["ended_by"] == "flow_ceased"
    assert res["flow_ceased_at_s"] >= res["lift_started_at_s"]
    assert res["flow_ceased_by"] in ("mean_speed", "deposit_at_rest")
    # quiet for the hold time, and the cone's rim above the deposit (150 mm/s lift)
    assert res["simulated_time_s"] >= res["flow_ceased_at_s"] + 0.2 - 1e-9
    rim = 0.3 * (res["simulated_time_s"] - res["lift_started_at_s"])
    assert rim > res["final_height_mm"] / 1e3


def test_lower_cs_spreads_further(small_runs):
    """N4 (Cs = 11 Pa) spreads further than N1 (37 Pa), and slumps more: with the calibrated
    defaults (α = 30, η = 30 Pa·s) 487 against 396 mm at seed 1 (ratio 1.23; the film's
    viscosity, the same for every paste, narrows it from α = 50, η = 5's 391 / 282), so
    1.15× leaves a seed's scatter of room (ASTM C1611: 27 mm in ~450)."""
    assert small_runs[11]["spread_diameter_mm"] > 1.15 * small_runs[37]["spread_diameter_mm"]
    assert small_runs[11]["relative_slump"] > small_runs[37]["relative_slump"]


def test_run_ends_at_the_maximum_time_when_the_flow_goes_on(tmp_path):
    res = run_cli(tmp_path, "test.fill_settle_time_s=0.05", "test.lift_time_s=0.1",
                  "test.max_time_s=0.05", "output.frame_interval_s=0")
    assert res["ended_by"] == "max_time" and res["flow_ceased_at_s"] is None
    assert res["flow_ceased_by"] is None
    # the lift starts once the brim-full fill is at rest (at least fill_settle_time_s), and
    # the run ends lift_time_s + max_time_s later
    assert res["lift_started_at_s"] >= 0.05
    assert res["simulated_time_s"] == pytest.approx(res["lift_started_at_s"] + 0.15,
                                                    abs=2 * res["time_step_s"])
    with h5py.File(res["output"], "r") as f:
        assert "particles/all/position" not in f           # no frames asked, none written
        assert "spread_diameter" in f["observables"]


# ----------------------------------------------------------------------------- the run file


def test_run_file_holds_what_the_docs_say(small_runs):
    res = small_runs[37]
    with h5py.File(res["output"], "r") as f:
        assert f.attrs["complete"] and f.attrs["kind"] == "slump" and f.attrs["dimension"] == 2
        n = int(f.attrs["n_particles"])
        assert n == res["elements"]
        part = f["particles/all"]
        assert {k for k in part if isinstance(part[k], h5py.Group)} == {"box", "position",
                                                                        "velocity", "radius"}
        frames = part["position/value"].shape[0]
        assert part["position/value"].shape == (frames, n, 2) and frames >= 10
        assert part["radius/value"].shape == (frames, n)
        assert part.attrs["paste_layer_thickness"] > 0
        obs = f["observables"]
        assert {"spread_diameter", "deposit_height", "kinetic_energy"} <= set(obs)
        for name in ("spread_diameter", "deposit_height", "kinetic_energy"):
            g = obs[name]
            assert g["time"].shape == g["value"].shape == g["step"].shape
        assert obs["spread_diameter/value"].attrs["unit"] == "m"
        t = obs["spread_diameter/time"][()]
        assert t[-1] == pytest.approx(res["simulated_time_s"], abs=0.011)
        # the history ends at (within one sample of) the final state
        assert obs["spread_diameter/value"][-1] * 1e3 == pytest.approx(res["spread_diameter_mm"], rel=0.02)
        results = f["results"]
        x, h = results["profile_position_m"][()], results["profile_height_m"][()]
        assert x.shape == h.shape and len(x) > 5
        assert np.max(h) * 1e3 > res["final_height_mm"] * 0.9
        stored = json.loads(results.attrs["json"])
        for key in SLUMP_KEYS:
            assert key in stored
        assert stored["relative_spread"] == pytest.approx(res["relative_spread"])
        assert json.loads(f["parameters/case_resolved"].attrs["json"])["test"]["cone_height_mm"] == 150


def test_xdmf_parses_and_points_at_existing_datasets(small_runs):
    h5 = Path(small_runs[37]["output"])
    xdmf = h5.with_suffix(".xdmf")
    root = ET.parse(xdmf).getroot()
    grids = root.findall(".//Grid[@GridType='Uniform']")
    with h5py.File(h5, "r") as f:
        assert len(grids) == f["particles/all/position/value"].shape[0]
        refs = [item.text.strip() for item in root.iter("DataItem") if item.get("Format") == "HDF"]
        assert refs
        for ref in refs:
            file_part, path = ref.split(":", 1)
            assert (xdmf.parent / file_part).resolve() == h5.resolve()
            assert path in f, path
        dims = [int(v) for v in grids[0].find("Geometry/DataItem/DataItem[@Format='HDF']")
                .get("Dimensions").split()]
        assert tuple(dims) == f["particles/all/position/value"].shape


def test_plots_of_a_slump_run(small_runs, tmp_path):
    files = plot_run(small_runs[11]["output"], tmp_path)
    names = {p.name for p in files}
    assert "small_11_profile.png" in names and "small_11_history.png" in names
    assert any("snapshot" in n for n in names)
    for p in files:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


# ----------------------------------------------------------------------------- 3D


def test_3d_slump_runs_to_the_end(tmp_path):
    """A tiny 3D run (half-size cone, grains ×8): the 3D path, its two diameters and t500.

    0.3 s after the lift the sample is still spreading, so the run goes to its end (fill +
    lift + maximum time). t500 is the time the recorded flow front first touches the circle,
    500 mm scaled to the half-size cone (250 mm): None exactly when the recorded front never
    reaches it, else its first crossing — and the same history gives a crossing time for a
    circle it surely reaches (150 mm), so the path is exercised."""
    from scc_dem import measure
    res = run_cli(tmp_path, "simulation.dimension=3", "simulation.coarse_grain=8",
                  "test.fill_settle_time_s=0.3", "test.lift_time_s=0.3", "test.max_time_s=0.3",
                  "output.frame_interval_s=0.2")
    assert res["dimension"] == 3 and res["ended_by"] == "max_time"
    # brim-full fill: the lift starts once the fill is at rest (≥ fill_settle_time_s)
    assert res["lift_started_at_s"] >= 0.3
    assert res["simulated_time_s"] == pytest.approx(res["lift_started_at_s"] + 0.6,
                                                    abs=2 * res["time_step_s"])
    # EN 12350-8: D is the mean of the largest diameter and the one perpendicular to it;
    # the largest is at least either axis diameter through the cone axis
    d1, d2 = res["spread_diameter_max_mm"], res["spread_diameter_perpendicular_mm"]
    assert res["spread_diameter_mm"] == pytest.approx(0.5 * (d1 + d2))
    assert d1 >= d2 and d1 >= max(res["spread_extents_mm"]) - 1e-9
    assert res["relative_spread"] > 1.0
    assert res["t500_circle_mm"] == pytest.approx(250.0)    # half-size cone: half the circle
    with h5py.File(res["output"], "r") as f:
        t = f["observables/front_diameter/time"][()]
        d = f["observables/front_diameter/value"][()]
    # t500 is the first crossing of the (scaled) 500 mm circle in the recorded front history:
    # None exactly when the front never reaches it
    crossing = measure.t500(t, d, 0.25, start_time=res["lift_started_at_s"])
    if d.max() < 0.25:
        assert res["t500_s"] is None and crossing is None
    else:
        assert res["t500_s"] is not None and res["t500_s"] == pytest.approx(crossing)
    t150 = measure.t500(t, d, 0.15, start_time=res["lift_started_at_s"])
    assert t150 is not None and 0 < t150 < res["simulated_time_s"] - res["lift_started_at_s"]
    assert math.isfinite(res["final_height_mm"]) and res["final_height_mm"] < res["filled_height_mm"]
    with h5py.File(res["output"], "r") as f:
        assert f["particles/all/position/value"].shape[2] == 3


# ----------------------------------------------------------------------------- the brim-full fill

#: a paste whose layers (zone B) are soft beside its bridges: scaled to ρ·V after the first
#: strike-off, the sample compressed under the heavier weight springs up (14 % in one pass)
#: (with the paste's pressure off, as when the spring-up was found: it is the contacts' own)
SOFT_LAYERS = ("simulation.contact_law=two_phase_bingham", "paste.bond_alpha_0=1000",
               "paste.bond_alpha_1=3", "paste.yield_alpha=3", "paste.characteristic_stress_pa=11",
               "paste.pressure_share=0",
               # the default step, not the small case's doubled one: at f = 0.2 this paste's
               # top rises 13.3 mm above the brim (1.9 outer diameters) in the lift's first
               # 0.05 s, at f = 0.1 9.7 mm (seed 1)
               "simulation.time_step_safety=0.1")


def test_the_brim_full_cone_is_at_the_brim_when_lifted_and_does_not_spring_up(tmp_path):
    res = run_cli(tmp_path, *SOFT_LAYERS, "test.max_time_s=0.05")
    case = case_with(*SOFT_LAYERS)
    with h5py.File(res["output"], "r") as f:
        layer = float(f["particles/all"].attrs["paste_layer_thickness"])
        core = 2.0 * float(np.mean(f["particles/all/radius/value"][0]))
        t = f["observables/deposit_height/time"][:]
        h = f["observables/deposit_height/value"][:]
    d_out_mm = 1e3 * (core + 2.0 * layer)
    brim = 150.0
    # at the lift: the sample's top at the brim, its mass ρ·V, at rest
    assert abs(res["filled_height_mm"] - brim) <= d_out_mm
    assert res["total_mass_kg"] == pytest.approx(res["reference_mass_kg"], rel=0.05)
    assert res["mean_speed_at_lift_mm_s"] < 2.0
    # re-settled and struck again until the scaling no longer moved it
    assert 2 <= res["strike_off_passes"] <= 3
    factors = res["mass_scale_factors"]
    assert len(factors) == res["strike_off_passes"]
    assert res["mass_scale_factor"] == pytest.approx(float(np.prod(factors)))
    assert res["struck_mass_kg"] * res["mass_scale_factor"] == pytest.approx(res["total_mass_kg"])
    # 0.05 s into the lift the deposit has not sprung up (before the passes: by 18 mm, 2.6
    # outer diameters, above the brim); the rising cone's drag alone lifts the top by about
    # one diameter in that time (6.3 mm with a pour settled under the film's viscosity,
    # 7.6 mm without), so the bound is 1.5 diameters
    after = (t >= res["lift_started_at_s"] - 1e-9) & (t <= res["lift_started_at_s"] + 0.05 + 1e-6)
    assert after.sum() >= 5
    assert 1e3 * float(np.max(h[after])) <= brim + 1.5 * d_out_mm
    assert case.test.cone_height_mm == brim


def test_a_fill_that_does_not_reach_the_brim_stops_with_an_error_and_writes_nothing(tmp_path):
    """Too little poured (the 2D small cone settles below its brim at 1.5 ×): nothing to
    strike off, so the run stops naming test.overfill instead of scaling the masses of a
    container that is not full."""
    out = tmp_path / "out"
    r = runner.invoke(app, ["run", str(SMALL), "--json", "--set", f"output.directory={out}",
                            "--set", "test.overfill=1.05"])
    assert r.exit_code != 0
    assert "test.overfill" in r.output and "below the brim" in r.output
    assert "Traceback" not in r.output
    assert not out.exists() or not any(out.iterdir())
    # the default pours enough
    assert slump.overfill_of(case_with()) == 2.0
