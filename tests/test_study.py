"""`sccdem study`: Richardson extrapolation on synthetic sequences with a known limit and
order, the plan (ladder × seeds, the finest setting, refused input), the summary (errors
against the finest, seed scatter) on hand-made outcomes, and one real study of the small
slump case (2D, short times) through the command, with its CSV, JSON and plot."""
import csv
import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scc_dem import study as st
from scc_dem import sweep as sw
from scc_dem.cli import app
from scc_dem.errors import CaseError

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "cases" / "slump_small.toml"
#: short runs, the paste's coefficients pinned (α 50, η 5 Pa·s: the study's machinery is under
#: test, and η = 30 would halve every run's step)
SHORT = ["test.fill_settle_time_s=0.05", "test.lift_time_s=0.1", "test.max_time_s=0.05",
         "paste.bond_alpha_1=50", "paste.yield_alpha=50", "paste.plastic_viscosity_pa_s=5",
         "output.frame_interval_s=0"]
runner = CliRunner(env={"COLUMNS": "200"})


# ----------------------------------------------------------------------------- Richardson


@pytest.mark.parametrize("order", [0.7, 1.0, 2.0, 3.5])
@pytest.mark.parametrize("levels", [(0.05, 0.1, 0.2), (0.03, 0.1, 0.17), (2.0, 4.0, 8.0)])
def test_richardson_recovers_limit_and_order(order, levels):
    """Q(h) = 3 + 0.8·h^p: the limit (h → 0) and the order come back to round-off, whatever
    the spacing of the levels and their order in the input."""
    q = [3.0 + 0.8 * h**order for h in levels]
    fit = st.richardson(list(reversed(levels)), list(reversed(q)))
    assert fit is not None
    assert fit.order == pytest.approx(order, rel=1e-8)
    assert fit.value == pytest.approx(3.0, abs=1e-9 * max(q))
    assert fit.levels[0] == min(levels)                       # nearest the target first


def test_richardson_to_a_target_level_other_than_zero():
    """coarse_grain: the real grain size is s = 1, so Q(1) = Q0 + C, from s = 2, 4, 8."""
    f = lambda s: 100.0 - 6.0 * s**1.5                      # noqa: E731
    fit = st.richardson([2.0, 4.0, 8.0], [f(2.0), f(4.0), f(8.0)], target=1.0)
    assert fit.order == pytest.approx(1.5, rel=1e-8)
    assert fit.value == pytest.approx(f(1.0), rel=1e-10)
    w1, w2 = fit.weights                                      # value = w1·Q(h1) + w2·Q(h2)
    assert w1 * f(2.0) + w2 * f(4.0) == pytest.approx(fit.value, rel=1e-10)


def test_richardson_refuses_what_is_not_in_the_asymptotic_range():
    assert st.richardson([0.1, 0.2, 0.4], [1.0, 1.1, 1.05]) is None      # changes sign
    assert st.richardson([0.1, 0.2, 0.4], [1.0, 1.0, 1.2]) is None       # zero difference
    assert st.richardson([0.1, 0.2, 0.4], [1.0, 1.0 + 1e-9, 2.0]) is None  # order > 12
    with pytest.raises(ValueError):
        st.richardson([0.1, 0.2], [1.0, 2.0])


# ----------------------------------------------------------------------------- the plan


def test_plan_is_ladder_times_seeds_with_the_finest_setting(tmp_path):
    plan = st.plan_study(SMALL, ["simulation.time_step_safety=0.2,0.05,0.1"],
                         [f"output.directory={tmp_path}"], seeds=3)
    assert plan.keys == ["simulation.time_step_safety"]
    assert plan.seeds == (1, 2, 3)                           # the case's seed and the next
    assert len(plan.sweep.variants) == 9
    assert plan.finest == {"simulation.time_step_safety": 0.05}
    assert plan.headlines == ("spread_diameter_mm", "slump_mm", "t500_s")
    names = [v.name for v in plan.sweep.variants]
    assert len(set(names)) == 9 and names[0] == "slump_small__time_step_safety=0.2__seed=1"
    assert {v.case.simulation.seed for v in plan.sweep.variants} == {1, 2, 3}
    assert plan.stem == tmp_path / "slump_small_study"
    dim = st.plan_study(SMALL, ["simulation.dimension=2,3"], SHORT)
    assert dim.finest == {"simulation.dimension": 3} and dim.seeds == (1,)
    seeded = st.plan_study(SMALL, ["simulation.coarse_grain=4,6", "simulation.seed=7,9"])
    assert seeded.seeds == (7, 9) and seeded.keys == ["simulation.coarse_grain"]
    ex = st.plan_study(SMALL, ["simulation.coarse_grain=4,6,8"], extrapolate="simulation.coarse_grain")
    assert ex.extrapolate == "simulation.coarse_grain" and ex.target == 1.0
    from5 = st.plan_study(SMALL, ["simulation.time_step_safety=0.05,0.1"],
                          ["simulation.seed=5"], seeds=2)      # --set seed: the first of N
    assert from5.seeds == (5, 6) and len(from5.sweep.variants) == 4
    fin = st.plan_study(SMALL, ["simulation.time_step_safety=0.05,0.1"],
                        finest=["simulation.time_step_safety=0.1"])
    assert fin.finest == {"simulation.time_step_safety": 0.1}


