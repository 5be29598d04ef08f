"""Stability suite (issue 9, item 3): stiff and extreme cases end in a physically sound result
— no NaN, energy bounded, core overlaps within bounds, grains where they can be — or in the
engine's clear stability error (``StabilityError``, exit code 3), never in silent garbage.

Every case here is a tiny scene built on the engine directly (a pile of grains in a box, one
grain and a wall) and runs with the automatic time step, except the one that forces a step
above the critical one. The slow versions — the small slump case at ×10 … ×1000 grain
stiffness, Cs = 0 and 1000 Pa, 100 Pa·s, a wide grading, through ``sccdem run`` — are in
``benchmarks/stability_suite.py``.

"Energy bounded" is measured as the mechanical energy E = kinetic + gravitational of the
scene, sampled throughout: it may not exceed its initial value by more than what the paste
bonds can release (each bonded pair at most (F_B0 + F_B1)·S_rup; zero for a cohesionless law)
plus 1 % of the energy in play (velocity Verlet's bounded energy error at the default step).
LAMMPS found +34 % energy injection at grazing wall impacts (PR #5007); the grazing cases
require the kinetic energy never to grow at all, within that 1 %.
"""
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from scc_dem.contact import LAW_HOOKE, LAW_TWO_PHASE, hooke_params, two_phase_params
from scc_dem.contact.params import rupture_distance
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.errors import EXIT_BAD_INPUT, EXIT_UNSTABLE, SimulationError, StabilityError
from scc_dem.walls import ConeFrustum, Plane, WallSet

G = 9.81
R = 1.0e-3          # m, core radius
D = 1.0e-4          # m, paste layer
M2 = 1.0e-5         # kg per element, 2D
K0 = 100.0          # N/m: the pile's "physical" stiffness (1 % overlap under ~10 grains)
CS = 22.0           # Pa, paste N3
ENERGY_TOL = 0.01   # Verlet's bounded energy error, relative to the energy in play


# ----------------------------------------------------------------------------- the pile


