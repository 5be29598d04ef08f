"""The automatic time step (PHYSICS §5) against its closed form, refused and forced steps, and
the run guards (NaN, core overlap, runaway kinetic energy) turning trouble into SimulationError.

dt_crit = (2/ω)(√(1 + ζ²) − ζ), ω = √(k_max/m*): the stability limit of velocity Verlet for a
linear oscillator with its dashpot on the lagged velocity. Besides the formula, one test checks
that it *is* the engine's limit: a pair held in zone B oscillates stably at 0.95·dt_crit and
blows up at 1.05·dt_crit.
"""

import math

import numpy as np
import pytest

from scc_dem.contact import LAW_HOOKE, LAW_TWO_PHASE, damping_ratio, hooke_params, two_phase_params
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step, critical_time_step
from scc_dem.errors import SimulationError
from scc_dem.walls import Plane, WallSet

R = 1.0e-3
M = 1.0e-5


def crit_formula(k, m_eff, zeta):
    omega = math.sqrt(k / m_eff)
    return 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta)


def lightest_pair_mass(mass):
    a, b = np.sort(mass)[:2]
    return a * b / (a + b)


@pytest.mark.parametrize("restitution", [0.3, 0.7, 1.0])
def test_hooke_step_is_safety_times_the_damped_limit(restitution):
    rng = np.random.default_rng(2)
    mass = rng.uniform(0.5e-5, 3e-5, 20)
    radius = rng.uniform(0.7e-3, 1.3e-3, 20)
    p = hooke_params(1500.0, restitution, 0.5)
    expected = crit_formula(1500.0, lightest_pair_mass(mass), damping_ratio(restitution))
    ts = choose_time_step(LAW_HOOKE, p, radius, np.zeros(20), mass)
    assert ts.critical == pytest.approx(expected, rel=1e-12)
    assert ts.dt == pytest.approx(0.1 * expected, rel=1e-12) and ts.fraction == pytest.approx(0.1)
    ts2 = choose_time_step(LAW_HOOKE, p, radius, np.zeros(20), mass, safety=0.03)
    assert ts2.dt == pytest.approx(0.03 * expected, rel=1e-12)
    assert critical_time_step(LAW_HOOKE, p, radius, np.zeros(20), mass).critical == ts.critical
    if restitution < 1.0:                            # damping lowers the limit below 2/ω
        assert ts.critical < 2.0 / math.sqrt(1500.0 / lightest_pair_mass(mass))


def _every_contacts_limit(p, radius, layer, mass):
    """The damped limit of every contact these elements can form, by brute force: zone A for
    every pair (k_A, the restitution's dashpot), zone B for every pair (R* = R_iR_j/(R_i+R_j),
    h = δ_i + δ_j, m* = m_im_j/(m_i+m_j)) and every element against a wall (R* = R_i,
    h = δ_i, m* = m_i), the dashpot the film's squeeze 6πηR*²/h or the restitution's."""
    limits = []
    n = len(radius)
    contacts = [(radius[i] * radius[j] / (radius[i] + radius[j]), layer[i] + layer[j],
                 mass[i] * mass[j] / (mass[i] + mass[j])) for i in range(n) for j in range(i + 1, n)]
    for r_star, h, m_star in contacts:
        limits.append(crit_formula(p.k_a, m_star, p.beta_core))
    contacts += [(radius[i], layer[i], mass[i]) for i in range(n)]
    for r_star, h, m_star in contacts:
        k_b = (p.alpha0 + p.alpha1) * p.cs * math.pi * r_star**2 / h
        if p.viscosity > 0.0:
            zeta = 6 * math.pi * p.viscosity * r_star**2 / h / (2 * math.sqrt(m_star * k_b))
        else:
            zeta = p.beta_paste
        limits.append(crit_formula(k_b, m_star, zeta))
    return min(limits)


@pytest.mark.parametrize("viscosity", [0.0, 30.0])
@pytest.mark.parametrize("spread", [1.2, 3.0])
def test_two_phase_step_is_the_limit_of_the_worst_contact(viscosity, spread):
    """dt_crit is the smallest damped limit over every contact the elements can form — zone A
    pairs, zone B pairs and zone B against a wall — checked by brute force for a narrow and a
    wide grading, a paste soft enough that zone A bounds the step and one so stiff or so
    viscous that zone B does."""
    rng = np.random.default_rng(7)
    radius = 1e-3 * rng.uniform(1.0, spread, 12)
    layer = 1e-4 * rng.uniform(0.8, 1.2, 12)
    mass = 2500.0 * 4 / 3 * math.pi * radius**3
    for cs in (20.0, 5e4):
        p = two_phase_params(500.0, cs, alpha0=1.2, alpha1=0.9, restitution=0.4,
                             viscosity=viscosity)
        ts = choose_time_step(LAW_TWO_PHASE, p, radius, layer, mass)
        assert ts.critical == pytest.approx(_every_contacts_limit(p, radius, layer, mass),
                                            rel=1e-12)
    soft = two_phase_params(500.0, 20.0, restitution=0.4)
    ts = choose_time_step(LAW_TWO_PHASE, soft, radius, layer, mass)
    assert ts.stiffness == 500.0            # zone A bounds it: k_A, the lightest pair
    assert ts.critical == pytest.approx(
        crit_formula(500.0, lightest_pair_mass(mass), damping_ratio(0.4)), rel=1e-12)


