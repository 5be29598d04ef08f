"""Measurements on synthetic deposits of known shape, histories and references."""

import math

import numpy as np
import pytest

from scc_dem import measure as M
from scc_dem import references as REF

R = 0.002  # outer radius of the synthetic grains, m
D = 2 * R


def cone_3d(base=0.2, height=0.1, r=R):
    """Grains on a cubic lattice filling a cone of base diameter ``base`` and ``height``
    standing on z = 0 (each grain's centre level inside the cone by one radius)."""
    g = np.arange(-base / 2, base / 2 + 1e-12, 2 * r)
    x, y = np.meshgrid(g, g, indexing="ij")
    layers = []
    for z in np.arange(r, height, 2 * r):
        sel = np.hypot(x, y) + r <= (base / 2) * (1 - z / height) + 1e-12
        layers.append(np.c_[x[sel], y[sel], np.full(sel.sum(), z)])
    return np.vstack(layers)


def disc_3d(diameter=0.3, layers=3, r=R):
    g = np.arange(-diameter / 2 + r, diameter / 2, 2 * r)
    x, y = np.meshgrid(g, g, indexing="ij")
    sel = np.hypot(x, y) + r <= diameter / 2 + 1e-12
    return np.vstack([np.c_[x[sel], y[sel], np.full(sel.sum(), r + 2 * r * k)] for k in range(layers)])


def strip_2d(width=0.3, height=0.02, r=R, x0=0.0):
    xs = np.arange(x0 - width / 2 + r, x0 + width / 2 - r + 1e-12, 2 * r)
    zs = np.arange(r, height - r + 1e-12, 2 * r)
    x, z = np.meshgrid(xs, zs, indexing="ij")
    return np.c_[x.ravel(), z.ravel()]


def ridge_2d(half_width=0.15, height=0.06, r=R):
    """Triangular ridge h(x) = height (1 − |x|/half_width) filled with discs."""
    xs = np.arange(-half_width + r, half_width, 2 * r)
    pts = []
    for x in xs:
        top = height * (1 - abs(x) / half_width)
        zs = np.arange(r, top - r + 1e-12, 2 * r)
        pts.extend((x, z) for z in zs)
    return np.array(pts)


# ------------------------------------------------------------------ deposit geometry
def test_cone_spread_height_and_profile():
    p = cone_3d()
    dx, dy = M.spread_extents(p, R, 3)
    assert dx == pytest.approx(0.2, abs=2 * D) and dy == pytest.approx(dx)
    assert M.spread_diameter(p, R, 3) == pytest.approx(0.2, abs=2 * D)
    # a window of one cell reads the apex
    assert M.deposit_height(p, R, 3, window=D) == pytest.approx(0.1, abs=2 * D)
    r, h = M.height_profile(p, R, 3)
    inside = r < 0.09
    np.testing.assert_allclose(h[inside], 0.1 * (1 - r[inside] / 0.1), atol=2.5 * D)
    assert np.all(np.diff(h[np.isfinite(h)]) <= 1e-12)  # a cone only falls outward


def test_flat_disc_spread_and_height():
    p = disc_3d(diameter=0.3, layers=3)
    assert M.spread_diameter(p, R, 3) == pytest.approx(0.3, abs=D)
    assert M.deposit_height(p, R, 3) == pytest.approx(3 * D, abs=1e-12)
    r, h = M.height_profile(p, R, 3)
    np.testing.assert_allclose(h[r < 0.13], 3 * D, atol=1e-12)
    assert r[-1] == pytest.approx(0.15, abs=2 * 2 * D)
    # the base plate level shifts the height
    lifted = p + [0, 0, 0.01]
    assert M.deposit_height(lifted, R, 3, base_level=0.01) == pytest.approx(3 * D)


def test_axis_extents_through_a_centre():
    p = disc_3d(diameter=0.3, layers=1)
    p = p[np.abs(p[:, 1]) <= 0.1]  # cut to 0.3 along x, 0.2 along y
    dx, dy = M.spread_extents(p, R, 3, centre=(0.0, 0.0))
    assert dx == pytest.approx(0.3, abs=D) and dy == pytest.approx(0.2 + D, abs=D)