def pile(dim=2, nx=6, nz=5, radius=R, layer=D, mass=None, rng_seed=0, wide=False):
    """A loose lattice of grains in a box 2·nx grains wide, a grain's height above the floor,
    jittered; ``wide``: radii spread log-uniformly over R/10 … R (R_max/R_min = 10), masses
    ∝ R^dim. Returns (state, walls)."""
    rng = np.random.default_rng(rng_seed)
    spacing = 2.4 * (radius + layer)
    ny = nx if dim == 3 else 1
    sites = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                x = (i - (nx - 1) / 2) * spacing
                y = (j - (ny - 1) / 2) * spacing
                z = 1.5 * (radius + layer) + k * spacing
                sites.append((x, y, z) if dim == 3 else (x, z))
    pos = np.array(sites) + rng.uniform(-0.05, 0.05, (len(sites), dim)) * radius
    n = len(pos)
    if wide:
        rad = radius * 10.0 ** rng.uniform(-1.0, 0.0, n)
    else:
        rad = np.full(n, radius)
    m0 = M2 if dim == 2 else 4.0 / 3.0 * math.pi * radius**3 * 3000.0
    mass = m0 * (rad / radius) ** dim if mass is None else mass
    st = make_state(pos, rad, layer=layer, mass=mass)
    half = 0.5 * nx * spacing + spacing
    walls = WallSet(dim).add("floor", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    if dim == 2:
        walls.add("left", Plane((-half, 0.0), (1.0, 0.0))).add("right", Plane((half, 0.0), (-1.0, 0.0)))
    else:
        for name, p, nrm in (("left", (-half, 0, 0), (1, 0, 0)), ("right", (half, 0, 0), (-1, 0, 0)),
                             ("front", (0, -half, 0), (0, 1, 0)), ("back", (0, half, 0), (0, -1, 0))):
            walls.add(name, Plane(tuple(map(float, p)), tuple(map(float, nrm))))
    return st, walls


def core_overlap_fraction(st, walls_floor=True) -> float:
    """Largest core overlap over pairs and the floor, as a fraction of the smaller radius."""
    x, r = st.position, st.radius
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    ov = (r[:, None] + r[None, :] - d) / np.minimum(r[:, None], r[None, :])
    worst = float(max(ov.max(), 0.0))
    if walls_floor:
        worst = max(worst, float(np.max((r - x[:, -1]) / r)))
    return worst


def bond_energy_bound(p, st) -> float:
    """What the paste bonds can release: every pair (≤ 3 per element in 2D, 6 in 3D) and the
    floor contact at most (F_B0 + F_B1)·S_rup."""
    if p.cs == 0.0:
        return 0.0
    r = float(np.max(st.radius))
    fb = (p.alpha0 + p.alpha1) * p.cs * math.pi * r**2        # wall: R* = R (≥ a pair's)
    s_rup = rupture_distance(2.0 * float(np.max(st.layer)), r, p.rupture_factor)
    per = (3 if st.dimension == 2 else 6) + 1
    return per * st.n * fb * s_rup


def run_pile(p, dim=2, t_end=0.06, law=LAW_TWO_PHASE, safety=0.1, requested=None,
             force=False, **pile_kw):
    """Run a pile for ``t_end`` s; return a dict of what the checks need."""
    st, walls = pile(dim, **pile_kw)
    ts = choose_time_step(law, p, st.radius, st.layer, st.mass, safety=safety,
                          requested=requested, force=force)
    gravity = (0.0,) * (dim - 1) + (-G,)
    sim = Simulation(st, walls, law, p, ts, gravity=gravity)
    g = np.array(gravity)
    e0 = st.kinetic_energy() + st.potential_energy(g)
    pe_span = float(np.sum(st.mass)) * G * float(np.max(st.position[:, -1]))
    energy = []
    sim.attach(lambda s: energy.append(st.kinetic_energy() + st.potential_energy(g)),
               every_s=t_end / 200)
    sim.run(until=t_end)
    return {"state": st, "sim": sim, "e0": e0, "energy": np.array(energy), "pe_span": pe_span,
            "bond": bond_energy_bound(p, st), "dt": ts}


def assert_sound(out, overlap_bound=0.05, at_rest=True):
    """No NaN, E(t) ≤ E0 + bonds + 1 % of the energy in play, every core overlap below
    ``overlap_bound`` of the radius, every grain above the floor and, when ``at_rest``, the
    pile settled (kinetic energy below 1 % of the potential energy it had to lose)."""
    st = out["state"]
    assert np.all(np.isfinite(st.position)) and np.all(np.isfinite(st.velocity))
    e = out["energy"]
    limit = out["e0"] + out["bond"] + ENERGY_TOL * out["pe_span"]
    assert np.all(np.isfinite(e)) and e.max() <= limit, (e.max() - out["e0"], out["bond"])
    assert core_overlap_fraction(st) < overlap_bound
    assert np.all(st.position[:, -1] > 0.5 * st.radius)          # nothing fell through
    if at_rest:
        assert st.kinetic_energy() < 0.01 * out["pe_span"], st.kinetic_energy() / out["pe_span"]


# ----------------------------------------------------------------------------- stiffness


@pytest.mark.parametrize("factor", [1, 10, 100, 1000])
def test_stiffer_grains_stay_stable_with_the_automatic_step(factor):
    """k_A × 10, × 100, × 1000: the automatic step shrinks as 1/√k_A and the settled pile is
    sound; its core overlaps shrink as 1/k_A (below 2 % / factor of R here)."""
    p = two_phase_params(K0 * factor, CS, restitution=0.3)
    out = run_pile(p, t_end=0.15)
    assert_sound(out, overlap_bound=0.05 / factor)
    base = choose_time_step(LAW_TWO_PHASE, two_phase_params(K0, CS), out["state"].radius,
                            out["state"].layer, out["state"].mass)
    assert out["dt"].dt <= base.dt / math.sqrt(factor) * (1 + 1e-9)


def test_stiff_grains_in_3d():
    p = two_phase_params(K0 * 100, CS, restitution=0.3)
    assert_sound(run_pile(p, dim=3, nx=3, nz=3, t_end=0.15), overlap_bound=0.01)


# ----------------------------------------------------------------------------- the paste


@pytest.mark.parametrize("cs", [0.0, 1e-6, 1000.0])
def test_paste_stress_from_nothing_to_1000_pa(cs):
    """Cs → 0 (zone A alone) and Cs = 1000 Pa (bonds ≈ 8× an element's weight): sound."""
    p = two_phase_params(K0, cs, restitution=0.3)
    out = run_pile(p, t_end=0.15)
    assert_sound(out)


@pytest.mark.parametrize("layer", [1e-6, 1e-8])
def test_barely_positive_excess_paste(layer):
    """δ_pex → 0: zone B's stiffness (α0 + α1)·Cs·πR*²/h grows as 1/h; the automatic step
    must follow it (it is the stiffest contact here) and the pile stay sound."""
    p = two_phase_params(K0, CS, restitution=0.3)
    out = run_pile(p, t_end=0.15, layer=layer)
    k_b_wall = 2.0 * CS * math.pi * R**2 / layer
    assert out["dt"].stiffness >= min(k_b_wall, 2 * CS * math.pi * (R / 2) ** 2 / (2 * layer))
    assert_sound(out)


def test_wide_grading():
    """R_max/R_min = 10 (masses ∝ R², the lightest 1/100 of the heaviest): the step follows
    the lightest pair and the pile is sound."""
    p = two_phase_params(K0, CS, restitution=0.3)
    out = run_pile(p, t_end=0.15, wide=True, nx=8)
    r = out["state"].radius
    assert r.max() / r.min() > 5
    assert_sound(out)


def test_viscous_paste_at_100_pa_s():
    """η = 100 Pa·s: the squeeze-film dashpot c = 6πηR*²/h is far overdamped (ζ ≫ 1); the
    damped limit ≈ 2m*/c bounds the step and the run stays sound (slow: not asked to rest)."""
    p = two_phase_params(K0, CS, restitution=0.3, viscosity=100.0)
    out = run_pile(p, t_end=0.03)
    c_wall = 6.0 * math.pi * 100.0 * R**2 / D
    assert out["dt"].critical <= 2.0 * M2 / c_wall * (1 + 1e-9)
    assert_sound(out, at_rest=False)


# ----------------------------------------------------------------------------- forced step


@pytest.mark.parametrize("dim", [2, 3])
def test_step_forced_above_the_critical_one_stops_with_the_stability_error(dim):
    p = two_phase_params(K0 * 10, CS, restitution=0.3)
    st, _ = pile(dim, nx=3, nz=3)
    crit = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass).critical
    with pytest.raises(StabilityError, match="unstable") as err:
        run_pile(p, dim=dim, nx=3, nz=3, t_end=0.2, requested=2.5 * crit, force=True)
    assert err.value.exit_code == EXIT_UNSTABLE != EXIT_BAD_INPUT
    # unforced, the same request is bad input: refused before anything runs
    with pytest.raises(SimulationError, match="stable limit") as refused:
        choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass, requested=2.5 * crit)
    assert not isinstance(refused.value, StabilityError)
    assert refused.value.exit_code == EXIT_BAD_INPUT


