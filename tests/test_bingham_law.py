"""The yield-stress (Bingham) two-phase law against closed forms (contact.bingham).

A paste contact yields at F_y = α_y·Cs·A whatever its normal load (a Coulomb contact would
yield at μ·F_n); once sliding, the tangential force is F_y + c_t·v_t (Bingham) with
c_t = η·A/h; the cores add friction only on the load they carry; the stored tangential force
is continuous when a contact changes zone. Expectations are elementary mechanics.
"""

import math

import numpy as np
import pytest

from scc_dem.contact import LAW_BINGHAM, LAW_TWO_PHASE, two_phase_params
from scc_dem.contact.bingham import (bingham_interaction, bingham_static_limit, bingham_tangential,
                                     paste_area)
from scc_dem.engine import Simulation, make_state
from scc_dem.engine.timestep import choose_time_step
from scc_dem.walls import Plane, WallSet

G = 9.81
R = 1.0e-3        # m, core radius
DELTA = 1.0e-4    # m, paste layer
M = 1.0e-5        # kg
CS = 10.0         # Pa
KA = 2000.0       # N/m
T2D = 4.0 / 3.0 * R   # m, disc thickness in 2D


def wall_area(dim):
    """A against a wall: πR² (3D), πR²·t/(2R) (2D)."""
    return math.pi * R * R * (1.0 if dim == 3 else T2D / (2.0 * R))


def params(dim, f_b0, f_y, eta=0.0, alpha1=1.0, mu_core=0.7):
    a = wall_area(dim)
    return two_phase_params(k_a=KA, cs=CS, alpha0=f_b0 / (CS * a), alpha1=alpha1, viscosity=eta,
                            mu_core=mu_core, mu_paste=0.5, mu_wall=mu_core, mu_roll=0.1,
                            tangential_damping=False, alpha_yield=f_y / (CS * a),
                            thickness_2d=T2D if dim == 2 else 0.0)


def test_paste_area_is_pi_r_star_squared_in_3d_and_thickness_consistent_in_2d():
    p3 = two_phase_params(k_a=KA, cs=CS)
    p2 = two_phase_params(k_a=KA, cs=CS, thickness_2d=T2D)
    r_star = 0.5 * R
    assert paste_area.py_func(p3, r_star, 2 * R) == pytest.approx(math.pi * r_star**2, rel=1e-14)
    assert paste_area.py_func(p2, r_star, 2 * R) == pytest.approx(math.pi * r_star**2 * T2D / (2 * R),
                                                                  rel=1e-14)


def test_paste_contact_yields_at_the_paste_stress_whatever_the_normal_load():
    """Zone B and C: the cap is F_y at every S_n; zone A adds μ·k_A·(−S_n) (the cores share);
    R* = R, the wall-like contact the parameters are scaled for."""
    f_y = 3.0e-5
    p = params(3, f_b0=1e-3, f_y=f_y, mu_core=0.7)
    h = 2 * DELTA
    for s_n in (0.01 * h, 0.3 * h, 0.7 * h, 0.99 * h, 1.2 * h):
        assert bingham_static_limit(p, s_n, h, R, 2 * R) == pytest.approx(f_y, rel=1e-12)
    for overlap in (1e-7, 1e-6, 1e-5):
        assert bingham_static_limit(p, -overlap, h, R, 2 * R) == pytest.approx(
            f_y + 0.7 * KA * overlap, rel=1e-12)


