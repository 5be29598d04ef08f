"""The virtual rheometer (scenes/rheometer): the fits on synthetic flow curves with known
answers, and a small 2D shear box that tells the paper's frictional law from the
yield-stress law."""

import json
import math

import pytest

from scc_dem.scenes.rheometer.scene import fit_flow_curve, yield_stress_at


def points(tau0_of_sigma, eta, sigmas=(200.0, 800.0), rates=(1.0, 3.0, 9.0)):
    return [{"normal_stress_target_pa": s, "normal_stress_pa": s, "shear_rate_per_s": g,
             "shear_stress_pa": tau0_of_sigma(s) + eta * g} for s in sigmas for g in rates]


def test_bingham_fluid_is_recognised_with_its_yield_stress_and_viscosity():
    fit = fit_flow_curve(points(lambda s: 30.0, 12.0))
    for line in fit["bingham"]:
        assert line["yield_stress_pa"] == pytest.approx(30.0)
        assert line["plastic_viscosity_pa_s"] == pytest.approx(12.0)
    assert fit["friction_coefficient"] == pytest.approx(0.0, abs=1e-9)
    assert fit["cohesion_pa"] == pytest.approx(30.0 + 12.0)     # the strength at 1/s
    assert fit["pressure_exponent"] == pytest.approx(0.0, abs=1e-9)
    assert fit["behaviour"] == "yield-stress fluid"
    assert yield_stress_at(fit, 500.0) == pytest.approx(42.0)


def test_frictional_material_is_recognised_with_its_friction_coefficient():
    """Strength 0.6σ (+ a small viscous part, 0.5 Pa at the lowest rate, 1/s)."""
    fit = fit_flow_curve(points(lambda s: 0.6 * s, 0.5))
    assert fit["friction_coefficient"] == pytest.approx(0.6)
    assert fit["cohesion_pa"] == pytest.approx(0.5)
    n = math.log((0.6 * 800 + 0.5) / (0.6 * 200 + 0.5)) / math.log(4.0)
    assert fit["pressure_exponent"] == pytest.approx(n) and n > 0.99
    assert fit["behaviour"] == "frictional"


def test_pressure_dependence_is_judged_at_the_lowest_rate():
    """A yield-stress fluid whose high-rate points carry a large pressure-dependent inertial
    term: the Bingham intercept goes negative, the quasi-static strength does not move."""
    pts = points(lambda s: 40.0, 5.0, rates=(1.0, 8.0))
    for q in pts:
        if q["shear_rate_per_s"] == 8.0:
            q["shear_stress_pa"] += 0.5 * q["normal_stress_pa"]
    fit = fit_flow_curve(pts)
    assert fit["bingham"][1]["yield_stress_pa"] < 0.0
    assert fit["pressure_exponent"] == pytest.approx(0.0, abs=1e-9)
    assert fit["behaviour"] == "yield-stress fluid"


def test_mohr_coulomb_material_sits_between():
    """τ = c + μσ + ηγ̇: at the lowest rate (1/s) n = ln(τ(800)/τ(200))/ln 4."""
    fit = fit_flow_curve(points(lambda s: 50.0 + 0.25 * s, 2.0))
    n = math.log((50 + 200 + 2) / (50 + 50 + 2)) / math.log(4.0)
    assert fit["pressure_exponent"] == pytest.approx(n)
    assert fit["behaviour"] == "frictional–viscoplastic"
    assert yield_stress_at(fit, 400.0) == pytest.approx(152.0)


def test_a_stress_never_reached_is_not_judged(recwarn):
    """A normal stress the piston never reached (σ ≤ 0 measured) must not be classified:
    it used to give a divide-by-zero warning, n = 0 and "yield-stress fluid"."""
    pts = points(lambda s: 30.0 + 0.5 * s, 0.0)
    for q in pts:
        if q["normal_stress_target_pa"] == 200.0:
            q["normal_stress_pa"] = 0.0
    fit = fit_flow_curve(pts)
    assert fit["pressure_exponent"] is None
    assert fit["behaviour"].startswith("normal stress not reached")
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_preshear_points_are_left_out_of_the_fits():
    """A pre-shear point (the fresh sample's peak) is in the flow curve, not in the fit."""
    pts = points(lambda s: 50.0, 10.0)
    peak = dict(pts[0], shear_stress_pa=1e4, preshear=True)
    assert fit_flow_curve([peak] + pts) == fit_flow_curve(pts)


def test_one_rate_gives_the_stress_as_the_yield_stress():
    fit = fit_flow_curve(points(lambda s: 40.0, 0.0, sigmas=(300.0,), rates=(2.0,)))
    assert fit["bingham"][0]["yield_stress_pa"] == pytest.approx(40.0)
    assert math.isnan(fit["bingham"][0]["plastic_viscosity_pa_s"])
    assert "behaviour" not in fit