def test_cli_exit_code_of_a_forced_unstable_run_is_3(tmp_path):
    from scc_dem.cli import app
    res = CliRunner().invoke(app, [
        "run", "cases/slump_small.toml", "--quiet", "--set", f"output.directory={tmp_path}",
        "--set", "simulation.time_step_s=2e-3", "--set", "simulation.force_time_step=true",
        "--set", "test.fill_settle_time_s=0.05", "--set", "test.lift_time_s=0.05",
        "--set", "test.max_time_s=0.05", "--set", "output.frame_interval_s=0"])
    assert res.exit_code == EXIT_UNSTABLE, res.output
    assert "unstable" in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(app, [
        "run", "cases/slump_small.toml", "--quiet", "--set", f"output.directory={tmp_path}",
        "--set", "simulation.time_step_s=2e-3"])
    assert res.exit_code == EXIT_BAD_INPUT and "stable limit" in res.output


# ----------------------------------------------------------------------------- impacts


def one_grain(dim, z, velocity, layer=0.0, mass=None):
    pos = np.zeros((1, dim))
    pos[0, -1] = z
    m = (M2 if dim == 2 else 4.0 / 3.0 * math.pi * R**3 * 3000.0) if mass is None else mass
    return make_state(pos, R, layer=layer, mass=m, velocity=[velocity])


