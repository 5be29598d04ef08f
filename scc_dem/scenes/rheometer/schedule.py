"""The rheometer's operations: ``PistonServo`` holds the normal stress; ``ShearStage``
records one stage of the flow curve (the upper box moving at a rate, the stresses averaged
over the end of its travel).

The servo is an observer every ``every_steps`` steps: it reads the piston's mean force on
the sample since its last call (``Simulation.wall_impulse``), σ = −F_z/A, and sets the
piston's vertical speed v = −clip(G·(σ* − σ), −v_max, v_max) — down while the sample is
looser than asked, up while it pushes harder — with the gain of the classic DEM servo
(Itasca PFC's, Yade's TriaxialStressController): G = SERVO_GAIN·A/(n·k·Δt), n the
elements of one layer on the piston, k the stiffness of a paste contact (zone B: the
sample's contacts carry these stresses through their paste layers), Δt the time between
two calls, so that one call changes the force on the piston by about SERVO_GAIN of the
error; with a viscous paste the film's dashpot c answers a speed change at once (c·Δv), so
G = SERVO_GAIN·A/(n·(k·Δt + c)). Until the piston meets the sample (σ < 5 % of σ*) it moves at
v_max. Wall velocities are set in place (no neighbour rebuild: the half-skin criterion
already follows moving walls).
"""
from __future__ import annotations

import copy

import numpy as np

from ...engine.operations import Operation

#: Fraction of the stress error one servo call may correct on the stiffest contacts.
SERVO_GAIN = 0.3


def wall_rows(walls, names) -> list[int]:
    """Indices of the primitives of the named walls (a name may stand for several)."""
    rows = [k for k, n in enumerate(walls.names) if n in set(names)]
    if not rows:
        raise KeyError(f"no walls named {names}")
    return rows


def set_wall_velocity(walls, names, velocity3) -> None:
    """Set the translation velocity (x, y, z; m/s) of the named walls, in place."""
    for k in wall_rows(walls, names):
        walls.velocity[k] = velocity3


def mean_wall_force(sim, rows, impulse0, t0) -> np.ndarray:
    """Mean force (x, y, z; N) of the walls ``rows`` on the elements since (impulse0, t0)."""
    dt = sim.time - t0
    if dt <= 0.0:
        return sim.wall_force[rows].sum(axis=0)
    return (sim.wall_impulse[rows].sum(axis=0) - impulse0) / dt


class PistonServo(Operation):
    """Hold the normal stress ``target`` (Pa) on a sample of cross-section ``area`` (m²)."""

    name = "piston_servo"
    STATE = ("target", "sideways", "last_time", "last_impulse", "normal_stress")

    def __init__(self, target: float, area: float, max_speed: float, every_steps: int = 20,
                 layer_count: float = 1.0, stiffness: float | None = None,
                 damping: float = 0.0):
        self.target, self.area, self.max_speed = float(target), float(area), float(max_speed)
        self.every_steps = int(every_steps)
        self.layer_count = max(1.0, float(layer_count))
        self.stiffness = stiffness        # N/m; None: the grain stiffness k_A
        self.damping = float(damping)     # N·s/m, the normal dashpot of one contact
        self.sideways = 0.0           # m/s, the piston follows the upper box
        self.last_time: float | None = None
        self.last_impulse = None
        self.normal_stress: float | None = None
        self._sim = None
        self._rows: list[int] = []

    def attach(self, sim) -> None:
        self._sim = sim
        self._rows = wall_rows(sim.walls, ("piston",))
        sim.attach(self._servo, every_steps=self.every_steps)

    def _servo(self, snap) -> None:
        sim = self._sim
        imp = sim.wall_impulse[self._rows].sum(axis=0)
        if self.last_time is not None and sim.time > self.last_time:
            fz = (imp[2] - self.last_impulse[2]) / (sim.time - self.last_time)
            self.normal_stress = -fz / self.area
        else:
            self.normal_stress = -float(sim.wall_force[self._rows, 2].sum()) / self.area
        self.last_time, self.last_impulse = sim.time, [float(v) for v in imp]
        err = self.target - self.normal_stress
        if self.normal_stress < 0.05 * self.target:
            vz = -self.max_speed
        else:
            k = self.stiffness or sim.params.k_a
            gain = SERVO_GAIN * self.area / (
                self.layer_count * (k * self.every_steps * sim.dt + self.damping))
            vz = -float(np.clip(gain * err, -self.max_speed, self.max_speed))
        set_wall_velocity(sim.walls, ("piston",), (self.sideways, 0.0, vz))