def test_stored_force_is_capped_then_kept_across_a_zone_change():
    """F_e grows by k_t·v_t·dt, stops at the cap, and keeps its value when the stiffness
    jumps (zone A → B): the incremental form has no force jump."""
    kt, cap, dt = 100.0, 1e-4, 1e-5
    e = (0.0, 0.0, 0.0)
    for _ in range(30):
        out = bingham_tangential(dt, kt, cap, 0.0, 0.0, 0.0, 1.0, 0.001, 0.0, 0.0, *e)
        e = out[3:]
    assert e[0] == pytest.approx(-30 * kt * 0.001 * dt)          # 3·10⁻⁵ N, below the cap
    out = bingham_tangential(dt, 1e4 * kt, cap, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, *e)
    assert out[3] == e[0]                                        # stiffness ×10⁴, v_t = 0: same force
    for _ in range(300):
        out = bingham_tangential(dt, kt, cap, 0.0, 0.0, 0.0, 1.0, 0.01, 0.0, 0.0, *out[3:])
    assert math.hypot(*out[3:]) == pytest.approx(cap, rel=1e-12)  # capped
    # the contact normal turns by 30°: the stored force turns into the new contact plane with
    # its magnitude kept
    n = (math.sin(math.pi / 6), 0.0, math.cos(math.pi / 6))
    out2 = bingham_tangential(dt, kt, cap, 0.0, *n, 0.0, 0.0, 0.0, *out[3:])
    assert abs(np.dot(out2[3:], n)) < 1e-18
    assert math.hypot(*out2[3:]) == pytest.approx(cap, rel=1e-12)


def test_viscous_term_is_eta_area_over_h():
    p = params(3, f_b0=1e-3, f_y=1e-5, eta=2.0)
    h = 2 * DELTA
    a = math.pi * (0.5 * R) ** 2
    out = bingham_interaction.py_func(p, 0.5 * h, h, 0.5 * R, a, M / 2, 0.0, 2, False)
    assert out[3] == pytest.approx(2.0 * a / h, rel=1e-12)


def grain_on_a_floor(dim, theta, g, p, t_end):
    """A grain at rest in zone B on a floor, gravity tilted by θ (magnitude g), rotation locked
    (a free grain rolls): returns the downhill positions and velocities every 0.5 ms."""
    h = DELTA
    n_load = M * g * math.cos(theta)
    a = wall_area(dim)
    f_b0, f_b1 = p.alpha0 * CS * a, p.alpha1 * CS * a
    s_rest = (f_b0 - n_load) * h / (f_b0 + f_b1)        # zone B: F(S_n) = N
    assert 0.0 < s_rest < h
    pos = [(0.0, R + s_rest)] if dim == 2 else [(0.0, 0.0, R + s_rest)]
    st = make_state(pos, R, DELTA, mass=M)
    st.inertia[:] = 1e9 * st.inertia
    gravity = ((g * math.sin(theta), -g * math.cos(theta)) if dim == 2
               else (g * math.sin(theta), 0.0, -g * math.cos(theta)))
    walls = WallSet(dim).add("floor", Plane((0.0,) * dim, (0.0,) * (dim - 1) + (1.0,)))
    ts = choose_time_step(LAW_BINGHAM, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_BINGHAM, p, ts, gravity=gravity)
    rows = []
    sim.attach(lambda s: rows.append((s.time, s.position[0][0], s.velocity[0][0],
                                      s.position[0][-1])), every_s=5e-4)
    sim.run(until=t_end)
    rows = np.array(rows)
    assert np.abs(rows[:, 3] - (R + s_rest)).max() < 0.05 * h     # it stays on the floor, zone B
    return rows


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("g", [G, 4 * G])
def test_grain_sticks_below_and_slides_above_the_yield_force_at_any_normal_load(dim, g):
    """The downhill pull T = m·g·sinθ against F_y, at two normal loads (g and 4g): it sticks
    at T = 0.8 F_y and slides at T = 1.25 F_y in both — a Coulomb contact would hold a pull
    that grows with the load."""
    f_y = 0.3 * M * G
    p = params(dim, f_b0=6 * M * 4 * G, f_y=f_y, eta=0.05)
    for ratio, slides in ((0.8, False), (1.25, True)):
        theta = math.asin(ratio * f_y / (M * g))
        rows = grain_on_a_floor(dim, theta, g, p, t_end=0.03)
        moved = rows[-1, 1] - rows[0, 1]
        if slides:
            assert moved > 1e-4, (ratio, moved)
        else:
            # it only oscillates about the spring's stretch T/k_t (×2.5 for the overshoot of the
            # sudden release), never further
            k_t = p.kt_ratio * (p.alpha0 + p.alpha1) * CS * wall_area(dim) / DELTA
            creep = np.abs(rows[:, 1] - rows[0, 1]).max()
            assert creep < 2.5 * M * g * math.sin(theta) / k_t, (ratio, creep)


