"""`sccdem run --resume`: slump, V-funnel and rheometer runs, killed (SIGKILL, a real kill
of the process) or interrupted (SIGINT) after a checkpoint and resumed, reach the result of
the uninterrupted run bit for bit — the result object (all but wall time and paths), the
observables, every frame: in the recorded run, in the scene's prelude (the brim-full fill
settling, the rheometer's consolidation; before the run file exists), and twice in a row."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from scc_dem.cli import app
from scc_dem.output import read_run
from scc_dem.output.checkpoint import checkpoint_path
from scc_dem.output.hdf5 import partial_path

ROOT = Path(__file__).resolve().parents[1]
CASE = "cases/slump_small.toml"
#: the small cone as these tests were timed on (the paper's law with the bond raised to 30, at
#: most 1.5 s after the lift): the kill times below fall in the phases they name; the default
#: law with the paste's pressure is the third case of the first test
SETS = ["--set", "output.checkpoint_interval_s=0.1", "--set", "output.frame_interval_s=0.05",
        "--set", "simulation.contact_law=two_phase", "--set", "paste.bond_alpha_0=30",
        "--set", "paste.bond_alpha_1=30", "--set", "test.max_time_s=1.5"]
#: results that differ between any two runs (time, where the files went)
VARYING = {"wall_time_s", "fill_wall_time_s", "particle_steps_per_s", "output", "json_file"}
runner = CliRunner()


def _cli(out: Path, *extra, case=CASE, sets=SETS):
    res = runner.invoke(app, ["run", case, *sets, "--set", f"output.directory={out}", "--json",
                              *extra])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


KILLER = textwrap.dedent("""
    # the run, SIGKILLed at the first frame written after its KILL_AFTER-th checkpoint
    import os, signal, sys
    import scc_dem.scenes.checkpointing as ckm
    from scc_dem.output.hdf5 import RunWriter
    from scc_dem.cli import app
    written = ckm.write_checkpoint
    count = [0]
    def counting(*a, **k):
        count[0] += 1
        return written(*a, **k)
    ckm.write_checkpoint = counting
    frame = RunWriter.write_frame
    def killing(self, *a, **k):
        out = frame(self, *a, **k)
        if count[0] >= int(os.environ["KILL_AFTER"]):
            os.kill(os.getpid(), signal.SIGKILL)
        return out
    RunWriter.write_frame = killing
    sys.argv = ["sccdem", "run", *sys.argv[1:]]
    app()
