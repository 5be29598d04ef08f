"""The slump test's schedule, as operations attached to the Simulation
(``engine.operations``): ``ConeLift`` raises the cone (and hopper) and then removes it;
``FlowCeased`` watches the mean speed and ends the run once the flow has ceased.

At t = fill_settle_time_s the cone and hopper rise at cone_height/lift_time_s; at the end of
the lift they are removed. From the start of the lift the watch follows the mean element
speed √(2 KE / M): the flow has ceased when it stays below ``flow_ceased_speed_mm_s`` for
``flow_ceased_hold_s`` (``ceased_at`` is the start of that quiet spell, which may begin while
the cone, clear of the deposit, is still rising); the run then stops (reason
"flow_ceased") as soon as the cone's rim is above every element, or else once the cone has
been gone for the hold time too, so that whatever it carried has fallen. Motion that
resumes before then starts the watch afresh.

Once the cone is gone the watch also follows the deposit's shape (``deposit``: its front
diameter, its height at the axis and its spread D, ``measure.DepositRestMonitor``): the
flow has ceased too when over the hold the front's radius, the height and D/2 have each
moved slower than the same speed — the mean speed cannot tell flow from elements vibrating
in place, which kept the 3D slumps "flowing" for 4 s after their front had stopped.
``ceased_by`` says which of the two saw it first.
"""
from __future__ import annotations

import math

import numpy as np

from ... import measure
from ...engine.operations import Operation


class ConeLift(Operation):
    """Lift the walls ``lifted`` (the cone, and the hopper if any) at ``speed`` (m/s) from
    ``start`` (s) for ``duration`` (s), then remove them. Measures the settled sample when
    the lift starts: ``settled_height`` (m, at the cone axis) and ``settled_speed`` (m/s)."""

    name = "cone_lift"
    STATE = ("started_at", "removed_at", "settled_height", "settled_speed")

    def __init__(self, start: float, duration: float, speed: float, lifted=("cone",),
                 centre=(0.0,), total_mass: float = 1.0, log=None):
        self.start, self.duration, self.speed = float(start), float(duration), float(speed)
        self.end = self.start + self.duration
        self.lifted = tuple(lifted)
        self.centre, self.total_mass, self.log = centre, float(total_mass), log
        self.started_at: float | None = None
        self.removed_at: float | None = None
        self.settled_height: float | None = None
        self.settled_speed: float | None = None

    def attach(self, sim) -> None:
        sim.schedule(self.start, self._lift, "lift the cone")
        sim.schedule(self.end, self._remove, "remove the cone")

    def _lift(self, sim) -> None:
        st = sim.state
        dim = st.dimension
        self.settled_height = measure.deposit_height(st.position, st.outer_radius, dim,
                                                     self.centre)
        self.settled_speed = math.sqrt(2.0 * st.kinetic_energy() / self.total_mass)
        for name in self.lifted:
            sim.walls.move(name, (0.0,) * (dim - 1) + (self.speed,))
        self.started_at = sim.time
        if self.log is not None:
            self.log(f"t = {sim.time:.3f} s: lifting the cone (sample top "
                     f"{self.settled_height * 1e3:.1f} mm, mean speed "
                     f"{self.settled_speed * 1e3:.2f} mm/s)")

    def _remove(self, sim) -> None:
        for name in self.lifted:
            sim.walls.remove(name)
        self.removed_at = sim.time

    def rim_height(self, time: float) -> float:
        """Height the cone's rim has risen to at ``time``, m (from the start of the lift)."""
        return self.speed * (time - self.start)


class FlowCeased(Operation):
    """Watch the mean speed every ``every_s`` from ``lift.start`` on and stop the run with
    "flow_ceased" (module docstring). ``ceased_at``: start of the quiet spell, s."""

    name = "flow_ceased"
    STATE = ("detector", "rest")

    def __init__(self, lift: ConeLift, total_mass: float, threshold: float, hold: float,
                 every_s: float, deposit=None):
        self.lift = lift
        self.total_mass, self.threshold, self.hold = float(total_mass), threshold, hold
        self.every_s = every_s
        self.stop_after = lift.end + hold
        self.detector = self._new_detector()
        # deposit(snap) -> (front diameter, height, spread D), m; None: the mean speed alone
        self.deposit = deposit
        self.rest = (measure.DepositRestMonitor(threshold, hold, after=lift.end)
                     if deposit is not None else None)

    def _new_detector(self):
        return measure.FlowCeasedMonitor(self.total_mass, self.threshold, self.hold,
                                         after=self.lift.start)

    @property
    def ceased_at(self) -> float | None:
        times = [t for t in (self.detector.ceased_at,
                             self.rest.ceased_at if self.rest is not None else None)
                 if t is not None]
        return min(times) if times else None

    @property
    def ceased_by(self) -> str | None:
        """"mean_speed" or "deposit_at_rest" (the deposit's front, height and D), whichever
        ceased first; None while flowing."""
        t = self.ceased_at
        if t is None:
            return None
        return "mean_speed" if self.detector.ceased_at == t else "deposit_at_rest"

    def attach(self, sim) -> None:
        self._sim = sim
        sim.attach(self._watch, every_s=self.every_s)

    def _cone_clear(self, snap) -> bool:
        """The cone's rim has risen above every element: nothing touches it or rides on it."""
        top = float(np.max(snap.position[:, -1] + snap.outer_radius))
        return self.lift.rim_height(snap.time) > top

    def _watch(self, snap) -> None:
        sim = self._sim
        ke = snap.kinetic_energy
        quiet = self.detector.update(snap.time, ke)
        at_rest = False
        if self.rest is not None and snap.time >= self.lift.end:
            at_rest = self.rest.update(snap.time, *self.deposit(snap))
        if not (quiet or at_rest):
            return
        if snap.time >= self.stop_after - 0.5 * sim.dt or self._cone_clear(snap):
            sim.request_stop("flow_ceased")
        elif not at_rest and math.sqrt(2.0 * ke / self.total_mass) >= self.threshold:
            self.detector = self._new_detector()
            self.detector.update(snap.time, ke)
