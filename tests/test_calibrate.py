"""`sccdem calibrate`: the fitting core recovers known coefficients from results a stand-in
model produced (smooth, and rough like a chaotic simulator), reads the measurements and the
options strictly, runs its batches through the sweep machinery, and one small end-to-end
fit of Cs on the small 2D slump case through the command (its CSV, JSON and plot)."""
import csv
import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scc_dem import calibrate as cal
from scc_dem import sweep as sw
from scc_dem.cli import app
from scc_dem.errors import CaseError

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "cases" / "slump_small.toml"
runner = CliRunner(env={"COLUMNS": "200"})

A1, A0 = "paste.bond_alpha_1", "paste.bond_alpha_0"
CS_ROWS = (11.0, 22.0, 29.0, 37.0)             # the paper's N4, N3, N2, N1


def spread(cs, a1, a0):
    """A stand-in for the slump test: D falls with the bond α1·Cs, a little with α0."""
    return 900.0 - 160.0 * math.log(1.0 + a1 * cs / 40.0) - 0.5 * a0


def flow_time(cs, a1, a0):
    """A stand-in for the V-funnel: t_v grows with both."""
    return 2.0 + 0.004 * a1 * cs + 0.02 * a0


def rough(point, scale):
    """Deterministic jitter of ±scale, a function of the point: the roughness of a chaotic
    simulator (the same input gives the same output, a small change a random one)."""
    h = hash(tuple(round(v, 9) for v in point.values())) % 10_007
    return scale * (2.0 * h / 10_006 - 1.0)


def stand_in(jitter_mm=0.0):
    def model(points, rows):
        out = []
        for p in points:
            a1, a0 = p.get(A1, 30.0), p.get(A0, 10.0)
            out.append([{"spread_diameter_mm": spread(r.cs, a1, a0) + rough(p, jitter_mm),
                         "flow_time_s": flow_time(r.cs, a1, a0)} for r in rows])
        return out
    return model


def measured_rows(a1, a0, targets=("spread_diameter_mm", "flow_time_s")):
    rows = []
    for i, cs in enumerate(CS_ROWS):
        m = {"spread_diameter_mm": spread(cs, a1, a0), "flow_time_s": flow_time(cs, a1, a0)}
        rows.append(cal.Row(i, f"Cs={cs:g}", (f"{cal.CS_KEY}={cs}",), {cal.CS_KEY: cs},
                            measured={t: m[t] for t in targets}, cs=cs))
    return rows


# ----------------------------------------------------------------------------- the search


def test_recovers_two_coefficients_from_spread_and_flow_time():
    """α1 = 27, α0 = 12 made the 'measurements' (4 pastes × D and t_v); the bounded search
    from a 3 × 3 grid over α1 ∈ [5, 60], α0 ∈ [1, 40] finds them to 0.1 %."""
    params = cal.parse_parameters([A1, A0], [f"{A1}=5:60", f"{A0}=1:40"])
    result = cal.fit(params, measured_rows(27.0, 12.0), stand_in(), refine=40)
    assert result.values[A1] == pytest.approx(27.0, rel=1e-3)
    assert result.values[A0] == pytest.approx(12.0, rel=1e-3)
    assert result.rms < 1e-3
    assert result.settings["grid_points"] == 9
    assert [e.stage for e in result.evaluations[:9]] == ["grid"] * 9
    assert result.std[A1] is not None and result.std[A1] > 0
    assert not any(result.at_bound.values())


def test_recovers_through_the_roughness_of_a_chaotic_simulator():
    """The same with ±8 mm of deterministic jitter on D (a slump run's scatter): the large
    finite-difference step sees through it; α1 comes back within 5 %."""
    params = cal.parse_parameters([A1], [f"{A1}=5:60"])
    rows = measured_rows(27.0, 10.0, targets=("spread_diameter_mm",))
    result = cal.fit(params, rows, stand_in(jitter_mm=8.0))
    assert result.values[A1] == pytest.approx(27.0, rel=0.05)
    assert result.settings["grid_points"] == 5
    assert result.settings["refine_points"] <= 8          # the default budget, 4·(k + 1)
    assert result.rms < 0.5                              # jitter / σ = 8/27 at most