def test_viscous_step_is_not_bounded_by_the_largest_radius_with_the_smallest_mass():
    """The film's squeeze dashpot per unit mass, c/m* ∝ R*²/(h·m*), is largest for the
    smallest elements, not for the largest radius paired with the smallest mass: for mix A's
    grading (1.4–1.7 mm) that mixed bound was 1.47× too small a step."""
    radius = np.array([0.70e-3, 0.85e-3, 0.78e-3])
    layer = np.full(3, 1.088e-4)
    mass = 4696.0 * 4 / 3 * math.pi * radius**3
    p = two_phase_params(2.2e4, 37.0, alpha0=1000.0, alpha1=50.0, viscosity=50.0)
    ts = choose_time_step(LAW_TWO_PHASE, p, radius, layer, mass)
    assert ts.critical == pytest.approx(_every_contacts_limit(p, radius, layer, mass), rel=1e-12)
    r_max, m_min = radius.max(), mass.min()
    k_mixed = (1000.0 + 50.0) * 37.0 * math.pi * r_max**2 / layer[0]
    c_mixed = 6 * math.pi * 50.0 * r_max**2 / layer[0]
    mixed = crit_formula(k_mixed, m_min, c_mixed / (2 * math.sqrt(m_min * k_mixed)))
    assert ts.critical > 1.4 * mixed


def test_requested_step_above_the_limit_is_refused_unless_forced():
    p = hooke_params(1000.0, 0.3, 0.5)
    radius, layer, mass = np.full(2, R), np.zeros(2), np.full(2, M)
    crit = crit_formula(1000.0, M / 2, damping_ratio(0.3))
    ok = choose_time_step(LAW_HOOKE, p, radius, layer, mass, requested=0.5 * crit)
    assert ok.dt == 0.5 * crit and ok.fraction == pytest.approx(0.5)
    with pytest.raises(SimulationError) as err:
        choose_time_step(LAW_HOOKE, p, radius, layer, mass, requested=1.2 * crit)
    msg = str(err.value)
    assert "stable limit" in msg and f"{crit:.3e}" in msg and "force_time_step" in msg
    forced = choose_time_step(LAW_HOOKE, p, radius, layer, mass, requested=3 * crit, force=True)
    assert forced.dt == 3 * crit and forced.fraction == pytest.approx(3.0)
    with pytest.raises(SimulationError, match="> 0"):
        choose_time_step(LAW_HOOKE, p, radius, layer, mass, requested=0.0)


def _zone_b_pair(dim, frac, steps=3000):
    """Two grains resting in zone B at the equilibrium S_n = h·F_B0/(F_B0 + F_B1), nudged, with
    the paste so stiff that zone B sets the step (k_B ≫ k_A); no gravity, no walls. Runs at
    ``frac`` times this pair's limit from the closed form and returns the largest |S_n − S_eq|
    over the run, or the SimulationError."""
    d = 1e-4
    h, r_star = 2 * d, R / 2
    cs = 2000.0
    p = two_phase_params(1.0, cs, alpha0=1.0, alpha1=2.0, restitution=0.6, mu_roll=0.0)
    fb0, fb1 = cs * math.pi * r_star**2, 2 * cs * math.pi * r_star**2
    s_eq = h * fb0 / (fb0 + fb1)
    pos = np.zeros((2, dim))
    pos[1, 0] = 2 * R + s_eq
    vel = np.zeros((2, dim))
    vel[0, 0], vel[1, 0] = 1e-4, -1e-4
    st = make_state(pos, R, layer=d, mass=M, velocity=vel)
    limit = crit_formula((fb0 + fb1) / h, M / 2, damping_ratio(0.6))
    assert choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass).critical <= limit * (1 + 1e-12)
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass, requested=frac * limit, force=True)
    sim = Simulation(st, WallSet(dim), LAW_TWO_PHASE, p, ts, gravity=(0.0,) * dim)
    amp = []
    sim.attach(lambda s: amp.append(abs(s.position[1, 0] - s.position[0, 0] - 2 * R - s_eq)), every_steps=10)
    try:
        sim.run(steps=steps)
    except SimulationError as e:
        return e, s_eq
    return max(amp), s_eq