def _invoke(args):
    from typer.testing import CliRunner
    from scc_dem.cli import app
    res = CliRunner().invoke(app, ["run", "cases/rheometer_N3.toml", "--json", "--quiet",
                                   *[a for kv in args for a in ("--set", kv)]])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def run_cell(tmp_path, law, extra=()):
    return _invoke([f"simulation.contact_law={law}", f"output.directory={tmp_path}",
                    "test.box_width_diameters=12", "test.sample_height_diameters=10",
                    "test.shear_rates_per_s=[2.0]", "test.shear_travel_diameters=3",
                    "output.frame_interval_s=0", "paste.bond_alpha_0=1000",
                    "paste.bond_alpha_1=10", "paste.yield_alpha=10",
                    # the film viscosity of the tests' cell (the default's 5 Pa·s squeezes so
                    # slowly that the tiny cell's servo reached 123 of its 1 000 Pa in the
                    # time it is given)
                    "paste.plastic_viscosity_pa_s=1", *extra])


def test_shear_box_tells_the_frictional_law_from_the_yield_stress_law(tmp_path):
    """Same mix and paste, two laws: the paper's law (Coulomb on every contact) is frictional
    — its strength grows about in proportion to the normal stress — while the yield-stress
    law's strength barely grows."""
    coulomb = run_cell(tmp_path, "two_phase", ["output.name=coulomb"])
    bingham = run_cell(tmp_path, "two_phase_bingham", ["output.name=bingham"])
    assert coulomb["pressure_exponent"] > 0.6, coulomb["bingham"]
    assert bingham["pressure_exponent"] < 0.3, bingham["bingham"]
    for r in (coulomb, bingham):
        assert r["kind"] == "rheometer" and len(r["flow_curve"]) == 2
        assert all(q["shear_stress_pa"] > 0 for q in r["flow_curve"])
        # the proportional servo lags behind the dilating sample while it shears, but holds
        # each normal stress within a factor of two (the fits use the measured stresses)
        for q in r["flow_curve"]:
            assert 0.5 < q["normal_stress_pa"] / q["normal_stress_target_pa"] < 2.0


class _KelvinVoigtSample:
    """Stand-in for a Simulation under the piston: n contacts in parallel, each a spring k
    and a dashpot c (a paste film); the piston's displacement x (m, down) loads them,
    F = n·(k·x + c·v). Holds what PistonServo reads (time, dt, wall_impulse, wall_force,
    params.k_a, walls) and integrates x exactly over each call's interval."""

    def __init__(self, n, k, c, dt):
        from types import SimpleNamespace
        import numpy as np
        self.n, self.k, self.c, self.dt, self.x, self.time = n, k, c, dt, 0.0, 0.0
        self.wall_impulse = np.zeros((1, 3))
        self.wall_force = np.zeros((1, 3))
        self.params = SimpleNamespace(k_a=k)
        self.walls = SimpleNamespace(names=["piston"], velocity=np.zeros((1, 3)))
        self.hook = None

    def attach(self, fn, every_steps):
        self.hook, self.every = fn, every_steps

    def advance_call(self):
        """One servo interval (every·dt) at the piston's speed, then the servo's call."""
        v = -float(self.walls.velocity[0, 2])          # compression rate, m/s
        tau = self.every * self.dt
        mean = self.n * (self.k * (self.x + 0.5 * v * tau) + self.c * v)   # exact mean
        self.x += v * tau
        self.time += tau
        self.wall_impulse[0, 2] -= mean * tau          # the wall's force on the elements
        self.wall_force[0, 2] = -self.n * (self.k * self.x + self.c * v)
        self.hook(None)


@pytest.mark.parametrize("film", [0.0, 1.0, 100.0])
def test_piston_servo_settles_on_its_target_whatever_the_paste_films_viscosity(film):
    """A paste film answers a speed change at once (c·Δv): a gain set from the springs alone
    (G = 0.3·A/(n·k·Δt)) swung the stress by ±3.5 kPa about a 30 Pa target in the real
    cell. With G = 0.3·A/(n·(k·Δt + c)) the loop gain stays below one for any c: the stress
    creeps up to the target (a spring and dashpot in parallel, held by a proportional
    servo), without swinging past it."""
    from scc_dem.scenes.rheometer.schedule import PistonServo
    n, k, dt, every, area, target = 20, 500.0, 2e-6, 20, 5e-5, 30.0
    c = film * k * every * dt                  # the dashpot, in multiples of k·Δt
    sample = _KelvinVoigtSample(n, k, c, dt)
    sample.x = 0.5 * target * area / (n * k)   # in contact, at half the target
    servo = PistonServo(target, area, max_speed=0.01, every_steps=every, layer_count=n,
                        stiffness=k, damping=c)
    servo.attach(sample)
    stresses = []
    for _ in range(4000):
        sample.advance_call()
        if servo.normal_stress is not None:
            stresses.append(servo.normal_stress)
    assert max(stresses) <= target * 1.05              # no overshoot beyond the target
    assert abs(stresses[-1] - target) < 0.01 * target  # and there in the end