def test_fits_cs_of_one_mix_from_replicate_spreads():
    """Cs for one mix: three replicate D of the same mix (no Cs column), Cs = 17.3 Pa."""
    truth = 17.3
    rows = [cal.Row(i, f"rep {i}", measured={"spread_diameter_mm": spread(truth, 30.0, 10.0) + d})
            for i, d in enumerate((-5.0, 0.0, 5.0))]

    def model(points, rows):
        return [[{"spread_diameter_mm": spread(p[cal.CS_KEY], 30.0, 10.0)} for _ in rows]
                for p in points]

    params = cal.parse_parameters([cal.CS_KEY], [f"{cal.CS_KEY}=5:40"])
    result = cal.fit(params, rows, model)
    assert result.values[cal.CS_KEY] == pytest.approx(truth, rel=2e-3)
    table = cal.row_table(result)
    assert [d["characteristic_stress_pa"] for d in table] == [result.values[cal.CS_KEY]] * 3
    assert [round(d["spread_diameter_mm_residual"], 3) for d in table] == pytest.approx(
        [5.0, 0.0, -5.0], abs=0.1)


def test_grid_only_and_a_minimum_on_the_bound():
    """--refine 0: the grid's best point; a truth beyond the box ends on the bound, flagged."""
    params = cal.parse_parameters([A1], [f"{A1}=5:20"])
    rows = measured_rows(27.0, 10.0, targets=("spread_diameter_mm",))
    result = cal.fit(params, rows, stand_in(), refine=0, grid=4)
    assert len(result.evaluations) == 4 and result.message.startswith("grid only")
    assert result.values[A1] == 20.0 and result.at_bound[A1]


def test_a_run_without_a_value_counts_as_a_penalty():
    rows = [cal.Row(0, "a", measured={"spread_diameter_mm": 600.0, "flow_time_s": 8.0})]
    r = cal.residual_vector(rows, [{"spread_diameter_mm": 654.0, "flow_time_s": None}],
                            cal.DEFAULT_SIGMA)
    assert r == [pytest.approx(2.0), cal.PENALTY]


def test_tied_keys_share_one_value_and_every_batch_goes_to_the_model():
    seen = []

    def model(points, rows):
        seen.append(len(points))
        return stand_in()(points, rows)

    params = cal.parse_parameters([f"{A1},{A0}"], [f"{A1}=5:60"])
    assert params[0].keys == (A1, A0)
    result = cal.fit(params, measured_rows(27.0, 10.0, ("spread_diameter_mm",)), model,
                     grid=3, refine=4)
    assert seen[0] == 3                                    # the whole grid in one batch
    assert all(n <= 2 for n in seen[1:])                   # a Jacobian: k + 1 points at once
    assert sum(seen) == len(result.evaluations) <= 3 + 4


# ----------------------------------------------------------------------------- the input


def test_read_measurements(tmp_path):
    (tmp_path / "n1.toml").write_text(SMALL.read_text())
    f = tmp_path / "m.csv"
    f.write_text("label,characteristic_stress_pa,case,simulation.seed,spread_diameter_mm,"
                 "flow_time_s\nN4,11,,,700,\n,,n1.toml,3,600,9.5\n")
    rows = cal.read_measurements(f)
    assert rows[0].label == "N4" and rows[0].overrides == (f"{cal.CS_KEY}=11",)
    assert rows[0].measured == {"spread_diameter_mm": 700.0} and rows[0].cs == 11
    assert rows[1].case == tmp_path / "n1.toml" and rows[1].label == "n1"
    assert rows[1].inputs == {"simulation.seed": 3}
    assert rows[1].measured == {"spread_diameter_mm": 600.0, "flow_time_s": 9.5}


@pytest.mark.parametrize("text,expected", [
    ("cs,spread_diameter_mm\n1,2\n", "column 'cs' is not a case key"),
    ("characteristic_stress_pa\n11\n", "no measured column"),
    ("characteristic_stress_pa,spread_diameter_mm\n11,\n", "row 1: no measured value"),
    ("characteristic_stress_pa,spread_diameter_mm\n11,wide\n", "'wide' is not a number"),
    ("spread_diameter_mm\n", "no rows"),
])
def test_read_measurements_refuses(tmp_path, text, expected):
    f = tmp_path / "m.csv"
    f.write_text(text)
    with pytest.raises(CaseError) as err:
        cal.read_measurements(f)
    assert expected in str(err.value)


