"""`sccdem run --resume`: a slump run and a V-funnel run, killed (SIGKILL, a real kill of
the process) after a checkpoint and resumed, reach the result of the uninterrupted run bit
for bit — the result object (all but wall time and paths), the observables, every frame."""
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
SETS = ["--set", "output.checkpoint_interval_s=0.1", "--set", "output.frame_interval_s=0.05"]
#: results that differ between any two runs (time, where the files went)
VARYING = {"wall_time_s", "particle_steps_per_s", "output", "json_file"}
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
    # t = 0.6 s: the cone is rising, the flow-ceased watch is on
    (CASE, SETS, 6, "flow_ceased"),
    # t = 0.5 s: the gate opened at 0.4 s, the funnel is discharging
    (VFUNNEL, VF_SETS, 5, "empty"),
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

    resumed = _cli(out, "--resume", case=case, sets=sets)
    assert {k: v for k, v in resumed.items() if k not in VARYING} == \
        {k: v for k, v in whole.items() if k not in VARYING}
    assert not checkpoint_path(h5).exists() and not partial_path(h5).exists()
    a, b = read_run(tmp_path / "whole" / f"{name}.h5"), read_run(h5)
    assert b["complete"]
    np.testing.assert_array_equal(a["frame_steps"], b["frame_steps"])
    for i in range(len(a["frame_steps"])):
        for field, value in a["frame"](i).items():
            np.testing.assert_array_equal(value, b["frame"](i)[field], err_msg=f"{field} {i}")
    for name, series in a["observables"].items():
        for k in ("step", "time", "value"):
            np.testing.assert_array_equal(series[k], b["observables"][name][k], err_msg=name)


def test_resume_without_a_checkpoint_or_of_a_complete_run_is_refused(tmp_path):
    res = runner.invoke(app, ["run", CASE, "--set", f"output.directory={tmp_path}", "--resume"])
    assert res.exit_code == 2 and "no checkpoint to resume from" in res.stderr
    _cli(tmp_path)
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={tmp_path}",
                              "--resume"])
    assert res.exit_code == 2 and "complete, nothing to resume" in res.stderr
    res = runner.invoke(app, ["run", CASE, "--resume", "--overwrite"])
    assert res.exit_code == 2 and "exclude each other" in res.stderr


def test_a_checkpoint_of_another_case_is_refused(tmp_path):
    out = tmp_path / "k"
    proc = subprocess.run([sys.executable, "-c", KILLER, CASE, "--quiet", *SETS,
                           "--set", f"output.directory={out}"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, env=dict(os.environ, KILL_AFTER="3"))
    assert proc.returncode == -9, proc.stderr
    res = runner.invoke(app, ["run", CASE, *SETS, "--set", f"output.directory={out}",
                              "--set", "paste.characteristic_stress_pa=11", "--resume"])
    assert res.exit_code == 2 and "another case" in res.stderr