def ellipse_3d(a=0.15, b=0.1, angle=0.0, r=R):
    """One layer of grains filling the ellipse of semi-axes a (along ``angle``) and b."""
    g = np.arange(-a, a + 1e-12, 2 * r)
    u, v = np.meshgrid(g, g, indexing="ij")
    sel = (u / (a - r)) ** 2 + (v / (b - r)) ** 2 <= 1.0 + 1e-9
    u, v = u[sel], v[sel]
    c, s = math.cos(angle), math.sin(angle)
    return np.c_[c * u - s * v, s * u + c * v, np.full(len(u), r)]


@pytest.mark.parametrize("angle", [0.0, 0.4, math.pi / 2, 2.3])
def test_en_diameters_of_an_ellipse_in_any_orientation(angle):
    """EN 12350-8: d1 the largest diameter (the major axis, 0.3 m, whatever its direction),
    d2 the one at right angles across its middle (the minor axis, 0.2 m); D their mean."""
    p = ellipse_3d(0.15, 0.1, angle)
    d = M.spread_diameters(p, R, 3)
    # to a grain or two: the lattice's longest pair is tilted ~6° off the major axis
    assert d.largest == pytest.approx(0.3, abs=D)
    assert d.perpendicular == pytest.approx(0.2, abs=2 * D)
    assert d.mean == pytest.approx(0.25, abs=1.5 * D)
    assert M.spread_diameter(p, R, 3) == d.mean
    turn = (d.angle - angle) % math.pi
    assert min(turn, math.pi - turn) < 0.15                 # d1 lies along the major axis
    again = M.spread_diameters(ellipse_3d(0.15, 0.1, 0.0), R, 3)   # the same in any turn
    assert (d.largest, d.perpendicular) == pytest.approx((again.largest, again.perpendicular),
                                                         rel=1e-9)
    assert d.largest >= d.perpendicular


