"""The automatic time step (PHYSICS §5).

dt_crit = (2/ω)(√(1 + ζ²) − ζ),  ω = √(k / m*)  — the stability limit of velocity Verlet for a
damped linear oscillator (damping on the lagged velocity), taken over every contact kind the
elements can form, and the smallest of them is the step's bound:

- zone A (cores touching): k_A with the dashpot of the restitution, for the lightest pair
  (m* = m_i m_j/(m_i + m_j) of the two lightest elements);
- zones B–C (the paste layers): k_B = (α0 + α1)·Cs·πR*²/h and the film's squeeze dashpot
  c = 6πηR*²/h (or the restitution's, without a viscosity), for the pair — or the element
  against a wall (R* = R_i, h = δ_i, m* = m_i) — with the largest R*²/(h·m*). Both k_B/m* and
  c/m* are proportional to that ratio, so that contact is the worst of its kind. It is found
  over the actual elements (``_worst_paste_contact``), not by pairing the largest radius with
  the smallest mass: for mix A's grading (1.4–1.7 mm) that combination was 1.47× too
  pessimistic, and where the film's dashpot bounds the step (η ≳ 10 Pa·s) the step is
  inversely proportional to it.

The chosen step is dt = f·dt_crit with the safety factor f (default 0.1). The tangential and
rolling springs are softer than the normal one (k_t = 2/7 k_n; k_r = 2.25 μ_r² R*² k_n), so the
normal contact bounds the step. (In 2D the yield-stress law's k_B uses the thickness-scaled
area πR*²·t/(R_i + R_j), smaller than πR*²: the bound taken here is on the safe side.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..contact.params import LAW_HOOKE


@dataclass(frozen=True)
class TimeStep:
    dt: float            # chosen step, s
    critical: float      # damped stability limit, s
    stiffness: float     # k_max, N/m
    effective_mass: float  # m*_min, kg
    damping_ratio: float

    @property
    def fraction(self) -> float:
        return self.dt / self.critical


#: how many of the elements with the largest R_i²/(δ_i·m_i) are paired with every element in
#: the search for the worst paste contact. For elements of one density and layer that ratio
#: falls with the size, and the worst pair is a smallest element with another smallest one
#: (narrow grading) or with the largest (R_max/R_min > 2): it holds one of them. (A pair's
#: R*²/(h·m*) is a²Q_i + b²Q_j with a + b = 1, Q = R²/(2δ·m): never above its members' Q.)
_CANDIDATES = 16


def _worst_paste_contact(radius, layer, mass):
    """((R*, h, m*) of the pair, (R*, h, m*) of the wall contact) with the largest
    R*²/(h·m*) among these elements: the zone-B contacts whose stiffness and squeeze
    damping per unit mass are the largest. Pairs: i ≠ j over the ``_CANDIDATES`` elements
    with the largest R_i²/(δ_i·m_i) against every element, O(N)."""
    q_wall = radius**2 / (layer * mass)
    w = int(np.argmax(q_wall))
    wall = (float(radius[w]), float(layer[w]), float(mass[w]))
    if len(radius) < 2:
        return (wall,)
    best, pair = -1.0, wall
    for i in np.argsort(-q_wall, kind="stable")[:_CANDIDATES]:
        r_star = radius[i] * radius / (radius[i] + radius)
        h = layer[i] + layer
        m_star = mass[i] * mass / (mass[i] + mass)
        q = r_star**2 / (h * m_star)
        q[i] = -1.0                       # not with itself
        j = int(np.argmax(q))
        if q[j] > best:
            best, pair = float(q[j]), (float(r_star[j]), float(h[j]), float(m_star[j]))
    return pair, wall


def critical_time_step(law, p, radius, layer, mass) -> TimeStep:
    """Stability limit of the stiffest, lightest contact for these elements and parameters."""
    m_sorted = np.sort(np.asarray(mass))
    m_eff = m_sorted[0] * m_sorted[1] / (m_sorted[0] + m_sorted[1]) if len(m_sorted) > 1 else m_sorted[0]
    if law == LAW_HOOKE:
        k, zeta = p.hooke_kn, p.hooke_beta
        omega = math.sqrt(k / m_eff)
        crit = 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta)
    else:
        # zone A (the lightest pair), and zones B–C for the worst pair and the worst wall
        # contact (each with its own dashpot)
        kinds = [(p.k_a, m_eff, 2.0 * p.beta_core * math.sqrt(m_eff * p.k_a))]
        if float(np.min(layer)) > 0.0:
            for r_star, h, m in _worst_paste_contact(np.asarray(radius, np.float64),
                                                     np.asarray(layer, np.float64),
                                                     np.asarray(mass, np.float64)):
                k_b = (p.alpha0 + p.alpha1) * p.cs * math.pi * r_star**2 / h
                if p.viscosity > 0.0:
                    c = 6.0 * math.pi * p.viscosity * r_star**2 / h
                else:
                    c = 2.0 * p.beta_paste * math.sqrt(m * k_b)
                kinds.append((k_b, m, c))
        crit, k, zeta = math.inf, 0.0, 0.0
        for kk, m, c in kinds:
            # (2/ω)(√(1+ζ²) − ζ) written as 2/(√(ω² + γ²) + γ), γ = c/2m: also valid for k = 0
            gamma = c / (2.0 * m)
            t = 2.0 / (math.sqrt(kk / m + gamma * gamma) + gamma) if (kk > 0.0 or gamma > 0.0) else math.inf
            if t < crit:
                crit, k, m_eff = t, kk, m
                zeta = gamma / math.sqrt(kk / m) if kk > 0.0 else math.inf
    return TimeStep(dt=float("nan"), critical=crit, stiffness=k, effective_mass=m_eff, damping_ratio=zeta)


def choose_time_step(law, p, radius, layer, mass, safety=0.1, requested=None, force=False):
    """The step to run with: ``safety``·dt_crit, or ``requested`` if it is stable.

    A requested step above the stable limit raises ``SimulationError`` naming the limit, unless
    ``force`` is set (the run then goes on at the user's risk, with the guards still on)."""
    from ..errors import SimulationError
    ts = critical_time_step(law, p, radius, layer, mass)
    if requested is None:
        dt = safety * ts.critical
    else:
        dt = float(requested)
        if dt <= 0:
            raise SimulationError(f"simulation.time_step_s: must be > 0 (got {dt})")
        if dt > ts.critical and not force:
            raise SimulationError(
                f"simulation.time_step_s: {dt:.3e} s is above the stable limit {ts.critical:.3e} s "
                f"(k_max = {ts.stiffness:.4g} N/m, m* = {ts.effective_mass:.4g} kg); use at most "
                f"{ts.critical:.3e} s, or set simulation.force_time_step = true to run anyway")
    return TimeStep(dt=dt, critical=ts.critical, stiffness=ts.stiffness,
                    effective_mass=ts.effective_mass, damping_ratio=ts.damping_ratio)