""")


VFUNNEL = "cases/vfunnel_small.toml"
VF_SETS = ["--set", "output.checkpoint_interval_s=0.1", "--set", "test.max_time_s=1.2"]


@pytest.mark.parametrize("case,sets,kill_after,ended_by", [
    # t = 1.2 s (the lift from 0.6 s): the cone is rising, the flow-ceased watch is on
    (CASE, SETS, 6, "flow_ceased"),
    # ~0.3 s after the gate opened (when the fill came to rest, at ~0.7 s): the funnel is
    # discharging (it empties ~0.55 s after the gate opens: a fifth checkpoint came as it
    # ended, so the kill missed the discharge)
    (VFUNNEL, VF_SETS, 3, "empty"),
    # the paste's pressure on: its field (an operation) is in the checkpoint
    (CASE, SETS + ["--set", "paste.pressure_share=0.91", "--set",
                   "simulation.contact_law=two_phase_bingham", "--set", "test.max_time_s=0.6"],
     6, "max_time"),
])
def test_killed_and_resumed_run_is_bit_identical(tmp_path, case, sets, kill_after, ended_by):
    whole = _cli(tmp_path / "whole", case=case, sets=sets)
    assert whole["ended_by"] == ended_by
    out = tmp_path / "killed"
    proc = subprocess.run([sys.executable, "-c", KILLER, case, "--quiet", *sets,
                           "--set", f"output.directory={out}"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, env=dict(os.environ, KILL_AFTER=str(kill_after)))
    assert proc.returncode == -9, proc.stderr
    name = Path(case).stem
    h5 = out / f"{name}.h5"
    assert not h5.exists() and checkpoint_path(h5).exists()
    killed = read_run(partial_path(h5))
    assert not killed["complete"] and len(killed["frame_times"]) >= 2

    res = runner.invoke(app, ["run", case, *sets, "--set", f"output.directory={out}",
                              "--resume"])
    assert res.exit_code == 0, res.output
    # the checkpoint holds the struck-off sample: the settling is not run again
    assert "resuming after the strike-off (from the checkpoint)" in " ".join(res.stderr.split())
    resumed = json.loads((out / f"{name}.json").read_text())
    assert not checkpoint_path(h5).exists() and not partial_path(h5).exists()
    _same_run(tmp_path / "whole", whole, resumed, h5)


def test_resume_without_a_checkpoint_or_of_a_complete_run_is_refused(tmp_path):
    res = runner.invoke(app, ["run", CASE, "--set", f"output.directory={tmp_path}", "--resume"])
    assert res.exit_code == 2 and "no checkpoint to resume from" in res.stderr
    _cli(tmp_path)
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={tmp_path}",
                              "--resume"])
    assert res.exit_code == 2 and "complete, nothing to resume" in res.stderr
    res = runner.invoke(app, ["run", CASE, "--resume", "--overwrite"])
    assert res.exit_code == 2 and "exclude each other" in res.stderr


def test_a_checkpoint_of_another_case_is_refused_one_that_differs_in_its_plots_is_not(tmp_path):
    out = tmp_path / "k"
    proc = subprocess.run([sys.executable, "-c", KILLER, CASE, "--quiet", *SETS,
                           "--set", f"output.directory={out}"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, env=dict(os.environ, KILL_AFTER="3"))
    assert proc.returncode == -9, proc.stderr
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={out}",
                              "--set", "paste.characteristic_stress_pa=11", "--resume"])
    assert res.exit_code == 2 and "another case" in res.stderr
    # the plots drawn after the run are not part of it: a resume may ask for them
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={out}",
                              "--set", "output.plots=true", "--quiet", "--resume"])
    assert res.exit_code == 0, res.output
    assert list(out.glob("*.png"))


# ----------------------------------------------------------------------------- the prelude

STOPPER = textwrap.dedent("""
    # the run, stopped in its phase STOP_PHASE ("prelude": before the run file exists, e.g.
    # the brim-full fill settling in the cone; "run": the recorded run): SIGKILL right after
    # that phase's STOP_AFTER-th checkpoint, or SIGINT to itself at the end of its
    # STOP_AFTER-th chunk of steps (STOP_HOW = kill or sigint)
    import os, signal, sys
    import scc_dem.scenes.checkpointing as ckm
    import scc_dem.scenes.prelude as pm
    from scc_dem.cli import app
    phase, after, how = os.environ["STOP_PHASE"], int(os.environ["STOP_AFTER"]), \
        os.environ["STOP_HOW"]
    count = [0]
    if how == "kill":
        module = pm if phase == "prelude" else ckm
        written = module.write_checkpoint
        def killing(*a, **k):
            out = written(*a, **k)
            count[0] += 1
            if count[0] >= after:
                os.kill(os.getpid(), signal.SIGKILL)
            return out
        module.write_checkpoint = killing
    else:
        wrap = ckm.Intervals.wrap
        def wrapping(self, progress):
            if isinstance(self, pm.PreludeCheckpointer) != (phase == "prelude"):
                return wrap(self, progress)
            def interrupting(sim):
                count[0] += 1
                if count[0] == after:
                    os.kill(os.getpid(), signal.SIGINT)
                return progress(sim)
            return wrap(self, interrupting)
        ckm.Intervals.wrap = wrapping
    sys.argv = ["sccdem", "run", *sys.argv[1:]]
    app()