@pytest.mark.parametrize("dim", [2, 3])
def test_the_formula_is_the_engines_stability_limit(dim):
    amp, s_eq = _zone_b_pair(dim, 0.95)
    assert not isinstance(amp, Exception), amp
    assert amp < 0.5 * s_eq                   # bounded (and damped) oscillation inside zone B
    err, _ = _zone_b_pair(dim, 1.05)
    assert isinstance(err, SimulationError) and "unstable" in str(err)


def test_step_respects_the_stiffer_wall_contact():
    """Against a wall R* = R_i and h = δ_i (PHYSICS §3), so a wall's zone-B stiffness is
    (α0 + α1)·Cs·πR²/δ — 8× a pair's (R* = R/2, h = 2δ) — with m* = m instead of m/2: the wall
    contact's limit is half the pair's. When zone B sets the step, dt_crit must be the wall's;
    a grain resting on a floor in zone B at 0.9·dt_crit must stay put."""
    d, cs = 1e-4, 200.0
    p = two_phase_params(1.0, cs, restitution=0.9, mu_roll=0.0)
    fb_wall = cs * math.pi * R**2
    k_b_wall = 2 * fb_wall / d
    wall_limit = crit_formula(k_b_wall, M, damping_ratio(0.9))
    s_eq = d * (fb_wall - M * 9.81) / (2 * fb_wall)          # zone B: F_B0 − (F_B0+F_B1)s/δ = mg
    st = make_state([[0.0, R + s_eq]], R, layer=d, mass=M, velocity=[[0.0, 1e-5]])
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass)
    assert ts.critical <= wall_limit * (1 + 1e-12), (ts.critical, wall_limit)
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass, requested=0.9 * ts.critical)
    sim = Simulation(st, WallSet(2).add("floor", Plane((0.0, 0.0), (0.0, 1.0))), LAW_TWO_PHASE, p, ts,
                     gravity=(0.0, -9.81))
    sim.run(steps=2000)
    assert st.position[0, 1] - R == pytest.approx(s_eq, abs=0.05 * d)


def test_step_respects_the_viscous_paste_damping():
    """With a plastic viscosity the zones B and C dashpot is c = 6πηR*²/h, a damping ratio
    ζ = c/(2√(m* k_B)) that can far exceed the restitution's; the damped limit
    (2/ω)(√(1+ζ²) − ζ) ≈ 2m*/c must bound the step too (PHYSICS §5: 'the chosen dt must respect
    the damped limit'). A pair in zone B at 0.9·dt_crit must not blow up."""
    d, eta, cs = 1e-4, 10.0, 20.0
    h, r_star, m_eff = 2 * d, R / 2, M / 2
    p = two_phase_params(1000.0, cs, viscosity=eta, mu_roll=0.0)
    c = 6 * math.pi * eta * r_star**2 / h
    k_b = 2 * cs * math.pi * r_star**2 / h
    zeta_v = c / (2 * math.sqrt(m_eff * k_b))
    viscous_limit = crit_formula(k_b, m_eff, zeta_v)
    st = make_state([[0.0, 0.0], [2 * R + 0.5 * h, 0.0]], R, layer=d, mass=M,
                    velocity=[[1e-3, 0.0], [-1e-3, 0.0]])
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass)
    assert ts.critical <= viscous_limit * (1 + 1e-12), (ts.critical, viscous_limit)
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass, requested=0.9 * ts.critical)
    sim = Simulation(st, WallSet(2), LAW_TWO_PHASE, p, ts, gravity=(0.0, 0.0))
    gap, v_rel = [], []
    sim.attach(lambda s: (gap.append(s.position[1, 0] - s.position[0, 0] - 2 * R),
                          v_rel.append(s.velocity[1, 0] - s.velocity[0, 0])), every_steps=1)
    ke0 = st.kinetic_energy()
    sim.run(steps=2000)
    v_rel, gap = np.array(v_rel), np.array(gap)
    # stable: the approach speed decays step by step without changing sign (a step above the
    # damped limit makes the dashpot overshoot: the sign alternates and |v| grows)
    assert np.all(np.isfinite(v_rel)) and np.all(v_rel[:20] < 0)
    assert np.all(np.diff(np.abs(v_rel[:20])) < 0)
    # and it is the squeeze film that damps: |v| ~ exp(−c·t/m*), below 10⁻³ of the start
    # after 10 m*/c (e⁻¹⁰ = 5·10⁻⁵; the restitution's dashpot alone would take ~400× longer)
    k = int(math.ceil(10 * m_eff / c / ts.dt))
    assert abs(v_rel[k]) < 1e-3 * abs(v_rel[0])
    assert np.all((gap > 0) & (gap < h))                   # the pair stays in zone B
    assert st.kinetic_energy() < 1e-6 * ke0


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("law", [LAW_HOOKE, LAW_TWO_PHASE])
def test_forced_unstable_step_stops_with_a_message(dim, law):
    """3× the critical step on a head-on collision: the run must stop with 'unstable' (NaN,
    overlap or energy guard) instead of returning garbage."""
    p = hooke_params(1000.0, 0.3, 0.5) if law == LAW_HOOKE else two_phase_params(1000.0, 20.0)
    pos = np.zeros((2, dim))
    pos[1, 0] = 2.3 * R
    vel = np.zeros((2, dim))
    vel[0, 0], vel[1, 0] = 0.05, -0.05
    st = make_state(pos, R, layer=0.0 if law == LAW_HOOKE else 1e-4, mass=M, velocity=vel)
    crit = choose_time_step(law, p, st.radius, st.layer, st.mass).critical
    ts = choose_time_step(law, p, st.radius, st.layer, st.mass, requested=3 * crit, force=True)
    sim = Simulation(st, WallSet(dim), law, p, ts, gravity=(0.0,) * dim)
    with pytest.raises(SimulationError, match="unstable") as err:
        sim.run(steps=4000)
    assert "step" in str(err.value)