@pytest.mark.parametrize("fits,bounds,expected", [
    ([], [], "nothing to fit"),
    ([A1], [], "no --bounds"),
    ([A1], [f"{A1}=5"], "expected SECTION.KEY=LO:HI"),
    ([A1], [f"{A1}=60:5"], "LO must be below HI"),
    ([A1], [f"{A1}=5:60", f"{A0}=1:2"], f"--bounds {A0}: not a fitted key"),
    ([A1, A1], [f"{A1}=5:60"], "fitted twice"),
    (["simulation.seed"], ["simulation.seed=1:9"], "the seed is not a coefficient"),
])
def test_parse_parameters_refuses(fits, bounds, expected):
    with pytest.raises(CaseError) as err:
        cal.parse_parameters(fits, bounds)
    assert expected in str(err.value)


def test_simulation_model_validates_and_goes_through_the_sweep_machinery(monkeypatch, tmp_path):
    """The model builds one variant per point × row × seed, validated, and hands the whole
    batch to sweep.run_variants with the jobs / scheduler it was given (no simulation here)."""
    rows = measured_rows(27.0, 10.0, ("spread_diameter_mm",))[:2]
    params = cal.parse_parameters([A1], [f"{A1}=5:60"])
    with pytest.raises(CaseError) as err:                  # a bound the schema refuses
        cal.SimulationModel(SMALL, cal.parse_parameters([A1], [f"{A1}=-5:60"]), rows)
    assert A1 in str(err.value)
    with pytest.raises(CaseError) as err:                  # t_v without a V-funnel case
        cal.SimulationModel(SMALL, params, measured_rows(27.0, 10.0, ("flow_time_s",)))
    assert "needs a vfunnel case" in str(err.value)
    with pytest.raises(CaseError) as err:                  # fitting what a row sets
        cal.SimulationModel(SMALL, cal.parse_parameters([cal.CS_KEY], [f"{cal.CS_KEY}=5:40"]),
                            rows)
    assert "which is fitted" in str(err.value)

    calls = []

    def fake_run_variants(variants, jobs=1, scheduler=None, on_done=None):
        calls.append((list(variants), jobs, scheduler))
        return [sw.Outcome(v, {"spread_diameter_mm": 500.0 + v.case.paste.bond_alpha_1
                               + v.case.simulation.seed}, None, 0.0) for v in variants]

    monkeypatch.setattr(sw, "run_variants", fake_run_variants)
    model = cal.SimulationModel(SMALL, params, rows, sets=[f"output.directory={tmp_path}"],
                                seeds=2, scheduler="tcp://nowhere:8786")
    out = model([{A1: 10.0}, {A1: 20.0}], rows)
    variants, jobs, scheduler = calls[0]
    assert scheduler == "tcp://nowhere:8786" and len(variants) == 2 * 2 * 2
    assert len({v.name for v in variants}) == 8
    assert {v.case.simulation.seed for v in variants} == {1, 2}
    assert {v.case.paste.characteristic_stress_pa for v in variants} == {11.0, 22.0}
    assert all(v.case.output.directory == str(tmp_path / "slump_small_calibrate_runs")
               for v in variants)
    assert out[1][0]["spread_diameter_mm"] == pytest.approx(500 + 20 + 1.5)   # seed mean
    assert out[1][0]["spread_diameter_mm_std"] == pytest.approx(math.sqrt(0.5))


def test_a_row_keeps_its_own_seed(monkeypatch):
    seen = []

    def fake_run_variants(variants, jobs=1, scheduler=None, on_done=None):
        seen.extend(v.case.simulation.seed for v in variants)
        return [sw.Outcome(v, {"spread_diameter_mm": 500.0}, None, 0.0) for v in variants]

    monkeypatch.setattr(sw, "run_variants", fake_run_variants)
    rows = [cal.Row(0, "a", ("simulation.seed=7",), {"simulation.seed": 7},
                    measured={"spread_diameter_mm": 500.0}),
            cal.Row(1, "b", measured={"spread_diameter_mm": 500.0})]
    model = cal.SimulationModel(SMALL, cal.parse_parameters([A1], [f"{A1}=5:60"]), rows, seeds=2)
    model([{A1: 10.0}], rows)
    assert seen == [7, 8, 1, 2]