@pytest.mark.parametrize("varies,kw,expect", [
    ([], {}, "nothing to study"),
    (["simulation.time_step_safety=0.1"], {}, "at least two values"),
    (["simulation.seed=1,2"], {}, "nothing to study"),
    (["simulation.time_step_safety=0.1,0.2", "simulation.seed=1,2"], {"seeds": 3}, "exclude"),
    (["simulation.time_step_safety=0.1,0.2"], {"seeds": 0}, "--seeds"),
    (["simulation.time_step_safety=0.1,7"], {}, "simulation.time_step_safety"),   # invalid value
    (["simulation.time_step_safety=0.1,0.2"], {"extrapolate": "simulation.time_step_safety"},
     "three positive numeric levels"),
    (["simulation.time_step_safety=0.1,0.2"], {"finest": ["simulation.time_step_safety=0.3"]},
     "not one of the ladder's values"),
    (["simulation.contact_law=hooke,two_phase"], {}, "--finest"),
])
def test_bad_study_input_is_refused_before_anything_runs(varies, kw, expect):
    with pytest.raises(CaseError) as err:
        st.plan_study(SMALL, varies, **kw)
    assert expect in str(err.value)


# ----------------------------------------------------------------------------- the summary


def fake_outcomes(plan, spread):
    """Outcomes with the results ``spread(safety, seed)`` gives, no run."""
    out = []
    for v in plan.sweep.variants:
        f, seed = v.values["simulation.time_step_safety"], v.values["simulation.seed"]
        result = {"spread_diameter_mm": spread(f, seed), "slump_mm": 50.0, "t500_s": None,
                  "wall_time_s": 1.0 / f, "particle_steps_per_s": 1000.0}
        out.append(sw.Outcome(v, result, None, 1.0 / f))
    return out


def test_errors_against_the_finest_with_the_seed_scatter(tmp_path):
    plan = st.plan_study(SMALL, ["simulation.time_step_safety=0.05,0.1,0.2"],
                         [f"output.directory={tmp_path}"], seeds=3)
    noise = {1: -1.0, 2: 0.0, 3: 1.0}                      # std over seeds: 1 mm
    study = st.summarise(plan, fake_outcomes(plan, lambda f, s: 200.0 + 100.0 * f + noise[s]))
    rows = {r.values["simulation.time_step_safety"]: r for r in study.rows}
    assert rows[0.05].finest and not rows[0.2].finest
    s = rows[0.2].stats["spread_diameter_mm"]
    assert s["mean"] == pytest.approx(220.0) and s["std"] == pytest.approx(1.0)
    assert s["error"] == pytest.approx(15.0) and s["rel_error"] == pytest.approx(15.0 / 205.0)
    assert s["noise"] == pytest.approx(math.sqrt(2.0 / 3.0))   # √(σ²/3 + σ²/3)
    assert s["within_scatter"] is False
    assert rows[0.05].stats["spread_diameter_mm"]["error"] == 0.0
    assert rows[0.05].stats["spread_diameter_mm"]["within_scatter"] is True
    assert rows[0.1].wall_time_s == pytest.approx(10.0)
    assert rows[0.1].particle_steps == pytest.approx(10000.0)
    assert rows[0.1].stats["t500_s"]["mean"] is None and rows[0.1].stats["t500_s"]["error"] is None
    # a small error inside a large scatter reads as such
    big = {1: -30.0, 2: 0.0, 3: 30.0}
    study = st.summarise(plan, fake_outcomes(plan, lambda f, s: 200.0 + 10.0 * f + big[s]))
    assert all(r.stats["spread_diameter_mm"]["within_scatter"] for r in study.rows)