def test_largest_diameter_is_the_largest_extent_not_a_sampled_width():
    """Two grains 0.3 m apart at 37.3°: d1 = 0.3 + 2R exactly (the two bounding elements'
    distance, not a width sampled every 1°), d2 = one grain across."""
    a = math.radians(37.3)
    p = np.array([[0.0, 0.0, R], [0.3 * math.cos(a), 0.3 * math.sin(a), R]])
    d = M.spread_diameters(p, R, 3, mask=np.ones(2, bool))
    assert d.largest == pytest.approx(0.3 + 2 * R, rel=1e-12)
    assert d.perpendicular == pytest.approx(2 * R, rel=1e-12)
    assert d.angle == pytest.approx(a, rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_largest_diameter_against_every_pair(seed):
    """Random grains of mixed sizes: d1 lies between the 1°-sampled width and the exact
    largest extent max |p_i − p_j| + r_i + r_j over all pairs (the hull prefilter loses no
    candidate), within 4·10⁻⁵ of the latter."""
    rng = np.random.default_rng(seed)
    n = 400
    p = np.c_[rng.normal(0, 0.1, n), rng.normal(0, 0.06, n), np.full(n, R)]
    r = rng.uniform(0.5 * R, 3 * R, n)
    h = p[:, :2]
    exact = (np.hypot(*(h[:, None, :] - h[None, :, :]).transpose(2, 0, 1))
             + r[:, None] + r[None, :]).max()
    d = M.spread_diameters(p, r, 3, mask=np.ones(n, bool))
    assert exact * (1 - 4e-5) <= d.largest <= exact * (1 + 1e-12)


def test_perpendicular_is_taken_across_the_middle_of_the_largest():
    """A 0.3 m pancake with a tongue reaching 0.25 m from its centre at 60°: d1 runs through
    the tongue (0.15 + 0.25 m); d2 crosses d1 at its middle, 0.05 m off the pancake's centre,
    where the pancake is 2·√(0.15² − 0.05²) wide — not the 0.3 m through the centre."""
    disc = disc_3d(diameter=0.3, layers=1)
    a = math.radians(60.0)
    s = np.arange(0.15, 0.25 - R + 1e-12, 2 * R)
    tongue = np.c_[s * math.cos(a), s * math.sin(a), np.full(len(s), R)]
    d = M.spread_diameters(np.vstack([disc, tongue]), R, 3)
    assert d.largest == pytest.approx(0.40, abs=D)
    assert d.angle == pytest.approx(a, abs=0.05)
    assert d.perpendicular == pytest.approx(2 * math.sqrt(0.15**2 - 0.05**2), abs=2 * D)


def test_2d_diameter_is_the_extent():
    p = strip_2d(width=0.3, height=0.02, x0=0.05)
    d = M.spread_diameters(p, R, 2)
    assert d.largest == pytest.approx(0.3) and d.perpendicular is None and d.mean == d.largest


def test_front_diameter_is_the_circle_about_the_axis_that_holds_the_deposit():
    """The front reaches a circle about the cone axis in any direction: an off-centre
    pancake, or a single tongue, sets it, while D does not see the axis at all."""
    p = disc_3d(diameter=0.3, layers=1) + [0.05, 0.0, 0.0]
    assert M.front_diameter(p, R, 3, (0.0, 0.0)) == pytest.approx(2 * (0.05 + 0.15), abs=D)
    assert M.front_diameter(p, R, 3) == pytest.approx(0.3, abs=D)       # about its own centre
    a = math.radians(135.0)
    s = np.arange(0.15, 0.24, 2 * R)
    tongue = np.c_[s * math.cos(a), s * math.sin(a), np.full(len(s), R)]
    q = np.vstack([disc_3d(diameter=0.3, layers=1), tongue])
    assert M.front_diameter(q, R, 3, (0.0, 0.0)) == pytest.approx(2 * (s[-1] + R), rel=1e-9)
    assert M.front_diameter(strip_2d(0.3, x0=0.05), R, 2, (0.0,)) == pytest.approx(0.4)


def test_stray_grains_do_not_change_the_spread_3d():
    p = cone_3d()
    base = M.spread_diameter(p, R, 3)
    strays = np.array([[0.2, 0.0, R], [0.0, -0.3, R], [0.25, 0.25, R], [-0.16, 0.0, 0.05]])
    q = np.vstack([p, strays])
    mask = M.deposit_mask(q, R, 3)
    assert mask.sum() == len(p) and not mask[len(p):].any()
    assert M.spread_diameter(q, R, 3) == pytest.approx(base)
    # a grain touching the edge belongs to the deposit and widens it
    touching = np.vstack([p, [[0.1 + R, 0.0, R]]])
    assert M.deposit_mask(touching, R, 3).all()
    assert M.spread_extents(touching, R, 3, centre=(0, 0))[0] > M.spread_extents(p, R, 3, centre=(0, 0))[0]


def test_largest_group_is_the_deposit():
    big, small = disc_3d(0.2, 1), disc_3d(0.1, 1) + [0.5, 0, 0]
    q = np.vstack([small, big])
    mask = M.deposit_mask(q, R, 3)
    assert mask.sum() == len(big) and mask[len(small):].all()


def test_strip_2d_and_strays():
    p = strip_2d(width=0.3, height=0.02, x0=0.05)
    assert M.spread_diameter(p, R, 2) == pytest.approx(0.3)
    assert M.deposit_height(p, R, 2) == pytest.approx(0.02)
    x, h = M.height_profile(p, R, 2)
    assert x.min() >= -0.15 - 2 * D and x.max() <= 0.15 + 2 * D  # relative to the centre x = 0.05
    np.testing.assert_allclose(h, 0.02)
    q = np.vstack([p, [[0.05 + 0.15 + 3 * D, R], [-0.4, R]]])  # beyond a 2-diameter gap
    assert M.deposit_mask(q, R, 2).sum() == len(p)
    assert M.spread_diameter(q, R, 2) == pytest.approx(0.3)
    near = np.vstack([p, [[0.05 + 0.15 + R + 1.5 * D, R]]])  # 1.5 diameters of gap: still the deposit
    assert M.spread_diameter(near, R, 2) == pytest.approx(0.3 + 1.5 * D + D)


def test_ridge_2d_profile_and_height():
    p = ridge_2d(half_width=0.15, height=0.06)
    footprint = 0.3 * (1 - D / 0.06) + D  # centres where the ridge holds one grain, plus their radii
    assert M.spread_diameter(p, R, 2) == pytest.approx(footprint, abs=D)
    x, h = M.height_profile(p, R, 2, centre=(0.0,), bin_width=D)
    np.testing.assert_allclose(h, np.maximum(0.06 * (1 - np.abs(x) / 0.15), 0), atol=1.5 * D)
    # the median over the central window of a ridge is below the crest, by about the slope × window/2
    height = M.deposit_height(p, R, 2, centre=(0.0,), window=4 * D, cell=D)
    assert 0.06 - 4 * D * 0.06 / 0.15 - D <= height <= 0.06


def test_perched_grain_does_not_raise_the_height():
    p = strip_2d(width=0.3, height=0.02)
    q = np.vstack([p, [[0.0, 0.02 + R]]])
    assert M.deposit_height(q, R, 2) == pytest.approx(0.02)


def test_tall_column_reads_its_top_not_its_middle():
    p = strip_2d(width=0.05, height=0.3)  # a cone-height column of grains
    assert M.deposit_height(p, R, 2) == pytest.approx(0.3)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="shape"):
        M.spread_diameter(np.zeros((3, 3)), R, 2)
    with pytest.raises(ValueError, match="dimension"):
        M.deposit_mask(np.zeros((3, 3)), R, 4)
    with pytest.raises(ValueError, match="centre"):
        M.deposit_height(disc_3d(), R, 3, centre=(0.0,))


