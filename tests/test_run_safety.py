"""Runs that stop early, are watched, or would overwrite: atomic run files, exit codes,
SIGINT, SIGKILL and a second reader on a real `sccdem run` subprocess."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scc_dem.cli import app
from scc_dem.errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_UNSTABLE
from scc_dem.output import read_run
from scc_dem.output.checkpoint import checkpoint_path
from scc_dem.output.hdf5 import NOT_CLOSED, partial_path

ROOT = Path(__file__).resolve().parents[1]
CASE = "cases/bench_settle.toml"
TINY = ["--set", "test.lattice_nx=3", "--set", "test.lattice_ny=3", "--set", "test.lattice_nz=3",
        "--set", "test.steps=300", "--set", "output.frame_interval_s=0.001"]
runner = CliRunner()


def _run(tmp_path, *extra):
    return runner.invoke(app, ["run", CASE, *TINY, "--set", f"output.directory={tmp_path}", *extra])


def test_an_existing_run_file_is_not_overwritten_without_overwrite(tmp_path):
    assert _run(tmp_path, "--json").exit_code == 0
    h5 = tmp_path / "bench_settle.h5"
    before = h5.stat().st_mtime_ns, sorted(p.name for p in tmp_path.iterdir())
    res = _run(tmp_path)
    assert res.exit_code == EXIT_BAD_INPUT
    assert "exists" in res.stderr and "--overwrite" in res.stderr and "Traceback" not in res.output
    assert (h5.stat().st_mtime_ns, sorted(p.name for p in tmp_path.iterdir())) == before
    res = _run(tmp_path, "--overwrite", "--json")
    assert res.exit_code == 0, res.output
    assert h5.stat().st_mtime_ns != before[0]


def test_an_unstable_run_exits_3_and_keeps_its_partial_file(tmp_path):
    res = _run(tmp_path, "--set", "simulation.time_step_s=2e-4",
               "--set", "simulation.force_time_step=true", "--set", "test.steps=2000")
    assert res.exit_code == EXIT_UNSTABLE
    assert not (tmp_path / "bench_settle.h5").exists()      # never a finished-looking file
    run = read_run(partial_path(tmp_path / "bench_settle.h5"))
    assert run["complete"] is False and run["stopped"].startswith("unstable")
    assert len(run["frame_times"]) >= 1


def test_help_documents_the_exit_codes():
    out = runner.invoke(app, ["--help"], env={"COLUMNS": "200"}).stdout
    for code in ("0 success", "2 bad input", "3 a run stopped by a", "130 interrupted"):
        assert code in " ".join(out.split()), code


# ----------------------------------------------------------------------------- subprocesses

def _start_long_run(tmp_path) -> subprocess.Popen:
    """`sccdem run` of the settle case, long enough to be killed while it writes."""
    cmd = [sys.executable, "-m", "scc_dem", "run", CASE, "--quiet",
           "--set", "test.lattice_nx=3", "--set", "test.lattice_ny=3", "--set", "test.lattice_nz=3",
           "--set", "test.steps=100000000", "--set", "output.frame_interval_s=0.002",
           "--set", f"output.directory={tmp_path}"]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _frames_when_at_least(path: Path, n: int, proc: subprocess.Popen, timeout=180.0) -> int:
    """Poll the run file being written (a second reader, as a user watching it) until it
    holds ``n`` frames; returns how many it held."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        if path.exists():
            try:
                got = len(read_run(path)["frame_times"])
            except Exception:           # the writer may be between creating and filling
                got = 0
            if got >= n:
                return got
        time.sleep(0.2)
    proc.kill()
    pytest.fail(f"{path}: fewer than {n} frames after {timeout} s")


def test_sigkill_leaves_every_flushed_frame_and_a_reader_can_watch(tmp_path):
    proc = _start_long_run(tmp_path)
    part = partial_path(tmp_path / "bench_settle.h5")
    try:
        first = _frames_when_at_least(part, 2, proc)
        seen = _frames_when_at_least(part, first + 3, proc)   # watched while it grows
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    run = read_run(part)                 # opens although the writer never closed it
    assert run["complete"] is False and run["stopped"] == NOT_CLOSED
    assert len(run["frame_times"]) >= seen
    assert run["frame"](seen - 1)["position"].shape == (27, 3)
    assert len(run["observables"]["kinetic_energy"]["value"]) >= 1


def test_sigint_stops_cleanly_with_exit_130_and_says_what_to_do(tmp_path):
    proc = _start_long_run(tmp_path)
    part = partial_path(tmp_path / "bench_settle.h5")
    try:
        seen = _frames_when_at_least(part, 2, proc)
        os.kill(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err
    assert "interrupted" in err and str(part) in err and "sccdem run" in err
    # a checkpoint was written on the way out, and the message gives the command to go on
    assert checkpoint_path(tmp_path / "bench_settle.h5").exists() and "--resume" in err
    run = read_run(part)
    assert run["complete"] is False and run["stopped"].startswith("interrupted: SIGINT at step")
    assert len(run["frame_times"]) >= seen
    assert not (tmp_path / "bench_settle.h5").exists()