class ShearStage:
    """One point of the flow curve: the upper box (and piston) moving at ``speed`` (m/s,
    signed) for ``travel`` (m); the mean shear and normal stresses over the last
    ``measure_fraction`` of the travel, and the velocity profile at the end. Not an
    attached operation of its own: ``ShearProtocol`` holds the stage underway and saves
    its state (``state_dict``) in a checkpoint.

    Without a piston (``servo`` None, the box loaded by gravity: ``gravity.py``) the upper
    walls are the upper box alone and ``normal_stress_of(sim, impulse0, t0)`` gives the
    normal stress on the shear plane over the window."""

    STATE = ("speed", "travel", "measure_fraction", "start", "measure_from", "end",
             "impulse_at_measure", "shear_stress", "normal_stress", "profile")

    def __init__(self, servo: PistonServo | None, speed: float, travel: float,
                 measure_fraction: float, upper=("upper_box", "piston"), normal_stress_of=None):
        self.servo, self.speed, self.travel = servo, float(speed), float(travel)
        self.measure_fraction, self.upper = float(measure_fraction), tuple(upper)
        self.normal_stress_of = normal_stress_of
        self.start = self.measure_from = self.end = None
        self.impulse_at_measure = None
        self.shear_stress: float | None = None
        self.normal_stress: float | None = None
        self.profile = None

    def _bind(self, sim) -> None:
        self._sim = sim
        self._upper = wall_rows(sim.walls, self.upper)
        self._piston = wall_rows(sim.walls, ("piston",)) if self.servo is not None else []

    def attach(self, sim) -> None:
        """Start the stage now: the box moves, the measurement is scheduled."""
        self._bind(sim)
        self.start = sim.time
        duration = self.travel / abs(self.speed)
        self.end = self.start + duration
        self.measure_from = self.end - self.measure_fraction * duration
        set_wall_velocity(sim.walls, ("upper_box",), (self.speed, 0.0, 0.0))
        if self.servo is not None:
            self.servo.sideways = self.speed
        self._schedule(sim)

    def _schedule(self, sim) -> None:
        # a plain function, so the simulation does not list the stage among its operations
        sim.schedule(self.measure_from, lambda s: self._begin_measuring(s),
                     "measure the stresses")

    def state_dict(self) -> dict:
        out = {k: copy.deepcopy(getattr(self, k)) for k in self.STATE}
        if self.impulse_at_measure is not None:
            imp, t = self.impulse_at_measure
            out["impulse_at_measure"] = [np.asarray(imp, float).tolist(), float(t)]
        return out

    @classmethod
    def resumed(cls, servo: PistonServo | None, state: dict, sim, **kwargs) -> "ShearStage":
        """The stage of a checkpoint, underway in ``sim`` (its measurement scheduled again:
        the restore drops it if it had begun); ``kwargs``: ``upper``, ``normal_stress_of``
        as the stage was made with."""
        st = cls(servo, state["speed"], state["travel"], state["measure_fraction"], **kwargs)
        for k in cls.STATE:
            setattr(st, k, copy.deepcopy(state[k]))
        if st.impulse_at_measure is not None:
            imp, t = st.impulse_at_measure
            st.impulse_at_measure = (np.asarray(imp, float), float(t))
        st._bind(sim)
        st._schedule(sim)
        return st

    def _begin_measuring(self, sim) -> None:
        self.impulse_at_measure = (sim.wall_impulse.copy(), sim.time)

    def finish(self, sim, area: float, bins: int) -> None:
        """At the end of the stage: mean stresses over the window, the velocity profile."""
        imp0, t0 = self.impulse_at_measure
        f_up = mean_wall_force(sim, self._upper, imp0[self._upper].sum(axis=0), t0)
        direction = 1.0 if self.speed > 0 else -1.0
        self.shear_stress = float(direction * f_up[0] / area)
        if self.normal_stress_of is not None:
            self.normal_stress = float(self.normal_stress_of(sim, imp0, t0))
        else:
            f_p = mean_wall_force(sim, self._piston, imp0[self._piston].sum(axis=0), t0)
            self.normal_stress = float(-f_p[2] / area)
        st = sim.state
        z = st.position[:, -1]
        vx = st.velocity[:, 0] * direction / abs(self.speed)
        edges = np.linspace(0.0, float(z.max()) + 1e-12, bins + 1)
        idx = np.clip(np.digitize(z, edges) - 1, 0, bins - 1)
        count = np.bincount(idx, minlength=bins)
        mean = np.bincount(idx, weights=vx, minlength=bins) / np.maximum(count, 1)
        self.profile = {"z_m": (0.5 * (edges[1:] + edges[:-1])).tolist(),
                        "relative_velocity": mean.tolist()}
        set_wall_velocity(sim.walls, ("upper_box",), (0.0, 0.0, 0.0))
        if self.servo is not None:
            self.servo.sideways = 0.0