# ----------------------------------------------------------- histories and monitors
def test_t500_interpolates_first_crossing():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    d = np.array([0.2, 0.3, 0.45, 0.55, 0.52])
    assert M.t500(t, d) == pytest.approx(2.5)
    assert M.t500(t, d, start_time=0.5) == pytest.approx(2.0)
    assert M.t500(t, d, threshold=0.6) is None
    assert M.t500(t, d, threshold=0.1) == 0.0


def test_t500_is_when_the_front_first_touches_the_circle_in_any_direction():
    """A pancake spreading as an ellipse, semi-axes a(t) = 0.1 + 0.1 t and b = 0.1 m: the
    front touches the 500 mm circle when a = 0.25 m (t = 1.5 s), long before the mean
    diameter D reaches 500 mm (it never does); a half-size cone's circle (250 mm) is reached
    when a = 0.125 m (t = 0.25 s)."""
    times = np.arange(0.0, 2.01, 0.05)
    fronts, means = [], []
    for t in times:
        p = ellipse_3d(0.1 + 0.1 * t, 0.1, angle=0.7)
        fronts.append(M.front_diameter(p, R, 3, (0.0, 0.0)))
        means.append(M.spread_diameter(p, R, 3))
    assert M.t500(times, fronts) == pytest.approx(1.5, abs=0.05)
    assert M.t500(times, means) is None
    assert M.t500(times, fronts, 0.25) == pytest.approx(0.25, abs=0.05)
    assert M.t500(times, fronts, start_time=0.5) == pytest.approx(1.0, abs=0.05)


def ke_for_speed(speed, mass):
    return 0.5 * mass * np.asarray(speed) ** 2


def test_flow_ceased_needs_the_full_hold():
    t = np.arange(0.0, 3.01, 0.1)
    speed = np.where(t < 1.0, 0.5, 0.001)
    speed[(t > 1.45) & (t < 1.55)] = 0.2  # one burst restarts the clock
    ke = ke_for_speed(speed, 4.0)
    assert M.flow_ceased(t, ke, 4.0, speed_threshold=0.01, hold=0.5) == pytest.approx(1.6)
    assert M.flow_ceased(t, ke, 4.0, speed_threshold=0.01, hold=0.3) == pytest.approx(1.0)
    assert M.flow_ceased(t, ke, 4.0, speed_threshold=0.01, hold=2.0) is None
    # rest before the lift is ignored with `after`
    quiet_start = ke_for_speed(np.where(t < 0.5, 0.0, np.where(t < 1.0, 0.5, 0.0)), 4.0)
    assert M.flow_ceased(t, quiet_start, 4.0, 0.01, 0.3) == 0.0
    assert M.flow_ceased(t, quiet_start, 4.0, 0.01, 0.3, after=0.5) == pytest.approx(1.0)