def test_a_runs_cost_includes_its_fill_and_an_unknown_fill_is_left_out(tmp_path):
    """wall s / run = wall_time_s + fill_wall_time_s; once some run reports the fill's time,
    a run without the key (made before it existed) is left out of its setting's mean rather
    than counted at its recorded part alone; fill None (no strike-off) adds nothing."""
    plan = st.plan_study(SMALL, ["simulation.time_step_safety=0.1,0.2"],
                         [f"output.directory={tmp_path}"], seeds=2)
    outs = fake_outcomes(plan, lambda f, s: 200.0)
    by = {(o.variant.values["simulation.time_step_safety"], o.variant.values["simulation.seed"]): o
          for o in outs}
    by[(0.1, 1)].result["fill_wall_time_s"] = 30.0      # 10 + 30
    by[(0.1, 2)].result["fill_wall_time_s"] = 10.0      # 10 + 10
    by[(0.2, 1)].result["fill_wall_time_s"] = None      # no fill: 5
    # (0.2, 2) lacks the key: left out
    rows = {r.values["simulation.time_step_safety"]: r for r in st.summarise(plan, outs).rows}
    assert rows[0.1].wall_time_s == pytest.approx(30.0)
    assert rows[0.2].wall_time_s == pytest.approx(5.0)
    assert st.run_wall_time({"wall_time_s": 4.0}, fill_known=False) == 4.0
    assert st.run_wall_time({"wall_time_s": 4.0}, fill_known=True) is None
    # no run reports the fill: the recorded part is all there is
    rows = {r.values["simulation.time_step_safety"]: r
            for r in st.summarise(plan, fake_outcomes(plan, lambda f, s: 200.0)).rows}
    assert rows[0.2].wall_time_s == pytest.approx(5.0)


def test_richardson_reference_and_the_report_files(tmp_path):
    plan = st.plan_study(SMALL, ["simulation.time_step_safety=0.05,0.1,0.2"],
                         [f"output.directory={tmp_path}"], seeds=2,
                         extrapolate="simulation.time_step_safety")
    study = st.summarise(plan, fake_outcomes(plan, lambda f, s: 200.0 + 400.0 * f**2 + 0.1 * s))
    ref = study.reference
    assert ref["kind"] == "richardson" and "order p = 2.00" in ref["note"]
    rows = {r.values["simulation.time_step_safety"]: r for r in study.rows}
    s = rows[0.05].stats["spread_diameter_mm"]
    assert s["error"] == pytest.approx(400.0 * 0.05**2, rel=1e-6)   # against 200.15, the limit
    assert s["within_scatter"] is False
    csv_path = st.write_csv(study, tmp_path / "s.csv")
    with open(csv_path, newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [float(r["simulation.time_step_safety"]) for r in table] == [0.05, 0.1, 0.2]
    assert float(table[2]["spread_diameter_mm_error"]) == pytest.approx(16.0, rel=1e-6)
    data = json.loads(st.write_json(study, tmp_path / "s.json").read_text())
    assert data["reference"]["kind"] == "richardson"
    assert data["reference"]["fits"][0]["fit"]["order"] == pytest.approx(2.0, rel=1e-6)
    assert len(data["runs"]) == 6 and len(data["rows"]) == 3
    png = st.plot_error_vs_cost(study, tmp_path / "s.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------------------- a real study


def test_study_command_on_the_small_slump(tmp_path):
    """Three time-step safety factors × 2 seeds of the small 2D slump, cut short: the command
    runs, prints the table, writes the CSV, JSON, plot and per-run CSV; the finest row's
    error is 0; errors of the others are finite."""
    args = ["study", str(SMALL), "--vary", "simulation.time_step_safety=0.1,0.2,0.4",
            "--seeds", "2", "--set", f"output.directory={tmp_path}", "--quiet"]
    for s in SHORT:
        args += ["--set", s]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "spread_diameter_mm" in res.stdout and "finest" in res.stdout
    stem = tmp_path / "slump_small_study"
    for suffix in (".csv", ".json", ".png"):
        assert stem.with_suffix(suffix).is_file(), suffix
    assert (tmp_path / "slump_small_study_runs.csv").is_file()
    data = json.loads(stem.with_suffix(".json").read_text())
    rows = {r["simulation.time_step_safety"]: r for r in data["rows"]}
    assert rows[0.1]["finest"] and rows[0.1]["spread_diameter_mm_error"] == 0.0
    assert rows[0.4]["particle_steps"] < rows[0.1]["particle_steps"]        # fewer steps
    for r in data["rows"]:
        assert r["ok"] == 2 and math.isfinite(r["spread_diameter_mm_error"])
        assert r["spread_diameter_mm_std"] is not None and r["t500_s"] is None   # 2D
    res = runner.invoke(app, ["study", "--help"])
    assert res.exit_code == 0 and "--vary" in res.stdout and "--extrapolate" in res.stdout