def test_surface_height_is_the_median_of_the_columns_highest_tops():
    """A flat layer with one grain standing proud: the surface is the layer's top, not the
    proud grain's (2D columns along x, 3D squares)."""
    import numpy as np
    from scc_dem.scenes.rheometer.gravity import surface_height
    r = 0.5
    xs = np.arange(10) + 0.5
    pos2 = np.array([(x, z) for x in xs for z in (0.5, 1.5, 2.5)])
    pos2 = np.vstack([pos2, [[4.5, 3.5]]])                    # the proud grain
    rad2 = np.full(len(pos2), r)
    assert surface_height(pos2, rad2, 1.0) == pytest.approx(3.0)
    pos3 = np.array([(x, y, z) for x in xs for y in xs for z in (0.5, 1.5)])
    pos3 = np.vstack([pos3, [[4.5, 4.5, 2.5], [5.5, 4.5, 2.5]]])
    rad3 = np.full(len(pos3), r)
    assert surface_height(pos3, rad3, 1.0) == pytest.approx(2.0)


def run_gravity_cell(tmp_path, name, extra=()):
    return _invoke(["test.loading=gravity", f"output.directory={tmp_path}", f"output.name={name}",
                    "test.box_width_diameters=12", "test.sample_height_diameters=8",
                    "test.shear_plane_depth_diameters=3", "test.shear_rates_per_s=[2.0]",
                    "test.shear_travel_diameters=3", "output.frame_interval_s=0",
                    "paste.bond_alpha_1=10", "paste.yield_alpha=10",
                    "paste.plastic_viscosity_pa_s=1", *extra])


def test_gravity_loaded_box_carries_the_weight_less_the_paste_pressure(tmp_path):
    """Loaded by gravity the sample's paste carries β of the weight (the paste's pressure is
    on, unlike in the piston's box): the plane's effective stress — the buoyant weight above
    it less what the upper box holds, from the walls' impulses — falls well below its value
    with the pressure off, and the box measures a positive strength either way."""
    on = run_gravity_cell(tmp_path, "on", ["test.preshear_travel_diameters=1"])
    off = run_gravity_cell(tmp_path, "off", ["paste.pressure_share=0"])
    assert on["loading"] == "gravity" and 0.85 < on["paste_pressure_share"] < 0.95
    assert off["paste_pressure_share"] == 0.0
    # the pre-shear is recorded first and left out of the fit
    assert on["flow_curve"][0]["preshear"] and len(on["flow_curve"]) == 2
    assert "preshear" not in off["flow_curve"][0] and len(off["flow_curve"]) == 1
    q_on, q_off = on["flow_curve"][1], off["flow_curve"][0]
    assert on["bingham"][0]["quasi_static_strength_pa"] == q_on["shear_stress_pa"]
    assert on["nominal_normal_stress_pa"] < 0.15 * off["nominal_normal_stress_pa"]
    assert 0.0 < q_on["normal_stress_pa"] < 0.5 * q_off["normal_stress_pa"]
    assert q_on["shear_stress_pa"] > 0.0 and q_off["shear_stress_pa"] > 0.0
    # the shear plane sits where it was asked, below the settled surface
    assert on["shear_plane_depth_m"] == pytest.approx(
        on["sample_height_m"] - on["shear_plane_height_m"])


def test_gravity_loading_rejects_a_plane_too_deep_and_no_gravity(tmp_path):
    from typer.testing import CliRunner
    from scc_dem.cli import app
    base = ["run", "cases/rheometer_N3.toml", "--quiet", "--set", "test.loading=gravity",
            "--set", f"output.directory={tmp_path}"]
    res = CliRunner().invoke(app, base + ["--set", "test.sample_height_diameters=8",
                                          "--set", "test.shear_plane_depth_diameters=7"])
    assert res.exit_code == 2
    assert "test.shear_plane_depth_diameters" in res.output and "at most" in res.output
    res = CliRunner().invoke(app, base + ["--set", "simulation.gravity_m_s2=0"])
    assert res.exit_code == 2 and "gravity" in res.output
    assert not list(tmp_path.iterdir())
