"""Measurements over time (docs/measurements.md): t500, when the flow has ceased, the mass
left in the V-funnel and its flow time, and the streaming monitors the scenes' operations
feed during a run (``FlowCeasedMonitor``, ``DischargeMonitor``)."""

from __future__ import annotations

import numpy as np


def _first_crossing(times, values, level, below: bool):
    """First time ``values`` reaches ``level`` (≥ level, or ≤ level when ``below``),
    linearly interpolated between the two samples around it; None if never."""
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.shape != v.shape or t.ndim != 1:
        raise ValueError("times and values must be 1-D arrays of one length")
    hit = v <= level if below else v >= level
    idx = np.flatnonzero(hit)
    if len(idx) == 0:
        return None
    i = int(idx[0])
    if i == 0 or v[i] == v[i - 1]:
        return float(t[i])
    frac = (level - v[i - 1]) / (v[i] - v[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def t500(times, front_diameters, threshold: float = 0.5, *, start_time: float = 0.0) -> float | None:
    """t500, s: time from ``start_time`` (the start of the cone lift) until the flow front
    first touches the circle of diameter ``threshold`` (m; 0.5 for the Abrams cone,
    EN 12350-8; a cone scaled by s scales the circle to 0.5·s) in any direction:
    ``front_diameters`` is :func:`front_diameter` over time (about the cone axis);
    interpolated linearly between samples; None when it never does."""
    t = _first_crossing(times, front_diameters, threshold, below=False)
    return None if t is None else t - start_time


def _mean_speed(kinetic_energy, total_mass):
    if total_mass <= 0:
        raise ValueError("total_mass must be positive")
    return np.sqrt(2.0 * np.maximum(np.asarray(kinetic_energy, dtype=np.float64), 0.0) / total_mass)


def flow_ceased(times, kinetic_energy, total_mass: float, speed_threshold: float, hold: float, *,
                after: float | None = None) -> float | None:
    """Time, s, from which the flow has ceased: the first sample of the first run of
    consecutive samples whose mean speed √(2·KE/M) stays below ``speed_threshold``
    (m/s) for at least ``hold`` s (last minus first sample time of the run). Samples
    before ``after`` are ignored (e.g. the rest before the lift). None if never."""
    t = np.asarray(times, dtype=np.float64)
    below = _mean_speed(kinetic_energy, total_mass) < speed_threshold
    if t.shape != below.shape:
        raise ValueError("times and kinetic_energy must have one length")
    if after is not None:
        below &= t >= after
    edges = np.diff(np.r_[0, below.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    long = t[ends] - t[starts] >= hold
    return float(t[starts[long][0]]) if long.any() else None


class FlowCeasedMonitor:
    """Streaming form of :func:`flow_ceased` for use during a run: feed
    ``update(time, kinetic_energy)`` in time order; it returns True from the sample at
    which the mean speed has stayed below the threshold for ``hold`` s (and then keeps
    returning True). ``ceased_at`` is the start of that quiet run."""

    def __init__(self, total_mass: float, speed_threshold: float, hold: float, *, after: float | None = None):
        if total_mass <= 0 or speed_threshold <= 0 or hold < 0:
            raise ValueError("total_mass and speed_threshold must be positive, hold not negative")
        self.total_mass = float(total_mass)
        self.speed_threshold = float(speed_threshold)
        self.hold = float(hold)
        self.after = after
        self.below_since: float | None = None
        self.ceased_at: float | None = None

    def update(self, time: float, kinetic_energy: float) -> bool:
        if self.ceased_at is not None:
            return True
        speed = float(_mean_speed(kinetic_energy, self.total_mass))
        if speed < self.speed_threshold and (self.after is None or time >= self.after):
            if self.below_since is None:
                self.below_since = float(time)
            if time - self.below_since >= self.hold:
                self.ceased_at = self.below_since
                return True
        else:
            self.below_since = None
        return False

    def state_dict(self) -> dict:
        """What the monitor has seen so far (``load_state_dict`` takes it back)."""
        return {"below_since": self.below_since, "ceased_at": self.ceased_at}

    def load_state_dict(self, state: dict) -> None:
        self.below_since, self.ceased_at = state["below_since"], state["ceased_at"]


class DepositRestMonitor:
    """The deposit at rest, from its shape rather than its kinetic energy: feed
    ``update(time, front_diameter, height, spread_diameter)`` in time order (the spread
    optional); True from the sample at which, over the last ``hold`` s, the front's radius,
    the height and half the spread have each moved by less than ``speed_threshold``·``hold``
    (and then True for good). ``ceased_at`` is the start of that window. Samples before
    ``after`` are ignored. The spread as well as the front: the front (the farthest element)
    can stand still while the deposit still spreads the other way.

    Why beside :class:`FlowCeasedMonitor`: the mean speed √(2·KE/M) cannot tell flow from a
    vibration in place. In the 3D slumps the front stopped 4 s before the run's end
    (623 mm from t = 5.6 s on) while the mean speed stayed at 2–5 mm/s: the elements
    jittered (median net displacement 0.01 mm in 2 s at a median speed of ~1 mm/s)."""

    def __init__(self, speed_threshold: float, hold: float, *, after: float | None = None):
        if speed_threshold <= 0 or hold < 0:
            raise ValueError("speed_threshold must be positive, hold not negative")
        self.speed_threshold, self.hold, self.after = float(speed_threshold), float(hold), after
        self.samples: list[list[float]] = []   # [time, front radius, height(, D/2)], the window
        self.ceased_at: float | None = None

    def update(self, time: float, front_diameter: float, height: float,
               spread_diameter: float | None = None) -> bool:
        if self.ceased_at is not None:
            return True
        if self.after is not None and time < self.after:
            return False
        sample = [float(time), 0.5 * float(front_diameter), float(height)]
        if spread_diameter is not None:
            sample.append(0.5 * float(spread_diameter))
        self.samples.append(sample)
        # keep the newest sample at least ``hold`` old as the window's start
        while len(self.samples) > 1 and self.samples[1][0] <= time - self.hold:
            self.samples.pop(0)
        t0 = self.samples[0][0]
        if time - t0 < self.hold - 1e-12:
            return False
        tol = self.speed_threshold * (time - t0)
        window = np.asarray(self.samples)
        moved = window[:, 1:].max(axis=0) - window[:, 1:].min(axis=0)
        if np.all(moved < tol):
            self.ceased_at = t0
            return True
        return False

    def state_dict(self) -> dict:
        return {"samples": [list(s) for s in self.samples], "ceased_at": self.ceased_at}

    def load_state_dict(self, state: dict) -> None:
        self.samples = [list(s) for s in state["samples"]]
        self.ceased_at = state["ceased_at"]


def mass_above(pos, mass, vertical_level: float) -> float:
    """Mass, kg, of the elements whose centre is above ``vertical_level`` (m), e.g. the
    material still in the V-funnel above its gate. ``mass`` is (N,) or a scalar."""
    pos = np.asarray(pos, dtype=np.float64)
    m = np.broadcast_to(np.asarray(mass, dtype=np.float64), (len(pos),))
    return float(m[pos[:, -1] > vertical_level].sum())


def flow_time(times, mass_left, total_mass: float, empty_fraction: float, *,
              start_time: float = 0.0) -> float | None:
    """V-funnel flow time t_v, s: from ``start_time`` (the gate opening) until the mass
    left in the funnel first falls to ``empty_fraction`` · ``total_mass`` (the residue
    that still counts as empty, e.g. 0.01), interpolated linearly between samples;
    None when it never does (blocked or not finished)."""
    t = _first_crossing(times, mass_left, empty_fraction * total_mass, below=True)
    return None if t is None else t - start_time


class DischargeMonitor:
    """Watches the V-funnel discharge during a run.

    ``update(time, mass_left)`` (from the gate opening on, in time order) returns
    "empty" once the mass left is at most ``empty_fraction`` · ``total_mass``,
    "blocked" once it has not fallen by ``min_progress`` kg (default 0.1 % of the total)
    for ``stalled_after`` s while above that, and None meanwhile. ``draining=True`` (what is
    left is still moving down: the caller's judgement) restarts that clock — material on
    its way to the outlet has not stopped, however slowly it leaves. The verdict latches;
    ``verdict``, ``verdict_time`` and ``flow_time`` (s from the first update,
    interpolated as :func:`flow_time`; None unless empty) keep it.
    """

    def __init__(self, total_mass: float, empty_fraction: float, stalled_after: float, *,
                 min_progress: float | None = None):
        if total_mass <= 0 or not 0 <= empty_fraction < 1 or stalled_after <= 0:
            raise ValueError("need total_mass > 0, 0 <= empty_fraction < 1, stalled_after > 0")
        self.total_mass = float(total_mass)
        self.empty_mass = float(empty_fraction) * self.total_mass
        self.stalled_after = float(stalled_after)
        self.min_progress = 1e-3 * self.total_mass if min_progress is None else float(min_progress)
        self.verdict: str | None = None
        self.verdict_time: float | None = None
        self.flow_time: float | None = None
        self._start = self._last = None
        self._ref_mass = self._ref_time = None

    def update(self, time: float, mass_left: float, draining: bool = False) -> str | None:
        if self.verdict is not None:
            return self.verdict
        time, mass_left = float(time), float(mass_left)
        if self._start is None:
            self._start = time
            self._ref_mass, self._ref_time = mass_left, time
        if mass_left <= self.empty_mass:
            self.verdict, self.verdict_time = "empty", time
            t_cross = time
            if self._last is not None and self._last[1] > mass_left:
                t0, m0 = self._last
                t_cross = t0 + (self.empty_mass - m0) / (mass_left - m0) * (time - t0)
            self.flow_time = t_cross - self._start
        elif mass_left < self._ref_mass - self.min_progress or draining:
            self._ref_mass, self._ref_time = mass_left, time
        elif time - self._ref_time >= self.stalled_after:
            self.verdict, self.verdict_time = "blocked", time
        self._last = (time, mass_left)
        return self.verdict

    _STATE = ("verdict", "verdict_time", "flow_time", "_start", "_last", "_ref_mass",
              "_ref_time")

    def state_dict(self) -> dict:
        """What the monitor has seen so far (``load_state_dict`` takes it back)."""
        out = {k.lstrip("_"): getattr(self, k) for k in self._STATE}
        out["last"] = list(self._last) if self._last is not None else None
        return out

    def load_state_dict(self, state: dict) -> None:
        for k in self._STATE:
            setattr(self, k, state[k.lstrip("_")])
        self._last = tuple(state["last"]) if state["last"] is not None else None