@pytest.mark.parametrize("dim", [2, 3])
def test_sliding_grain_reaches_the_bingham_speed(dim):
    """Above the yield the grain slides at v = (T − F_y)/c_t, c_t = η·A/h (terminal velocity of
    a Bingham film), reached with the time constant m/c_t."""
    eta = 0.08
    a = wall_area(dim)
    c_t = eta * a / DELTA
    f_y = 0.3 * M * G
    p = params(dim, f_b0=6 * M * G, f_y=f_y, eta=eta)
    theta = math.asin(2.0 * f_y / (M * G))
    t_end = 12 * M / c_t
    rows = grain_on_a_floor(dim, theta, G, p, t_end=t_end)
    v_expected = (M * G * math.sin(theta) - f_y) / c_t
    assert rows[-1, 2] == pytest.approx(v_expected, rel=0.01)


def test_coulomb_law_would_hold_the_same_pull_under_a_larger_load():
    """Contrast: the paper's law (μ|F_n| on paste contacts) at T = 1.25·F_y(Bingham) holds the
    grain under 4g and lets it go under g only if μ·N < T — here μ·N(4g) ≫ T, so it sticks."""
    f_y = 0.3 * M * G
    p = params(3, f_b0=6 * M * 4 * G, f_y=f_y, eta=0.05)
    theta = math.asin(1.25 * f_y / (M * 4 * G))
    h = DELTA
    n_load = M * 4 * G * math.cos(theta)
    a = wall_area(3)
    s_rest = (p.alpha0 * CS * a - n_load) * h / ((p.alpha0 + p.alpha1) * CS * a)
    st = make_state([(0.0, 0.0, R + s_rest)], R, DELTA, mass=M)
    st.inertia[:] = 1e9 * st.inertia
    walls = WallSet(3).add("floor", Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
    ts = choose_time_step(LAW_TWO_PHASE, p, st.radius, st.layer, st.mass)
    sim = Simulation(st, walls, LAW_TWO_PHASE, p, ts,
                     gravity=(4 * G * math.sin(theta), 0.0, -4 * G * math.cos(theta)))
    x0 = st.position[0, 0]
    sim.run(until=0.03)
    assert abs(st.position[0, 0] - x0) < 1e-6


def test_a_wall_contact_has_its_own_share_of_the_yield_and_the_pull():
    """paste.wall_yield_share and wall_cohesion_share scale F_y and the bridge's pull on a
    wall contact, not between grains: the cap at a wall is s_y·F_y in zone B, and in zone C
    (the stretched bridge, attractive) the wall's normal force is s_c times the grains'."""
    f_y = 3.0e-5
    base = params(3, f_b0=1e-3, f_y=f_y)
    p = base._replace(wall_yield_share=0.25, wall_cohesion_share=0.0)
    h = 2 * DELTA
    a = wall_area(3)
    for wall in (False, True):
        out = bingham_interaction.py_func(p, 0.5 * h, h, R, a, M, 0.0, 2, wall)
        assert out[2] == pytest.approx(f_y * (0.25 if wall else 1.0), rel=1e-12)   # F_cap
    s_c = 1.2 * h                                   # beyond the layers: the bridge pulls
    grains = bingham_interaction.py_func(base, s_c, h, R, a, M, 0.0, 2, True)[0]
    assert grains < 0.0                             # share 1: the wall pulls as a grain does
    assert bingham_interaction.py_func(p, s_c, h, R, a, M, 0.0, 2, False)[0] == grains
    assert bingham_interaction.py_func(p, s_c, h, R, a, M, 0.0, 2, True)[0] == 0.0


@pytest.mark.parametrize("dim", [2, 3])
def test_a_grain_slides_off_a_wall_that_lets_the_paste_slip(dim):
    """The pull 0.8·F_y that a floor holds (the test above) moves the grain once the floor's
    yield share is 0.5 (its cap 0.5·F_y)."""
    f_y = 0.3 * M * G
    p = params(dim, f_b0=6 * M * 4 * G, f_y=f_y, eta=0.05)._replace(wall_yield_share=0.5)
    theta = math.asin(0.8 * f_y / (M * G))
    rows = grain_on_a_floor(dim, theta, G, p, t_end=0.03)
    assert rows[-1, 1] - rows[0, 1] > 1e-4


def test_a_slipping_wall_keeps_the_films_drag_and_sheds_the_dashpot():
    """wall_yield_share scales, off the cores, the contact's tangential dashpot with F_y (it
    damps the spring capped at F_y); the film's viscous drag η·A/h stays (the paste slides
    over a viscous layer); between grains, and where the cores touch, nothing changes."""
    base = params(3, f_b0=1e-3, f_y=3.0e-5, eta=0.05)._replace(tangential_damping=True)
    h = 2 * DELTA
    a = wall_area(3)

    def c_t(p, s_n, wall):
        return bingham_interaction.py_func(p, s_n, h, R, a, M, 0.0, 2, wall)[3]

    film = 0.05 * a / h
    full = c_t(base, 0.5 * h, True)            # zone B against a wall, share 1
    dashpot = full - film
    assert dashpot > 0.0
    half, none = base._replace(wall_yield_share=0.5), base._replace(wall_yield_share=0.0)
    assert c_t(half, 0.5 * h, True) == pytest.approx(film + 0.5 * dashpot, rel=1e-12)
    assert c_t(none, 0.5 * h, True) == pytest.approx(film, rel=1e-12)
    assert c_t(none, 0.5 * h, False) == full       # between grains: unchanged
    overlap = -1e-7                                # zone A: the cores touch, all stays
    assert c_t(none, overlap, True) == c_t(base, overlap, True)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_wetter_slip_layer_lets_the_grain_slide_faster_on_the_wall(dim):
    """paste.wall_film_share s scales a wall contact's film drag: on a floor that lets the
    paste slip (yield share 0, so the cap and the tangential dashpot are gone) a pulled grain
    slides at the Navier slip speed v = T/(s·η·A/h), not T/(η·A/h)."""
    eta, share = 0.4, 0.25
    a = wall_area(dim)
    p = params(dim, f_b0=6 * M * G, f_y=0.3 * M * G, eta=eta)._replace(
        wall_yield_share=0.0, wall_film_share=share)
    c_t = share * eta * a / DELTA
    theta = math.radians(10.0)
    rows = grain_on_a_floor(dim, theta, G, p, t_end=12 * M / c_t)
    assert rows[-1, 2] == pytest.approx(M * G * math.sin(theta) / c_t, rel=0.01)


def test_the_wall_film_share_scales_only_a_wall_contacts_film_drag():
    """c_t at a wall = s·η·A/h + the dashpot's share; between grains, and the normal force,
    unchanged."""
    base = params(3, f_b0=1e-3, f_y=3.0e-5, eta=0.05)._replace(tangential_damping=True)
    p = base._replace(wall_film_share=0.3)
    h = 2 * DELTA
    a = wall_area(3)
    film = 0.05 * a / h
    for s_n in (0.5 * h, 1.2 * h):                   # zone B, zone C
        full = bingham_interaction.py_func(base, s_n, h, R, a, M, 1e-3, 2, True)
        wet = bingham_interaction.py_func(p, s_n, h, R, a, M, 1e-3, 2, True)
        assert wet[3] == pytest.approx(full[3] - 0.7 * film, rel=1e-12)
        assert wet[0] == full[0]                     # the normal force (squeeze film) stays
        grains = bingham_interaction.py_func(p, s_n, h, R, a, M, 1e-3, 2, False)
        assert grains == bingham_interaction.py_func(base, s_n, h, R, a, M, 1e-3, 2, False)