def _pair_sim(dim, gap, speed, **kw):
    p = hooke_params(1000.0, 0.3, 0.5)
    pos = np.zeros((2, dim))
    pos[1, 0] = 2 * R + gap
    vel = np.zeros((2, dim))
    vel[1, 0] = -speed
    st = make_state(pos, R, mass=M, velocity=vel)
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    return st, Simulation(st, WallSet(dim), LAW_HOOKE, p, ts, gravity=(0.0,) * dim, **kw)


def test_overlap_guard_names_both_elements():
    """A grain driven into another far beyond what the stiffness allows: the overlap guard stops
    the run naming the pair."""
    st, sim = _pair_sim(3, 1e-5, 20.0, max_overlap_fraction=0.1)
    with pytest.raises(SimulationError, match="unstable: core overlap") as err:
        sim.run(steps=500)
    msg = str(err.value)
    assert "element 0 with element 1" in msg and "0.1 of the radius" in msg and "at step" in msg


def test_overlap_guard_names_the_wall():
    p = hooke_params(1000.0, 0.3, 0.5)
    st = make_state([[0.0, 0.0, 1.2 * R], [0.01, 0.0, R + 1e-5]], R, mass=M, velocity=[[0, 0, 0], [0, 0, -20.0]])
    walls = WallSet(3).add("floor", Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_HOOKE, p, ts, gravity=(0.0, 0.0, -9.81))
    with pytest.raises(SimulationError, match="core overlap") as err:
        sim.run(steps=500)
    assert "element 1 with wall 'floor'" in str(err.value)


def test_nan_guard():
    st, sim = _pair_sim(2, 1e-4, 0.01)
    st.velocity[1, 1] = np.nan
    with pytest.raises(SimulationError, match="unstable: a position or velocity became NaN"):
        sim.run(steps=10)


def test_energy_guard_names_the_fastest_element():
    """Kinetic energy appearing from nowhere (here: injected behind the engine's back) beyond
    twice what the system can release stops the run."""
    st, sim = _pair_sim(2, 1e-3, 0.01)
    st.velocity[0, 0] = 1.0                     # 10⁴× the initial kinetic energy
    with pytest.raises(SimulationError, match="unstable: kinetic energy") as err:
        sim.run(steps=10)
    assert "fastest element 0" in str(err.value)


@pytest.mark.parametrize("dim", [2, 3])
def test_energy_guard_counts_the_energy_stored_in_initial_overlaps(dim):
    """No false alarm: two grains released at rest from a 1 % core overlap, no gravity, simply
    fly apart with the elastic energy ½kδ² the overlap stored (e = 1 here, so all of it). The
    guard must count that energy as releasable (today it allows only the initial kinetic energy
    plus M·g·span, both 0 here, and stops this stable run as 'unstable')."""
    k, delta = 1000.0, 0.01 * R
    p = hooke_params(k, 1.0, 0.5)
    pos = np.zeros((2, dim))
    pos[1, 0] = 2 * R - delta
    st = make_state(pos, R, mass=M)
    ts = choose_time_step(LAW_HOOKE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, WallSet(dim), LAW_HOOKE, p, ts, gravity=(0.0,) * dim)
    sim.run(steps=200)
    assert st.position[1, 0] - st.position[0, 0] > 2 * R
    # Verlet's energy error at the default step (ω·dt ≈ 0.2): ~(ω dt)²/8 = 0.5 %
    assert st.kinetic_energy() == pytest.approx(0.5 * k * delta**2, rel=0.02)
