"""The V-funnel's schedule, as operations attached to the Simulation
(``engine.operations``): ``GateOpening`` removes the gate after the rest, and
``DischargeMonitor`` watches the mass left above the gate from then on.

At t = ``rest_time_s`` the gate is removed (unless ``gate_opens`` is false: a control run
that ends at rest_time_s + blocked_after_s). From then on the mass left above the gate
level (``measure.mass_above``) goes to a ``measure.DischargeMonitor`` (the detector): it
says "empty" when the mass has fallen to ``empty_mass_fraction`` of the total, "blocked" when
no mass has left (less than 0.1 % of the total) for ``blocked_after_s`` while what is left
has stopped: it descends, mass-weighted, slower than ``draining_speed_mm_s`` (a film of
elements still sliding down the walls to the outlet is draining, not blocked). The run stops
"blocked" at once; "empty" once one also sees down through the outlet (``light_at``: t_v
as EN 12350-9 stops its clock), or ``blocked_after_s`` after the mass said empty if the view
stays covered (then there is no t_v); else "max_time" at ``max_time_s``. Elements that have fallen ``REMOVE_BELOW_OUTLET_WIDTHS`` outlet widths below
the gate are taken out of the simulation (they have left the funnel for good and would only
cost time); the run file keeps them where they were taken out, at rest.
"""
from __future__ import annotations

import math

import numpy as np

from ... import measure
from ...engine.operations import Operation
from .geometry import FunnelGeometry
from .measurements import bulk_density, outlet_clear

#: Discharged elements are removed once their centre is this many outlet widths below the gate.
REMOVE_BELOW_OUTLET_WIDTHS = 3.0
#: The view down through the outlet (EN 12350-9's end of the flow) is looked for once the
#: mass left has fallen below this fraction of the total (before, the bulk blocks it).
LIGHT_CHECK_BELOW = 0.10


def removal_level(geom: FunnelGeometry, gate_level: float = 0.0) -> float:
    """Height below which a discharged element is taken out of the simulation, m."""
    return gate_level - REMOVE_BELOW_OUTLET_WIDTHS * geom.outlet_width


class DischargeMonitor(Operation):
    """Every ``every_s`` once the gate is open: note when one first sees down through the
    outlet (``light_at``), stop the run when the detector says "blocked", or "empty" and
    the light is seen (or ``blocked_after`` s have passed since "empty" without it), and
    take the elements fallen below ``remove_level`` out (``remove(sim, keep) -> count``,
    the recorder's). ``draining_speed`` (m/s; 0 = off): while the mass left above the gate
    descends at least this fast on average, the detector's stall clock is held (the
    remainder is on its way out). Counts the particle-steps done (the element count
    changes)."""

    name = "discharge"
    STATE = ("detector", "opened_at", "light_at", "removed", "particle_steps", "counted_to")

    def __init__(self, geom: FunnelGeometry, total_mass: float, empty_fraction: float,
                 blocked_after: float, every_s: float, remove, gate_level: float = 0.0,
                 draining_speed: float = 0.0):
        self.geom, self.total_mass, self.every_s = geom, float(total_mass), every_s
        self.draining_speed = float(draining_speed)
        self.gate_level = gate_level
        self.remove_level = removal_level(geom, gate_level)
        self.detector = measure.DischargeMonitor(total_mass, empty_fraction, blocked_after)
        self.light_wait = float(blocked_after)
        self.remove = remove
        self.opened_at: float | None = None
        self.light_at: float | None = None
        self.removed = 0
        self.particle_steps = 0
        self.counted_to = 0

    def attach(self, sim) -> None:
        self._sim = sim
        sim.attach(self._watch, every_s=self.every_s)

    def mass_left(self, position, mass) -> float:
        return measure.mass_above(position, mass, self.gate_level)

    def draining(self, snap) -> bool:
        """Whether the mass left above the gate still moves down at draining_speed or faster
        (mass-weighted mean of the vertical velocity)."""
        if self.draining_speed <= 0.0:
            return False
        above = snap.position[:, -1] > self.gate_level
        if not above.any():
            return False
        m = snap.mass[above]
        descent = -float(np.sum(m * snap.velocity[above, -1])) / float(m.sum())
        return descent >= self.draining_speed

    def start(self, sim) -> None:
        """The gate has opened now: the discharge starts."""
        st = sim.state
        self.opened_at = sim.time
        self.detector.update(sim.time, self.mass_left(st.position, st.mass))

    def count_particle_steps(self, sim) -> None:
        self.particle_steps += sim.state.n * (sim.step - self.counted_to)
        self.counted_to = sim.step

    def _watch(self, snap) -> None:
        if self.opened_at is None:
            return
        sim = self._sim
        left = self.mass_left(snap.position, snap.mass)
        if self.light_at is None and left <= LIGHT_CHECK_BELOW * self.total_mass \
                and outlet_clear(snap.position, snap.outer_radius, self.geom, self.gate_level):
            self.light_at = snap.time
        verdict = self.detector.update(snap.time, left, self.draining(snap))
        if verdict == "blocked" or (verdict == "empty" and (
                self.light_at is not None
                or snap.time - self.detector.verdict_time >= self.light_wait)):
            sim.request_stop(verdict)
            return
        fallen = snap.position[:, -1] < self.remove_level
        if fallen.any():
            self.count_particle_steps(sim)
            self.removed += self.remove(sim, ~fallen)


class GateOpening(Operation):
    """At ``at`` (s): measure the filling at rest (``rest``: mean speed m/s, top m, bulk
    density kg/m³), remove the wall "gate" and start ``discharge``."""

    name = "gate_opening"
    STATE = ("rest",)

    def __init__(self, at: float, discharge: DischargeMonitor, total_mass: float,
                 thickness: float | None, log=None):
        self.at, self.discharge = float(at), discharge
        self.total_mass, self.thickness, self.log = float(total_mass), thickness, log
        self.rest: dict = {}

    def attach(self, sim) -> None:
        sim.schedule(self.at, self._open, "open the gate")

    def _open(self, sim) -> None:
        st = sim.state
        self.rest = {
            "speed": math.sqrt(2.0 * st.kinetic_energy() / self.total_mass),
            "top": float(np.max(st.position[:, -1] + st.outer_radius)),
            "bulk_density": bulk_density(st.position, st.mass, self.discharge.geom,
                                         self.thickness),
        }
        sim.walls.remove("gate")
        self.discharge.start(sim)
        if self.log is not None:
            self.log(f"t = {sim.time:.3f} s: gate open (filling top {self.rest['top'] * 1e3:.1f} mm, "
                     f"mean speed {self.rest['speed'] * 1e3:.2f} mm/s)")
