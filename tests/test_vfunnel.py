"""The V-funnel scene: geometry and verdict helpers, a cohesionless discharge against
Beverloo's law, blocking (a stiff paste; an outlet two grains wide), a gate that never
opens, and the small case through `sccdem run`.

The scenes are small (coarse grains, a funnel a third of EN 12350-9's size; a few hundred
elements) so that the whole file runs in seconds once the engine is compiled.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from scc_dem.case import case_from_dict, load_case
from scc_dem.scenes.vfunnel import geometry as vfunnel_geometry
from scc_dem.scenes.vfunnel import measurements as vfunnel_measurements
from scc_dem.scenes.vfunnel import scene as vfunnel
from scc_dem.walls import segment_distance

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "cases" / "vfunnel_small.toml"


def small_case(tmp_path, *overrides):
    return load_case(SMALL, overrides=(f"output.directory={tmp_path}", "output.frame_interval_s=0",
                                       *overrides))


# ----------------------------------------------------------------------------- helpers


def test_vf_classes_follow_en_206():
    assert vfunnel_measurements.vf_class(3.0) == "VF1"
    assert vfunnel_measurements.vf_class(8.99) == "VF1"
    assert vfunnel_measurements.vf_class(9.0) == "VF2"
    assert vfunnel_measurements.vf_class(25.0) == "VF2"
    assert vfunnel_measurements.vf_class(25.01) is None
    assert vfunnel_measurements.vf_class(None) is None


def test_en_12350_9_funnel_volume():
    case = case_from_dict({"test": {"kind": "vfunnel"}, "simulation": {"dimension": 3}})
    geom = vfunnel_geometry.FunnelGeometry(case)
    # (515 + 65)/2 × 450 + 65 × 150 mm² = 140 250 mm², times 75 mm deep: 10.52 L
    assert geom.section_area(geom.height) == pytest.approx(0.14025)
    assert geom.measure(geom.height) == pytest.approx(0.14025 * 0.075)
    assert geom.section_area(0.1) == pytest.approx(0.065 * 0.1)
    assert float(geom.half_width(0.15 + 0.225)) == pytest.approx(0.5 * (0.065 + 0.225))


@pytest.mark.parametrize("dim", [2, 3])
def test_filling_starts_clear_of_every_wall(dim):
    case = case_from_dict({"test": {"kind": "vfunnel", "top_width_mm": 180, "outlet_width_mm": 56,
                                    "taper_height_mm": 120, "outlet_height_mm": 40, "depth_mm": 40},
                           "simulation": {"dimension": dim, "coarse_grain": 5}})
    geom = vfunnel_geometry.FunnelGeometry(case)
    elements, pos, top = vfunnel_geometry.fill(case, geom, np.random.default_rng(3))
    r = elements.outer_radius
    x, z = pos[:, 0], pos[:, -1]
    assert np.all(z - r > 0.0)
    for segs in geom.segments(top).values():
        for a, b in segs:
            assert np.all(segment_distance(x, z, a, b) > r)
    assert np.all(np.abs(x) < geom.half_width(z))
    if dim == 3:
        assert np.all((pos[:, 1] - r > 0.0) & (pos[:, 1] + r < geom.depth))


@pytest.mark.parametrize("dim", [2, 3])
def test_outlet_clear_sees_down_between_the_grains(dim):
    case = case_from_dict({"test": {"kind": "vfunnel", "outlet_width_mm": 50, "depth_mm": 20},
                           "simulation": {"dimension": dim}})
    geom = vfunnel_geometry.FunnelGeometry(case)
    x = np.arange(-0.02, 0.0201, 0.01)               # a layer over the outlet, 10 mm apart
    if dim == 2:
        layer = np.column_stack([x, np.full(len(x), 0.05)])
    else:
        gx, gy = np.meshgrid(x, [0.0, 0.01, 0.02], indexing="ij")
        layer = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.05)])
    n = len(layer)
    assert not vfunnel_measurements.outlet_clear(layer, np.full(n, 0.0075), geom)   # overlapping outlines
    assert vfunnel_measurements.outlet_clear(layer, np.full(n, 0.004), geom)        # gaps between them
    below = layer.copy()
    below[:, -1] = -0.01                             # under the gate: already discharged
    assert vfunnel_measurements.outlet_clear(below, np.full(n, 0.0075), geom)
    assert vfunnel_measurements.outlet_clear(layer[:0], np.zeros(0), geom)


def test_steady_rate_is_the_slope_in_the_middle():
    t = np.linspace(0.0, 2.0, 201)
    total = 10.0
    out = np.clip(4.0 * (t - 0.5), 0.0, total)       # 4 kg/s from t = 0.5 s
    out[t > 2.5] = total
    assert vfunnel_measurements.steady_discharge_rate(t, total - out, total) == pytest.approx(4.0)
    assert vfunnel_measurements.steady_discharge_rate(t[:3], np.full(3, total), total) is None


# ----------------------------------------------------------------------------- runs


def test_cohesionless_discharge_follows_beverloo(tmp_path):
    """A cohesionless assembly (Hooke law: no paste forces, μ = 0.5, no rolling resistance)
    drains through the 2D outlet at the rate Beverloo's law gives per unit depth,
    W = C ρ_b √g (b − k d)^{3/2}, C = 1.03, k = 1.5 (references.beverloo_mass_flow_rate), times
    the disc thickness, with ρ_b the settled bulk density measured above the outlet and d the
    mean core diameter (the contact diameter of the Hooke law). The rate is the slope of the
    discharged mass between 20 % and 70 % of the total.

    Tolerance 0.75–1.35: the constants are empirical — k is quoted from 1.3 to 2.9 (Nedderman
    1992), which alone moves the estimate by −28 % … +3 % at b/d ≈ 10.8 here, and 2D
    prefactors fitted to discs scatter by ±15 % — and ρ_b is measured over ~150 elements
    (±5 %). Measured here: 1.13–1.16 × Beverloo over three seeds."""
    case = small_case(tmp_path, "simulation.contact_law=hooke",
                      "simulation.hooke_normal_stiffness_n_m=5000", "simulation.coarse_grain=3",
                      "test.top_width_mm=200", "test.outlet_width_mm=50", "test.taper_height_mm=150",
                      "test.rest_time_s=0.3")
    res = vfunnel.run(case)
    assert res["ended_by"] == "empty" and res["self_compacting"] is True
    outlet_over_d = 50.0 / res["mean_core_diameter_mm"]
    assert 10 < outlet_over_d < 12          # wide enough for a steady, unclogged flow
    ratio = res["discharge_rate_kg_s"] / res["beverloo_rate_kg_s"]
    assert 0.75 < ratio < 1.35, ratio
    # the flow time is consistent with that rate: t_v ≥ M / W_steady (start-up and tail are slower)
    assert res["flow_time_s"] > 0.9 * res["mass_total_kg"] / res["discharge_rate_kg_s"]


def test_stiff_paste_blocks_and_reports_the_mass_left(tmp_path):
    """α0 = α1 = 300 at Cs = 22 Pa: each bridge holds F_B1 ≈ 9 times an element's weight, so
    the paste arches over the outlet: a blocked run, the mass left, no time."""
    case = small_case(tmp_path, "paste.bond_alpha_0=300", "paste.bond_alpha_1=300",
                      "test.rest_time_s=0.3", "test.blocked_after_s=0.2")
    res = vfunnel.run(case)
    assert res["ended_by"] == "blocked"
    assert res["blocked"] is True and res["self_compacting"] is False
    assert res["flow_time_s"] is None and res["vf_class"] is None
    assert res["mass_left_kg"] > 0.3 * res["mass_total_kg"]
    assert "blocked" in res["verdict"] and "kg" in res["verdict"]
    assert res["outlet_clear_at_end"] is False and "arched over the outlet" in res["verdict"]
    assert res["light_through_s"] is None
    # the stall is detected blocked_after_s after the last mass left
    assert res["stopped_at_s"] >= res["gate_opened_at_s"] + 0.2


def test_outlet_two_grains_wide_jams(tmp_path):
    """Cohesionless grains at an outlet 2.3 outer diameters wide arch over it at once."""
    case = small_case(tmp_path, "simulation.contact_law=hooke",
                      "simulation.hooke_normal_stiffness_n_m=5000", "test.outlet_width_mm=16",
                      "test.rest_time_s=0.3", "test.blocked_after_s=0.2")
    res = vfunnel.run(case)
    assert res["outlet_width_in_diameters"] < 2.5
    assert res["blocked"] is True and res["flow_time_s"] is None
    assert res["mass_left_kg"] > 0.8 * res["mass_total_kg"]


def test_gate_that_never_opens_discharges_nothing(tmp_path):
    """3D, so the front and back planes are exercised: nothing leaves, nothing leaks."""
    case = small_case(tmp_path, "test.gate_opens=false", "simulation.dimension=3",
                      "simulation.coarse_grain=5", "test.depth_mm=40", "test.top_width_mm=120",
                      "test.taper_height_mm=60", "test.outlet_width_mm=50",
                      "test.rest_time_s=0.15", "test.blocked_after_s=0.1",
                      "test.strike_off=false")     # the gate's clock, without a brim fill
    res = vfunnel.run(case)
    assert res["ended_by"] == "gate_closed"
    assert res["gate_opened_at_s"] is None and res["flow_time_s"] is None
    assert res["blocked"] is False and res["self_compacting"] is None and res["vf_class"] is None
    assert res["mass_left_kg"] == pytest.approx(res["mass_total_kg"])
    assert res["elements_removed"] == 0
    assert res["simulated_time_s"] == pytest.approx(0.25, abs=1e-3)
    assert vfunnel.end_time(case) == pytest.approx(0.25)


def test_small_case_through_sccdem_run(tmp_path, monkeypatch):
    """The small case runs from the command line: t_v, the verdict and the class in the JSON
    result, the run file with the discharge curve, the plots."""
    from typer.testing import CliRunner

    from scc_dem.cli import app
    from scc_dem.output import read_run

    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["run", str(SMALL), "--json", "--quiet", "--plot",
                                   "--set", f"output.directory={tmp_path}"])
    assert out.exit_code == 0, out.output
    res = json.loads(out.stdout)
    for key in ("flow_time_s", "blocked", "mass_left_kg", "mass_total_kg", "self_compacting",
                "vf_class", "gate_opened_at_s", "elements", "wall_time_s", "ended_by"):
        assert key in res
    assert res["kind"] == "vfunnel" and res["ended_by"] == "empty"
    assert res["self_compacting"] is True and res["blocked"] is False
    assert res["vf_class"] == vfunnel_measurements.vf_class(res["flow_time_s"]) == "VF1"
    # brim-full: the gate opens once the struck-off fill is at rest, at least rest_time_s in
    assert res["gate_opened_at_s"] >= 0.4 - 1e-4
    assert res["gate_opened_at_s"] == pytest.approx(res["fill_at_rest_s"], abs=1e-4)
    assert res["filled_to_brim"] is True and 0.3 < res["mass_scale_factor"] < 1.0
    assert res["mass_left_kg"] <= 0.005 * res["mass_total_kg"]
    # EN 12350-9's reading, the first view down through the outlet, comes with the last grains
    assert res["outlet_clear_at_end"] is True
    # t_v is that reading; the mass-based time (1 % left) is beside it
    assert res["flow_time_s"] == res["light_through_s"]
    assert 0.7 * res["flow_time_mass_s"] < res["flow_time_s"] <= res["flow_time_mass_s"] + 0.5
    run = read_run(res["output"])
    left = run["observables"]["mass_left"]
    assert left["value"][0] == pytest.approx(res["mass_total_kg"])
    # mass leaves and does not come back (a grain bouncing over the gate level at most)
    assert np.all(np.diff(left["value"]) <= float(np.max(run["constants"]["mass"])))
    assert len(run["frame_times"]) > 3                         # frames keep every element
    assert run["frame"](len(run["frame_times"]) - 1)["position"].shape == (res["elements"], 2)
    assert any(p.endswith("_discharge.png") for p in res["plots"])
    assert Path(res["json_file"]).exists()
    assert math.isfinite(res["discharge_rate_kg_s"])


# ----------------------------------------------------------------------------- t_v


class _FakeSim:
    """What DischargeMonitor uses of a Simulation, driven by hand."""

    def __init__(self, position, mass):
        from types import SimpleNamespace
        self.state = SimpleNamespace(position=position, mass=mass, n=len(mass))
        self.time, self.step, self.dt, self.stopped = 0.0, 0, 1e-4, None

    def attach(self, fn, every_s):
        self.watch = fn

    def request_stop(self, reason):
        self.stopped = (reason, self.time)


def _watch(sim, t, pos, r):
    from types import SimpleNamespace
    sim.time = t
    sim.watch(SimpleNamespace(time=t, position=pos, mass=sim.state.mass,
                              outer_radius=np.full(len(pos), r)))


@pytest.mark.parametrize("moves_aside", [True, False])
def test_flow_time_is_when_light_is_first_seen_through_the_outlet(tmp_path, moves_aside):
    """EN 12350-9: t_v stops when one first sees down through the outlet, not when the mass
    says empty. 100 grains of 10 g over the outlet, draining; at t = 1 s 99 are below the gate
    (mass left 1 %: "empty" by mass) but the last sits over the outlet: the run goes on. It
    rolls aside at 1.2 s: the run stops there, light_at = 1.2 s, the mass time 1.0 s.
    If it stays, the run stops blocked_after (0.5 s) after the mass said empty, no light."""
    from scc_dem.scenes.vfunnel.schedule import DischargeMonitor
    geom = vfunnel_geometry.FunnelGeometry(small_case(tmp_path))
    dim, w = geom.dimension, geom.outlet_width
    over = np.zeros((100, dim))
    over[:, -1] = 0.05                                    # above the gate, over the outlet
    mass = np.full(100, 0.01)
    sim = _FakeSim(over, mass)
    mon = DischargeMonitor(geom, 1.0, 0.01, blocked_after=0.5, every_s=0.01,
                           remove=lambda s, keep: 0)
    mon.attach(sim)
    mon.start(sim)
    gone = over.copy()
    gone[1:, -1] = -0.05                                 # 99 below the gate, one left over it
    for k in range(1, 10):                               # draining, 10 grains per 0.1 s
        draining = over.copy()
        draining[100 - 10 * k:, -1] = -0.05
        _watch(sim, 0.1 * k, draining, w)
    assert sim.stopped is None
    _watch(sim, 1.0, gone, w)                            # empty by mass, the view covered
    assert mon.detector.verdict == "empty" and mon.detector.flow_time == pytest.approx(1.0)
    assert sim.stopped is None and mon.light_at is None
    _watch(sim, 1.1, gone, w)
    assert sim.stopped is None
    aside = gone.copy()
    aside[0, 0] = 3 * w                                  # the last grain rolls off the outlet
    for t in (1.2, 1.3, 1.4, 1.5, 1.6):
        _watch(sim, t, aside if moves_aside else gone, w)
        if sim.stopped:
            break
    if moves_aside:
        assert sim.stopped == ("empty", pytest.approx(1.2)) and mon.light_at == pytest.approx(1.2)
    else:
        assert sim.stopped == ("empty", pytest.approx(1.5)) and mon.light_at is None


@pytest.mark.parametrize("descent_mm_s,blocked_at", [(10.0, 3.0), (0.5, 1.0)])
def test_a_remainder_sliding_down_the_walls_is_draining_not_blocked(tmp_path, descent_mm_s,
                                                                    blocked_at):
    """20 % of the mass sits above the gate and none leaves from t = 0: a remainder that
    descends at 10 mm/s (a wall film on its way out, above draining_speed = 2 mm/s) holds
    the stall clock until it stops at t = 2 s, so "blocked" comes blocked_after (1 s) later;
    one that creeps at 0.5 mm/s is judged by its mass alone: blocked at 1 s."""
    from types import SimpleNamespace

    from scc_dem.scenes.vfunnel.schedule import DischargeMonitor
    geom = vfunnel_geometry.FunnelGeometry(small_case(tmp_path))
    w = geom.outlet_width
    pos = np.zeros((100, geom.dimension))
    pos[:, -1] = -0.05
    pos[:20, -1] = 0.2                                   # 20 % left, high on the wall
    pos[:20, 0] = 2 * w
    mass = np.full(100, 0.01)
    sim = _FakeSim(pos, mass)
    mon = DischargeMonitor(geom, 1.0, 0.01, blocked_after=1.0, every_s=0.01,
                           remove=lambda s, keep: 0, draining_speed=2e-3)
    mon.attach(sim)
    mon.start(sim)
    for k in range(1, 41):
        t = 0.1 * k
        vel = np.zeros_like(pos)
        if t <= 2.0:
            vel[:20, -1] = -1e-3 * descent_mm_s
        sim.time = t
        sim.watch(SimpleNamespace(time=t, position=pos, mass=mass, velocity=vel,
                                  outer_radius=np.full(len(pos), 0.1 * w)))
        if sim.stopped:
            break
    assert sim.stopped == ("blocked", pytest.approx(blocked_at))


def test_verdict_without_a_view_through_the_outlet():
    text = vfunnel_measurements.verdict("empty", None, None, 0.001, 1.0, False, 4.2)
    assert "empty by mass after 4.20 s" in text and "no t_v" in text


def test_the_brim_full_funnel_is_at_the_brim_when_the_gate_opens_and_stays_there(tmp_path):
    """A paste with soft layers (zone B): scaled to ρ·V after the first strike-off, the fill
    sprang up 12 mm (1.7 outer diameters) within 0.06 s of the gate opening; re-settled and
    struck off again, it stays at the brim."""
    from typer.testing import CliRunner

    from scc_dem.cli import app
    from scc_dem.output import read_run

    sets = ("simulation.contact_law=two_phase_bingham", "paste.bond_alpha_0=1000",
            "paste.bond_alpha_1=3", "paste.yield_alpha=3", "paste.characteristic_stress_pa=11",
            # the spring-up guarded against is the contacts' own, found with the paste's
            # pressure off
            "paste.pressure_share=0", "output.frame_interval_s=0.01", "test.max_time_s=0.5")
    args = ["run", str(SMALL), "--json", "--quiet", "--set", f"output.directory={tmp_path}"]
    for s in sets:
        args += ["--set", s]
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    res = json.loads(out.stdout)
    brim = 1e3 * vfunnel_geometry.FunnelGeometry(load_case(SMALL, list(sets))).fill_height
    d_out = res["mean_outer_diameter_mm"]
    assert res["filled_to_brim"] and 2 <= res["strike_off_passes"] <= 3
    assert abs(res["filling_top_mm"] - brim) <= d_out
    assert res["mass_total_kg"] == pytest.approx(res["reference_mass_kg"], rel=0.05)
    assert res["mass_scale_factor"] == pytest.approx(float(np.prod(res["mass_scale_factors"])))
    run = read_run(res["output"])
    layer = float(np.max(run["paste_layer_thickness"]))
    t0 = res["gate_opened_at_s"]
    tops = []
    for i, t in enumerate(run["frame_times"]):
        if t0 - 1e-6 <= t <= t0 + 0.05 + 1e-6:
            f = run["frame"](i)
            tops.append(1e3 * float(np.max(f["position"][:, -1] + f["radius"] + layer)))
    assert len(tops) >= 5
    # 0.05 s after the opening the fill's top has not risen (before the passes: 175 mm)
    assert max(tops) <= brim + d_out


def test_the_3d_funnel_pours_less_than_the_2d_one_unless_told(tmp_path):
    """The brim-full fill pours test.overfill × the mix's count: by default 2 × in 2D and
    1.4 × in 3D (the 3D funnels keep 0.87–0.93 × the count; scenes/vfunnel/scene.py)."""
    from scc_dem.errors import CaseError
    from scc_dem.scenes.common import element_count

    assert vfunnel.overfill(small_case(tmp_path)) == 2.0
    three = small_case(tmp_path, "simulation.dimension=3")
    assert vfunnel.overfill(three) == vfunnel.OVERFILL_3D == 1.4
    told = small_case(tmp_path, "simulation.dimension=3", "test.overfill=1.7")
    assert vfunnel.overfill(told) == 1.7
    geom = vfunnel_geometry.FunnelGeometry(three)
    elements, *_ = vfunnel_geometry.fill(three, geom, np.random.default_rng(1),
                                         overfill=vfunnel.overfill(three))
    n = element_count(three, geom.measure(geom.fill_height))
    assert len(elements.radius) == round(1.4 * n)
    with pytest.raises(CaseError, match="test.overfill"):
        small_case(tmp_path, "test.overfill=1")
