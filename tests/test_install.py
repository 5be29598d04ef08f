"""Installs that just work: the Numba cache lives in a user folder, the light commands do
not import Numba, and a cold cache is announced."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from scc_dem import _numba_cache

LIGHT = {
    "--version": ["--version"],
    "check": ["check", "cases/slump_small.toml", "--json"],
    "mix": ["mix", "cases/paper_mix_A.toml", "--json"],
}


@pytest.mark.parametrize("command", sorted(LIGHT))
def test_light_commands_do_not_import_numba(command):
    """`sccdem --version`, `check` and `mix` answer without loading Numba (seconds saved on
    every call; a broken Numba install does not break them)."""
    script = ("import sys\nfrom scc_dem.cli import app\n"
              f"sys.argv = ['sccdem', *{LIGHT[command]!r}]\n"
              "try:\n    app()\nexcept SystemExit as e:\n    code = e.code or 0\n"
              "assert 'numba' not in sys.modules, 'numba was imported'\n"
              "sys.exit(code)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stderr


def _cache_dir_in(env: dict) -> str:
    code = ("import os, scc_dem, numba\n"
            "print(os.environ['NUMBA_CACHE_DIR'])\nprint(numba.config.CACHE_DIR)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, check=True).stdout.split()
    assert out[0] == out[1]          # what Numba uses is what sccdem set
    return out[0]


def test_cache_goes_to_a_user_folder_not_the_package(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    key = _numba_cache.kernel_source_hash()
    pkg = Path(_numba_cache.__file__).resolve().parent
    home = dict(env, HOME=str(tmp_path / "home"))
    d = _cache_dir_in(home)
    assert d == str(tmp_path / "home" / ".cache" / "sccdem" / key)
    assert not d.startswith(str(pkg))
    assert _cache_dir_in(dict(env, XDG_CACHE_HOME=str(tmp_path / "xdg"))) == \
        str(tmp_path / "xdg" / "sccdem" / key)
    # the user's NUMBA_CACHE_DIR wins, keyed below it; a child process inherits the keyed
    # folder and keeps it (no second key appended)
    given = _cache_dir_in(dict(env, NUMBA_CACHE_DIR=str(tmp_path / "mine")))
    assert given == str(tmp_path / "mine" / key)
    assert _cache_dir_in(dict(env, NUMBA_CACHE_DIR=given)) == given


def test_cold_cache_is_detected(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert _numba_cache.cache_is_cold()
    d = _numba_cache.cache_dir()
    (d / "engine_x").mkdir(parents=True)
    (d / "engine_x" / "integrate.advance-1.py311.nbi").write_bytes(b"")
    assert not _numba_cache.cache_is_cold()


def test_a_cold_cache_is_announced(tmp_path, monkeypatch):
    from typer.testing import CliRunner
    from scc_dem.cli import app
    monkeypatch.setattr(_numba_cache, "cache_is_cold", lambda: True)
    res = CliRunner().invoke(app, [
        "run", "cases/bench_settle.toml", "--set", "test.lattice_nx=2", "--set",
        "test.lattice_ny=2", "--set", "test.lattice_nz=2", "--set", "test.steps=10",
        "--set", f"output.directory={tmp_path}"])
    assert res.exit_code == 0, res.output
    assert "compiling the simulation kernels once" in res.stderr