@pytest.mark.parametrize("dim", [2, 3])
def test_grain_dropped_from_1_m_onto_the_plate(dim):
    """Impact at √(2g·1 m) = 4.4 m/s. With grains stiff enough for it (overlap
    v√(m/k) ≈ 4 % of R at k = 10⁵ N/m) the grain bounces back no higher than it fell and
    comes to rest on the plate; with the soft pile stiffness the overlap would pass the
    guard's bound, and the run must stop with the overlap error instead of going on."""
    v = math.sqrt(2 * G * 1.0)
    floor = WallSet(dim).add("plate", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    gravity = (0.0,) * (dim - 1) + (-G,)
    vel = [0.0] * (dim - 1) + [-v]
    for law, p in ((LAW_TWO_PHASE, two_phase_params(1e5, CS, restitution=0.3)),
                   (LAW_HOOKE, hooke_params(1e5, 0.3, 0.5))):
        layer = D if law == LAW_TWO_PHASE else 0.0
        st = one_grain(dim, R + layer + 1e-4, vel, layer=layer)
        ts = choose_time_step(law, p, st.radius, st.layer, st.mass)
        # the overlap guard at 10 % of R checks the impact's overlap (≈ 4 % expected) at
        # every step, in the kernel
        sim = Simulation(st, floor, law, p, ts, gravity=gravity, max_overlap_fraction=0.1)
        e0 = st.kinetic_energy() + st.potential_energy(np.array(gravity))
        sim.run(until=0.004)                                  # the impact
        assert st.velocity[0, -1] > 0                         # bounced
        top = []
        sim.attach(lambda s: top.append(st.position[0, -1]), every_steps=100)
        sim.run(until=0.5)                                    # rebound and rest
        assert np.all(np.isfinite(st.position))
        assert max(top) < 0.3 * 1.0 + R                       # e² = 0.09 of the fall, < 0.3
        assert st.kinetic_energy() + st.potential_energy(np.array(gravity)) < e0
    soft = two_phase_params(K0, CS, restitution=0.3)
    st = one_grain(dim, R + D + 1e-4, vel, layer=D)
    ts = choose_time_step(LAW_TWO_PHASE, soft, st.radius, st.layer, st.mass)
    sim = Simulation(st, floor, LAW_TWO_PHASE, soft, ts, gravity=gravity)
    with pytest.raises(StabilityError, match="core overlap of element 0 with wall 'plate'"):
        sim.run(until=0.01)


def _grazing(dim, law, p, wall, start, velocity, normal, layer, steps, spin=0.0):
    st = make_state([start], R, layer=layer,
                    mass=M2 if dim == 2 else 4.0 / 3.0 * math.pi * R**3 * 3000.0,
                    velocity=[velocity])
    st.angular_velocity[0, -1 if dim == 2 else 1] = spin     # about y
    ts = choose_time_step(law, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, wall, law, p, ts, gravity=(0.0,) * dim)
    ke0 = st.kinetic_energy()
    ke = []
    sim.attach(lambda s: ke.append(st.kinetic_energy()), every_steps=1)
    sim.run(steps=steps)
    # the contact happened: the wall gave at least half the normal momentum it had to take
    v_n = float(np.dot(velocity, normal))
    assert np.linalg.norm(sim.wall_impulse) > 0.5 * st.mass[0] * abs(v_n), sim.wall_impulse
    return st, ke0, np.array(ke)


GRAZING_LAWS = {
    "hooke": (LAW_HOOKE, hooke_params(1000.0, 0.9, 0.5), 0.0),
    "two_phase_dry": (LAW_TWO_PHASE, two_phase_params(1000.0, 0.0, restitution=0.9), D),
    "two_phase_paste": (LAW_TWO_PHASE, two_phase_params(1000.0, CS, restitution=0.9), D),
}


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", list(GRAZING_LAWS))
@pytest.mark.parametrize("angle_deg", [1.0, 5.0, 20.0])
def test_grazing_impact_on_the_plate_injects_no_energy(dim, law, angle_deg):
    """A grain skimming the plate at 1 m/s, ``angle_deg`` below the horizontal, no gravity:
    friction and damping may only take energy, so the kinetic energy (translation +
    rotation) never exceeds its initial value (+1 %, Verlet's oscillation) and ends below."""
    law_id, p, layer = GRAZING_LAWS[law]
    a = math.radians(angle_deg)
    vel = [math.cos(a)] + ([0.0] if dim == 3 else []) + [-math.sin(a)]
    start = [0.0] * (dim - 1) + [R + layer + 1e-6]
    plate = WallSet(dim).add("plate", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    st, ke0, ke = _grazing(dim, law_id, p, plate, start, vel, [0.0] * (dim - 1) + [-1.0], layer, 600)
    assert np.all(np.isfinite(ke))
    assert ke.max() <= ke0 * (1 + ENERGY_TOL), ke.max() / ke0
    assert ke[-1] <= ke0


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", list(GRAZING_LAWS))
@pytest.mark.parametrize("spin", [-2000.0, 2000.0])
def test_grazing_impact_of_a_spinning_grain_injects_no_energy(dim, law, spin):
    """The same at 5°, the grain spinning at ±2000 rad/s about y (its surface at ±2 m/s,
    back- and topspin): the tangential spring and the rolling spring see a large slip; the
    energy in rotation may go into translation, but the total may not grow."""
    law_id, p, layer = GRAZING_LAWS[law]
    a = math.radians(5.0)
    vel = [math.cos(a)] + ([0.0] if dim == 3 else []) + [-math.sin(a)]
    start = [0.0] * (dim - 1) + [R + layer + 1e-6]
    plate = WallSet(dim).add("plate", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    st, ke0, ke = _grazing(dim, law_id, p, plate, start, vel, [0.0] * (dim - 1) + [-1.0],
                           layer, 600, spin=spin)
    assert np.all(np.isfinite(ke))
    assert ke.max() <= ke0 * (1 + ENERGY_TOL), ke.max() / ke0
    assert ke[-1] <= ke0


@pytest.mark.parametrize("law", list(GRAZING_LAWS))
@pytest.mark.parametrize("angle_deg", [1.0, 5.0, 20.0])
def test_grazing_impact_on_the_cone_wall_injects_no_energy(law, angle_deg):
    """3D: a grain inside the Abrams cone (half size) near its slanted wall, moving round the
    axis at 1 m/s with ``angle_deg`` of it towards the wall, no gravity: it is kept on a
    curved path by the wall, and its kinetic energy may only decay."""
    law_id, p, layer = GRAZING_LAWS[law]
    cone = ConeFrustum((0.0, 0.0), 0.05, 0.025, 0.0, 0.15)
    z = 0.075
    r_wall = 0.05 - (0.025 / 0.15) * z
    cos_w = 0.15 / math.hypot(0.15, 0.025)
    rho = r_wall - (R + layer + 1e-6) / cos_w          # just clear of the slanted wall
    a = math.radians(angle_deg)
    vel = [math.sin(a), math.cos(a), 0.0]              # mostly round the axis (y at x = ρ)
    walls = WallSet(3).add("cone", cone)
    st, ke0, ke = _grazing(3, law_id, p, walls, [rho, 0.0, z], vel, [1.0, 0.0, 0.0], layer, 1500)
    assert np.all(np.isfinite(ke))
    assert ke.max() <= ke0 * (1 + ENERGY_TOL), ke.max() / ke0
    assert ke[-1] <= ke0


@pytest.mark.parametrize("law", list(GRAZING_LAWS))
def test_grazing_along_the_2d_cone_wall_injects_no_energy(law):
    """2D: the cone is two segments; a grain sliding down along the slanted one at 1 m/s,
    pressed 5° into it."""
    law_id, p, layer = GRAZING_LAWS[law]
    cone = ConeFrustum((0.0,), 0.05, 0.025, 0.0, 0.15)
    z = 0.1
    slope = 0.025 / 0.15                               # dρ/dz going down: ρ grows
    r_wall = 0.05 - slope * z
    cos_w = 1.0 / math.hypot(1.0, slope)
    x = r_wall - (R + layer + 1e-6) / cos_w
    t = np.array([slope, -1.0]) / math.hypot(slope, 1.0)   # down the wall
    nrm = np.array([1.0, slope]) / math.hypot(1.0, slope)  # into the wall (outwards)
    a = math.radians(5.0)
    vel = math.cos(a) * t + math.sin(a) * nrm
    walls = WallSet(2).add("cone", cone)
    st, ke0, ke = _grazing(2, law_id, p, walls, [x, z], list(vel), list(nrm), layer, 1500)
    assert np.all(np.isfinite(ke))
    assert ke.max() <= ke0 * (1 + ENERGY_TOL), ke.max() / ke0
    assert ke[-1] <= ke0