def test_flow_ceased_monitor_matches_the_batch_function():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 5.0, 0.05)
    speed = np.exp(-t) * (1 + 0.3 * rng.random(len(t)))
    ke = ke_for_speed(speed, 2.0)
    expected = M.flow_ceased(t, ke, 2.0, 0.05, 0.4)
    assert expected is not None
    mon = M.FlowCeasedMonitor(2.0, 0.05, 0.4)
    flags = [mon.update(ti, ki) for ti, ki in zip(t, ke)]
    first = flags.index(True)
    assert not any(flags[:first]) and all(flags[first:])
    assert mon.ceased_at == pytest.approx(expected)
    assert t[first] - mon.ceased_at == pytest.approx(0.4, abs=0.051)


def test_deposit_at_rest_tells_a_stopped_front_from_a_creeping_one():
    """A front decelerating to a stop, then only vibrating (±0.05 mm at 50 Hz): at rest from
    the stop on, once a whole hold (0.2 s) lies behind it — while a front creeping at
    3 mm/s (threshold 2 mm/s) is never at rest, and nothing before ``after`` counts."""
    t = np.arange(0.0, 3.0, 0.01)
    stop = 1.5
    radius = 0.30 - 0.05 * np.exp(-3.0 * np.minimum(t, stop))      # moving until t = 1.5
    radius = np.where(t < stop, radius, radius[t < stop][-1]) + 5e-5 * np.sin(2 * np.pi * 50 * t)
    height = np.full_like(t, 0.02)
    mon = M.DepositRestMonitor(2e-3, 0.2, after=0.5)
    flags = [mon.update(ti, 2 * ri, hi) for ti, ri, hi in zip(t, radius, height)]
    first = flags.index(True)
    assert not any(flags[:first]) and all(flags[first:])
    # speed at the stop 0.05·3·e^{-4.5} = 1.7 mm/s: at rest within a hold or two of it
    assert stop - 0.2 <= mon.ceased_at <= stop + 0.05 and t[first] - mon.ceased_at >= 0.2 - 1e-9
    creep = M.DepositRestMonitor(2e-3, 0.2)
    assert not any(creep.update(ti, 2 * (0.3 + 3e-3 * ti), 0.02) for ti in t)
    # a height that keeps sinking at 3 mm/s is flow too
    sink = M.DepositRestMonitor(2e-3, 0.2)
    assert not any(sink.update(ti, 0.6, 0.05 - 3e-3 * ti) for ti in t)
    # the front stands still but the deposit still spreads the other way (D at 6 mm/s)
    spread = M.DepositRestMonitor(2e-3, 0.2)
    assert not any(spread.update(ti, 0.62, 0.05, 0.5 + 6e-3 * ti) for ti in t)
    # its state round-trips mid-run and it goes on to the same answer
    half = M.DepositRestMonitor(2e-3, 0.2, after=0.5)
    for ti, ri, hi in zip(t[:140], radius[:140], height[:140]):
        half.update(ti, 2 * ri, hi)
    again = M.DepositRestMonitor(2e-3, 0.2, after=0.5)
    again.load_state_dict(half.state_dict())
    flags2 = [again.update(ti, 2 * ri, hi) for ti, ri, hi in zip(t[140:], radius[140:], height[140:])]
    assert flags2 == flags[140:] and again.ceased_at == mon.ceased_at


