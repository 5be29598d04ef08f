"""Plots of run files and sweeps: which files appear, and that they are real PNGs."""

import numpy as np
import pytest

from scc_dem import references
from scc_dem.output import RunWriter
from scc_dem.plots import plot_run, plot_sweep

PNG = b"\x89PNG\r\n\x1a\n"
R = 0.002


def pancake_grains(dimension, spread=0.4, height=0.03, r=R):
    """Grains under a Roussel–Coussot-like profile h = height·√(1 − |x|/(spread/2))."""
    half = spread / 2
    g = np.arange(-half + r, half, 2 * r)
    if dimension == 2:
        cols = g[:, None]
    else:
        x, y = np.meshgrid(g, g, indexing="ij")
        cols = np.c_[x.ravel(), y.ravel()]
        cols = cols[np.hypot(cols[:, 0], cols[:, 1]) < half - r]
    pts = []
    for c in cols:
        top = height * np.sqrt(max(1 - np.linalg.norm(c) / half, 0))
        for z in np.arange(r, max(top - r, r) + 1e-12, 2 * r):
            pts.append([*c, z])
    return np.array(pts)


def write_run(path, dimension, kind, *, frames=3, observables=True, fields=("position", "velocity"), results=None):
    final = pancake_grains(dimension)
    n = len(final)
    start = final.copy()  # a narrower, taller heap that spreads into the final one
    start[:, :-1] *= 0.5
    start[:, -1] *= 3.0
    with RunWriter(path, dimension=dimension, n_particles=n, fields=list(fields), kind=kind, case_given={},
                   case_resolved={}, box_lo=[-0.5] * dimension, box_hi=[0.5] * dimension, creator_version="0",
                   constants={"radius": np.full(n, R - 1e-4)}, paste_layer_thickness=1e-4) as w:
        for i in range(frames):
            a = i / max(frames - 1, 1)
            pos = (1 - a) * start + a * final
            arrays = {"position": pos, "velocity": np.full((n, dimension), 0.1 * (1 - a))}
            w.write_frame(i, 0.5 * i, {k: arrays[k] for k in fields})
        if observables and kind == "slump":
            for i, t in enumerate(np.linspace(0, 1, 11)):
                w.write_observables(i, t, {"spread_diameter": 0.2 + 0.4 * t, "deposit_height": 0.3 - 0.27 * t,
                                           "kinetic_energy": 1.0 - t})
        if observables and kind == "vfunnel":
            for i, t in enumerate(np.linspace(0, 4, 21)):
                w.write_observables(i, t, {"mass_left": max(8.0 - 2.5 * t, 0.0)})
        w.write_results(results or {})
    return path


def assert_pngs(paths):
    for p in paths:
        assert p.exists() and p.stat().st_size > 1000
        assert p.read_bytes()[:8] == PNG


@pytest.mark.parametrize("dimension", [2, 3])
def test_slump_run_plots(tmp_path, dimension):
    h5 = write_run(tmp_path / "n3.h5", dimension, "slump")
    paths = plot_run(h5, snapshot_times=[0.0, 0.9, 10.0])
    names = sorted(p.name for p in paths)
    assert names == sorted(["n3_profile.png", "n3_history.png", "n3_snapshot_0.000s.png", "n3_snapshot_1.000s.png"])
    assert all(p.parent == tmp_path for p in paths)
    assert_pngs(paths)


def test_default_snapshots_and_out_dir(tmp_path):
    h5 = write_run(tmp_path / "run.h5", 2, "slump", frames=5)
    out = tmp_path / "figs"
    paths = plot_run(h5, out_dir=out)
    snaps = sorted(p.name for p in paths if "snapshot" in p.name)
    assert snaps == ["run_snapshot_0.000s.png", "run_snapshot_1.000s.png", "run_snapshot_2.000s.png"]
    assert all(p.parent == out for p in paths)


def test_missing_observables_and_frames_are_skipped(tmp_path):
    h5 = write_run(tmp_path / "bare.h5", 3, "slump", observables=False, fields=("velocity",))
    assert plot_run(h5) == []
    h5 = write_run(tmp_path / "noobs.h5", 3, "slump", observables=False, fields=("position",))
    names = sorted(p.name for p in plot_run(h5))
    assert "noobs_history.png" not in names and "noobs_profile.png" in names


def test_profile_from_results_without_frames(tmp_path):
    x = np.linspace(0, 0.3, 30)
    h = references.pancake_profile(x, 20.0, 2344.0, 9.81, 0.62)
    h5 = write_run(tmp_path / "res.h5", 3, "slump", observables=False, fields=("velocity",),
                   results={"profile_position_m": x, "profile_height_m": h, "spread_diameter_mm": 620.0})
    assert [p.name for p in plot_run(h5)] == ["res_profile.png"]


def test_vfunnel_discharge_plot(tmp_path):
    h5 = write_run(tmp_path / "vf.h5", 2, "vfunnel", results={"flow_time_s": 3.2, "total_mass_kg": 8.0})
    paths = plot_run(h5, snapshot_times=[0.6])  # frames at 0, 0.5, 1 s
    assert sorted(p.name for p in paths) == ["vf_discharge.png", "vf_snapshot_0.500s.png"]
    assert_pngs(paths)


def test_plot_sweep(tmp_path):
    rows = [{"paste.yield_stress_pa": cs, "relative_spread": 3.5 - cs / 20, "relative_slump": 0.95 - cs / 100}
            for cs in (37, 11, 29, 22)]
    rows.append({"paste.yield_stress_pa": 50, "relative_spread": None, "relative_slump": 0.4})
    rows.append({"relative_spread": 1.0, "relative_slump": 0.1})
    out = plot_sweep(rows, "paste.yield_stress_pa", tmp_path / "sweep" / "cs.png")
    assert out == tmp_path / "sweep" / "cs.png"
    assert_pngs([out])