""")


def _stop(case, sets, out: Path, phase: str, after: int, how: str = "kill"):
    """Run ``case`` in a subprocess and stop it (``STOPPER``); the finished process."""
    return subprocess.run([sys.executable, "-c", STOPPER, case, "--quiet", *sets,
                           "--set", f"output.directory={out}"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300,
                          env=dict(os.environ, STOP_PHASE=phase, STOP_AFTER=str(after),
                                   STOP_HOW=how))


@pytest.fixture(scope="module")
def whole_slump(tmp_path_factory):
    """The uninterrupted slump run (its settling lasts to t = 0.40 s, the second
    strike-off pass to 0.60 s)."""
    out = tmp_path_factory.mktemp("whole")
    return out, _cli(out)


def _killed_checkpoint(case, sets, out: Path, phase: str, after: int, name: str):
    """Kill a run of ``case`` after its ``after``-th checkpoint in ``phase`` (SIGKILL); the
    run file's path and the checkpoint, checked to be of that phase (a run file only once
    the prelude is over)."""
    from scc_dem.output.checkpoint import read_checkpoint
    proc = _stop(case, sets, out, phase, after)
    assert proc.returncode == -9, proc.stderr
    h5 = out / name
    ck = read_checkpoint(checkpoint_path(h5))
    assert ck["scene"]["phase"] == phase and partial_path(h5).exists() == (phase == "run")
    return h5, ck


def _same_run(whole_dir: Path, whole: dict, resumed: dict, h5: Path) -> None:
    """The resumed run is the uninterrupted one, bit for bit: result object, frames,
    observables."""
    assert {k: v for k, v in resumed.items() if k not in VARYING} == \
        {k: v for k, v in whole.items() if k not in VARYING}
    a, b = read_run(whole_dir / h5.name), read_run(h5)
    assert b["complete"]
    np.testing.assert_array_equal(a["frame_steps"], b["frame_steps"])
    for i in range(len(a["frame_steps"])):
        for field, value in a["frame"](i).items():
            np.testing.assert_array_equal(value, b["frame"](i)[field], err_msg=f"{field} {i}")
    for name, series in a["observables"].items():
        for k in ("step", "time", "value"):
            np.testing.assert_array_equal(series[k], b["observables"][name][k], err_msg=name)


@pytest.mark.parametrize("how,after,strike_pass,watching", [
    ("kill", 1, 1, False),     # t = 0.13 s: settling with the cone shut, before the rest watch
    ("kill", 3, 1, True),      # t = 0.39 s: the rest watch on (the fill at rest from 0.35 s)
    ("sigint", 4, 1, False),   # Ctrl-C at t = 0.17 s (chunks of 0.042 s): a checkpoint on
    #                            the way out
    # the second pass (from 0.40 s): the struck-off, rescaled sample re-settling in the
    # closed cone, a simulation of its own (rebuilt from the checkpoint's elements)
    ("kill", 4, 2, False),     # t = 0.50 s
    ("kill", 5, 2, True),      # t = 0.60 s: its last chunk, the rest watch on
])
def test_a_run_stopped_while_its_fill_settles_resumes_bit_identically(tmp_path, whole_slump,
                                                                       how, after, strike_pass,
                                                                       watching):
    whole_dir, whole = whole_slump
    assert whole["filled_to_brim"] and whole["lift_started_at_s"] > 0.55
    assert whole["strike_off_passes"] == 2
    out = tmp_path / "stopped"
    proc = _stop(CASE, SETS, out, "prelude", after, how)
    h5 = out / "slump_small.h5"
    if how == "kill":
        assert proc.returncode == -9, proc.stderr
    else:
        assert proc.returncode == 130, proc.stderr
        assert "Traceback" not in proc.stderr and "no run file yet" in proc.stderr
        assert "--resume" in proc.stderr
    # stopped in the prelude: a checkpoint of it and no run file at all
    assert checkpoint_path(h5).exists() and not partial_path(h5).exists() and not h5.exists()
    from scc_dem.output.checkpoint import read_checkpoint
    ck = read_checkpoint(checkpoint_path(h5))
    assert ck["scene"]["phase"] == "prelude" and 0.1 < ck["time"] < 0.61
    state = ck["scene"]["prelude"]["state"]
    assert state["pass"] == strike_pass and state["watching"] == watching
    assert len(state["done"]) == strike_pass - 1       # what the passes before found

    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={out}",
                              "--resume"])
    assert res.exit_code == 0, res.output
    # it went on from the checkpoint (a run started over would reach the same result)
    assert f"resuming the settling at t = {ck['time']:.3f} s" in " ".join(res.stderr.split())
    resumed = json.loads((out / "slump_small.json").read_text())
    _same_run(whole_dir, whole, resumed, h5)
    assert not checkpoint_path(h5).exists()



def test_a_resumed_run_killed_again_resumes_again(tmp_path, whole_slump):
    """Killed at t = 0.9 s, resumed and killed again at 1.2 s, resumed: the second resume
    takes its frames from the newer partial file (which holds them all), not from the
    file the first resume copied."""
    whole_dir, whole = whole_slump
    out = tmp_path / "twice"
    assert _stop(CASE, SETS, out, "run", 3).returncode == -9
    from scc_dem.output.checkpoint import read_checkpoint
    t1 = read_checkpoint(checkpoint_path(out / "slump_small.h5"))["time"]
    assert 0.85 < t1 < 0.95                      # the third checkpoint of the run, ~0.9 s
    proc = subprocess.run([sys.executable, "-c", STOPPER, CASE, *SETS, "--resume",
                           "--set", f"output.directory={out}"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300,
                          env=dict(os.environ, STOP_PHASE="run", STOP_AFTER="3", STOP_HOW="kill"))
    assert proc.returncode == -9, proc.stderr
    # (the console wraps long lines, the checkpoint's path among them: compare words)
    said = " ".join(proc.stderr.split())
    assert "resuming from" in said and f"(t = {t1:.4g} s)" in said
    h5 = out / "slump_small.h5"
    t = read_checkpoint(checkpoint_path(h5))["time"]
    assert t > 1.15
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={out}",
                              "--resume"])
    assert res.exit_code == 0, res.output
    assert f"(t = {t:.4g} s)" in " ".join(res.stderr.split())
    _same_run(whole_dir, whole, json.loads((out / "slump_small.json").read_text()), h5)
    assert not h5.with_name("slump_small.resumed-from.h5").exists()


def test_a_checkpoint_without_the_struck_off_sample_settles_again(tmp_path, whole_slump):
    """A checkpoint of the recorded run written before the run's checkpoints held the
    prelude's outcome: the resume settles the fill again — writing no checkpoint over the
    one it resumes (SETS asks for one every 0.1 s) — and reaches the same result."""
    import h5py
    whole_dir, whole = whole_slump
    out = tmp_path / "old"
    assert _stop(CASE, SETS, out, "run", 3).returncode == -9
    from scc_dem.output.checkpoint import read_checkpoint
    t1 = read_checkpoint(checkpoint_path(out / "slump_small.h5"))["time"]
    assert 0.85 < t1 < 0.95                      # the third checkpoint of the run, ~0.9 s
    h5 = out / "slump_small.h5"
    with h5py.File(checkpoint_path(h5), "r+") as f:      # as an earlier version wrote it
        del f["engine/prelude"]
        scene = json.loads(f["scene"].attrs["json"])
        del scene["prelude"]
        f["scene"].attrs["json"] = json.dumps(scene)
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={out}",
                              "--resume"])
    assert res.exit_code == 0, res.output
    text = " ".join(res.stderr.split())
    assert "resuming after the strike-off" not in text and "struck off" in text
    _same_run(whole_dir, whole, json.loads((out / "slump_small.json").read_text()), h5)

# ----------------------------------------------------------------------------- the rheometer

RHEOMETER = "cases/rheometer_N3.toml"
#: a tiny shear box (66 elements in 2D): two stresses × two rates, 0.70 s after the prelude;
#: its coefficients pinned (not the calibrated defaults), so the stage timings the cases
#: below stop in stay where they are when the calibration moves
RHEO_SETS = [a for kv in ("test.box_width_diameters=10", "test.sample_height_diameters=8",
                          "test.normal_stresses_pa=[250.0,500.0]",
                          "test.shear_rates_per_s=[2.0,4.0]", "test.shear_travel_diameters=1",
                          "test.consolidation_time_s=0.4", "paste.bond_alpha_0=1000",
                          "paste.bond_alpha_1=10", "paste.yield_alpha=50",
                          "paste.plastic_viscosity_pa_s=5", "output.frame_interval_s=0.02",
                          "output.checkpoint_interval_s=0.03")
             for a in ("--set", kv)]


@pytest.fixture(scope="module")
def whole_rheometer(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole_rheometer")
    return out, _cli(out, case=RHEOMETER, sets=RHEO_SETS)


@pytest.mark.parametrize("phase,after,k,step,measuring", [
    # t = 0.20 s: the prelude's consolidation (servo on, gravity off), no run file yet
    ("prelude", 6, None, "consolidate", None),
    # t = 0.06 s: the first shear stage, before its measuring window (its event pending)
    ("run", 2, 0, "shear", False),
    # t = 0.09 s: in its measuring window (the walls' impulse at its start kept)
    ("run", 3, 0, "shear", True),
    # t = 0.21 s: consolidating at the second normal stress
    ("run", 7, 1, "consolidate", None),
])
def test_a_killed_rheometer_run_resumes_bit_identically(tmp_path, whole_rheometer,
                                                        monkeypatch, phase, after, k, step,
                                                        measuring):
    from scc_dem.scenes import checkpointing, prelude
    whole_dir, whole = whole_rheometer
    assert whole["ended_by"] == "protocol_done" and len(whole["flow_curve"]) == 4
    out = tmp_path / "killed"
    h5, ck = _killed_checkpoint(RHEOMETER, RHEO_SETS, out, phase, after, "rheometer_N3.h5")
    if phase == "prelude":
        assert ck["scene"]["prelude"]["state"]["step"] == step
        assert "piston_servo" in ck["scene"]["operations"]
    else:
        proto = ck["scene"]["operations"]["shear_protocol"]
        assert (proto["at"]["k"], proto["at"]["step"]) == (k, step)
        if measuring is not None:
            assert (proto["shear"]["impulse_at_measure"] is not None) == measuring
        assert ck["scene"]["prelude"]["name"] == "consolidation"   # no second prelude

    resumed_at = []          # where the resumed simulation starts: the checkpoint's time
    start, resume = prelude.Prelude.start, checkpointing.Checkpointer.resume

    def spy_start(self, sim, state, progress=None):
        out = start(self, sim, state, progress)
        if self.saved_state() is not None:
            resumed_at.append(sim.time)
        return out

    def spy_resume(self, *args):
        resume(self, *args)
        resumed_at.append(self.sim.time)
    monkeypatch.setattr(prelude.Prelude, "start", spy_start)
    monkeypatch.setattr(checkpointing.Checkpointer, "resume", spy_resume)
    res = runner.invoke(app, ["run", RHEOMETER, *RHEO_SETS, "--set", f"output.directory={out}",
                              "--resume", "--quiet"])
    assert res.exit_code == 0, res.output
    assert resumed_at == [ck["time"]]
    _same_run(whole_dir, whole, json.loads((out / "rheometer_N3.json").read_text()), h5)
    assert not checkpoint_path(h5).exists()


#: the gravity-loaded box (scenes/rheometer/gravity.py): the same tiny box and stages, the
#: prelude its settling under gravity with the paste's pressure on (0.4 s after the fall)
GRAVITY_SETS = RHEO_SETS + ["--set", "test.loading=gravity",
                            "--set", "test.shear_plane_depth_diameters=3",
                            "--set", "test.preshear_travel_diameters=1"]


@pytest.fixture(scope="module")
def whole_gravity_box(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole_gravity_box")
    return out, _cli(out, case=RHEOMETER, sets=GRAVITY_SETS)


@pytest.mark.parametrize("phase,after,j,measuring", [
    ("prelude", 6, None, None),    # t = 0.18 s: settling under gravity, no run file yet
    ("run", 2, -1, False),         # t = 0.06 s: the pre-shear (0.050–0.086 s), j = −1
    ("run", 5, 0, True),           # t = 0.15 s: the first stage (0.086–0.159 s) measuring
])
def test_a_killed_gravity_loaded_box_resumes_bit_identically(tmp_path, whole_gravity_box,
                                                             phase, after, j, measuring):
    whole_dir, whole = whole_gravity_box
    assert whole["loading"] == "gravity" and len(whole["flow_curve"]) == 3
    assert whole["flow_curve"][0]["preshear"] and len(whole["bingham"]) == 1
    out = tmp_path / "killed"
    h5, ck = _killed_checkpoint(RHEOMETER, GRAVITY_SETS, out, phase, after, "rheometer_N3.h5")
    if phase == "prelude":
        assert ck["scene"]["prelude"]["state"]["step"] == "settle"
        assert "paste_pressure" in ck["scene"]["operations"]
    else:
        proto = ck["scene"]["operations"]["shear_protocol"]
        assert proto["at"]["step"] == "shear" and proto["at"]["j"] == j
        assert (proto["shear"]["impulse_at_measure"] is not None) == measuring
        assert ck["scene"]["prelude"]["name"] == "gravity_settling"
    res = runner.invoke(app, ["run", RHEOMETER, *GRAVITY_SETS, "--set",
                              f"output.directory={out}", "--resume", "--quiet"])
    assert res.exit_code == 0, res.output
    _same_run(whole_dir, whole, json.loads((out / "rheometer_N3.json").read_text()), h5)
    assert not checkpoint_path(h5).exists()