def test_mass_above_and_flow_time():
    pos = np.array([[0.0, 0.1], [0.0, 0.6], [0.0, 0.9]])
    assert M.mass_above(pos, np.array([1.0, 2.0, 3.0]), 0.5) == 5.0
    assert M.mass_above(np.c_[pos[:, :1], pos], 0.5, 0.05) == 1.5
    t = np.array([0.0, 1.0, 2.0, 3.0])
    left = np.array([10.0, 6.0, 2.0, 0.0])
    assert M.flow_time(t, left, 10.0, 0.01) == pytest.approx(2.95)
    assert M.flow_time(t, left, 10.0, 0.3, start_time=0.5) == pytest.approx(1.75 - 0.5)
    assert M.flow_time(t, np.array([10.0, 8.0, 7.0, 7.0]), 10.0, 0.01) is None


def test_discharge_monitor_empty():
    mon = M.DischargeMonitor(total_mass=10.0, empty_fraction=0.01, stalled_after=1.0)
    verdicts = [mon.update(0.5 + 0.1 * i, max(10.0 - 1.0 * i, 0.0)) for i in range(12)]
    assert verdicts[:10] == [None] * 10
    assert verdicts[10] == "empty" and verdicts[11] == "empty"
    assert mon.flow_time == pytest.approx(0.99)  # 0.1 kg left at t = 1.49 s, 0.99 s after the first update
    assert mon.verdict_time == pytest.approx(1.5)


def test_discharge_monitor_blocked():
    mon = M.DischargeMonitor(total_mass=10.0, empty_fraction=0.01, stalled_after=1.0)
    out = {}
    for i in range(60):
        t = 0.1 * i
        left = max(10.0 - 2.0 * t, 3.0)  # stalls at 3 kg from t = 3.5 s
        out[i] = mon.update(t, left)
    assert all(out[i] is None for i in range(44))
    assert all(out[i] == "blocked" for i in range(47, 60))
    assert mon.verdict == "blocked" and mon.verdict_time == pytest.approx(3.5 + 1.0, abs=0.11)
    assert mon.flow_time is None


def test_discharge_monitor_slow_but_moving_is_not_blocked():
    mon = M.DischargeMonitor(total_mass=10.0, empty_fraction=0.01, stalled_after=1.0)
    verdicts = [mon.update(0.1 * i, 10.0 - 0.02 * i) for i in range(200)]  # 0.2 kg/s, > 0.01 kg per 1 s
    assert set(verdicts) == {None}


def test_discharge_monitor_a_draining_remainder_is_not_blocked():
    """No mass leaves for 3 s, but the caller says what is left still moves down (a wall
    film sliding to the outlet): no verdict; once it says the remainder has stopped, the
    stall clock runs from then and "blocked" comes stalled_after later."""
    mon = M.DischargeMonitor(total_mass=10.0, empty_fraction=0.01, stalled_after=1.0)
    mon.update(0.0, 10.0)
    mon.update(0.5, 3.0)
    for i in range(30):                        # 0.6 … 3.5 s: 3 kg left, descending
        assert mon.update(0.6 + 0.1 * i, 3.0, draining=True) is None
    verdicts = [mon.update(3.6 + 0.1 * i, 3.0) for i in range(12)]   # at rest from 3.6 s
    assert verdicts[:9] == [None] * 9 and mon.verdict == "blocked"
    assert mon.verdict_time == pytest.approx(3.5 + 1.0, abs=0.11)
    # without the draining flag the same history is blocked 1 s after the mass stopped
    plain = M.DischargeMonitor(total_mass=10.0, empty_fraction=0.01, stalled_after=1.0)
    plain.update(0.0, 10.0)
    plain.update(0.5, 3.0)
    for i in range(30):
        plain.update(0.6 + 0.1 * i, 3.0)
    assert plain.verdict == "blocked" and plain.verdict_time == pytest.approx(1.5, abs=0.11)


# ------------------------------------------------------------ analytical references
ABRAMS = 5.50e-3
RHO = 2344.0
G = 9.81