# ----------------------------------------------------------------------------- end to end

#: short runs, with the paste's coefficients pinned to the earlier defaults (α 50, η 5 Pa·s):
#: the calibration's machinery is under test, not the calibrated values, and η = 30 would
#: halve the step of every run the search makes
FAST = ["test.fill_settle_time_s=0.2", "test.lift_time_s=0.3", "test.max_time_s=0.4",
        "paste.bond_alpha_1=50", "paste.yield_alpha=50", "paste.plastic_viscosity_pa_s=5",
        "output.frame_interval_s=0"]


def test_calibrate_command_recovers_cs_on_the_small_slump(tmp_path):
    """The model's own D at Cs = 22 Pa (one run) is the 'measurement'; a 3-point grid over
    Cs ∈ [10, 34] (which holds 22) and a refinement of at most 2 points give Cs = 22 with a
    residual of 0 — the path CSV → cases → runs → residuals → report, on real runs."""
    sets = FAST + [f"output.directory={tmp_path}"]
    res = runner.invoke(app, ["run", str(SMALL), "--json", "--quiet"]
                        + [a for s in sets + ["output.name=truth"] for a in ("--set", s)])
    assert res.exit_code == 0, res.output
    d_true = json.loads(res.stdout)["spread_diameter_mm"]
    data = tmp_path / "measured.csv"
    data.write_text(f"label,spread_diameter_mm\nN3,{d_true!r}\n")
    args = ["calibrate", str(SMALL), str(data), "--fit", cal.CS_KEY,
            "--bounds", f"{cal.CS_KEY}=10:34", "--grid", "3", "--refine", "2"]
    res = runner.invoke(app, args + [a for s in sets for a in ("--set", s)])
    assert res.exit_code == 0, res.output
    assert "residuals per row" in res.stdout
    report = json.loads((tmp_path / "slump_small_calibrate.json").read_text())
    assert report["fit"][cal.CS_KEY]["value"] == 22.0
    assert report["rows"][0]["spread_diameter_mm_residual"] == 0.0
    assert 3 <= len(report["evaluations"]) <= 5
    with open(tmp_path / "slump_small_calibrate.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["label"] == "N3" and float(rows[0]["characteristic_stress_pa"]) == 22.0
    assert (tmp_path / "slump_small_calibrate.png").stat().st_size > 0
    assert len(list((tmp_path / "slump_small_calibrate_runs").glob("*.h5"))) == \
        len(report["evaluations"])


def test_calibrate_help_and_bad_input():
    res = runner.invoke(app, ["calibrate", "--help"])
    assert res.exit_code == 0 and "--bounds" in res.stdout
    res = runner.invoke(app, ["calibrate", str(SMALL), "nowhere.csv", "--fit", A1,
                              "--bounds", f"{A1}=5:60"])
    assert res.exit_code == 2 and "no such file" in res.output


def test_calibrate_on_a_dask_cluster_gives_the_local_answer(tmp_path):
    """--scheduler: the same runs on a LocalCluster's worker, the same report as --jobs 1."""
    distributed = pytest.importorskip("distributed")
    data = tmp_path / "measured.csv"
    data.write_text("characteristic_stress_pa,spread_diameter_mm\n22,240\n")
    args = ["calibrate", str(SMALL), str(data), "--fit", f"{A0},{A1}", "--bounds", f"{A1}=20:40",
            "--grid", "2", "--refine", "0", "--json", "--quiet"]
    reports = []
    with distributed.LocalCluster(n_workers=1, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        for where, extra in (("dask", ["--scheduler", cluster.scheduler_address]),
                             ("local", ["--jobs", "1"])):
            sets = FAST + [f"output.directory={tmp_path / where}"]
            res = runner.invoke(app, args + extra + [a for s in sets for a in ("--set", s)])
            assert res.exit_code == 0, res.output
            reports.append(json.loads(res.stdout))
    dask, local = reports
    assert [e["sims"] for e in dask["evaluations"]] == [e["sims"] for e in local["evaluations"]]
    assert dask["fit"] == local["fit"] and len(dask["evaluations"]) == 2
    assert dask["fit"][A0]["keys"] == [A0, A1]