@pytest.mark.parametrize("spread_mm,tau0,centre_mm", [(550, 78.7, 43), (650, 34.1, 31), (750, 16.7, 23), (850, 8.9, 18)])
def test_pancake_reproduces_physics_section_7(spread_mm, tau0, centre_mm):
    D_ = spread_mm / 1e3
    t = REF.pancake_yield_stress_3d(D_, RHO, G, ABRAMS)
    assert t == pytest.approx(tau0, abs=0.1)  # §7 quotes them truncated
    assert REF.pancake_spread_3d(t, RHO, G, ABRAMS) == pytest.approx(D_, rel=1e-12)
    assert REF.pancake_profile(0.0, t, RHO, G, D_) * 1e3 == pytest.approx(centre_mm, abs=0.6)


def test_pancake_profile_holds_the_volume():
    D_ = 0.7
    t = REF.pancake_yield_stress_3d(D_, RHO, G, ABRAMS)
    r = np.linspace(0, D_ / 2, 200001)
    h = REF.pancake_profile(r, t, RHO, G, D_)
    vol = np.trapezoid(2 * np.pi * r * h, r)
    assert vol == pytest.approx(ABRAMS, rel=1e-3)
    assert REF.pancake_profile(np.array([0.36, -0.4]), t, RHO, G, D_).tolist() == [0.0, 0.0]


def test_pancake_2d_area_and_inverse():
    area = 0.045  # the Abrams cone's axial section, m²
    t = 20.0
    W = REF.pancake_spread_2d(t, RHO, G, area)
    x = np.linspace(-W / 2, W / 2, 400001)
    assert np.trapezoid(REF.pancake_profile(x, t, RHO, G, W), x) == pytest.approx(area, rel=1e-4)
    assert REF.pancake_yield_stress_2d(W, RHO, G, area) == pytest.approx(t, rel=1e-12)


def test_slump_regime_limits_and_trend():
    H0 = 0.3
    scale = RHO * G * H0
    assert REF.slump_regime(0.0, RHO, G, H0) == 1.0
    assert REF.slump_regime(7 / 24 * scale, RHO, G, H0) == 0.0
    assert REF.slump_regime(0.999 * 7 / 24 * scale, RHO, G, H0) < 0.01  # continuous at no-slump
    assert REF.slump_regime(1e-6 * scale, RHO, G, H0) > 0.99
    values = [REF.slump_regime(f * scale, RHO, G, H0) for f in np.linspace(0.01, 0.28, 15)]
    assert all(a > b for a, b in zip(values, values[1:]))
    # τ0' = 0.1: h0' solves (1+h)³ − 1 = 0.6 (1+h)²  ⇒ check the returned s' against it
    h = 0.0
    lo, hi = 0.0, 1.0
    for _ in range(100):
        h = (lo + hi) / 2
        lo, hi = (h, hi) if (1 + h) ** 3 - 1 < 0.6 * (1 + h) ** 2 else (lo, h)
    expected = 1 - h - 0.2 * math.log(7 / ((1 + h) ** 3 - 1))
    assert REF.slump_regime(0.1 * scale, RHO, G, H0) == pytest.approx(expected, rel=1e-9)


def test_beverloo():
    rho_b, d = 1690.0, 1.6e-3
    w3 = REF.beverloo_mass_flow_rate(rho_b, 0.1, d)
    assert w3 == pytest.approx(0.58 * rho_b * math.sqrt(9.81) * (0.1 - 1.5 * d) ** 2.5)
    w2 = REF.beverloo_mass_flow_rate(rho_b, 0.065, d, dimension=2)
    assert w2 == pytest.approx(1.03 * rho_b * math.sqrt(9.81) * (0.065 - 1.5 * d) ** 1.5)
    slot = REF.beverloo_mass_flow_rate(rho_b, 0.065, d, outlet_length=0.075)
    assert slot == pytest.approx(w2 * (0.075 - 1.5 * d))
    assert REF.beverloo_mass_flow_rate(rho_b, 1.4 * d, d) == 0.0
    assert REF.beverloo_mass_flow_rate(rho_b, 0.2, d) / w3 == pytest.approx(((0.2 - 1.5 * d) / (0.1 - 1.5 * d)) ** 2.5)
