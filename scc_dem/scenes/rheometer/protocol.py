"""The rheometer's protocol as resumable steps: consolidation under the servo, and, at
each normal stress, the rest and the shear stages — written so that a checkpoint taken in
any ``sim.run`` of it resumes there (``sccdem run --resume``).

Each step runs the simulation up to a time it sets before the run and keeps in its state
(``until``); a checkpoint, written between two chunks of a run, holds that state with the
operations' and the engine's, so the resumed protocol repeats the same ``sim.run`` call
and takes the same chunks as the uninterrupted one: the same flow curve, bit for bit.

``consolidate`` is the servo's approach to its stress (the prelude's first consolidation
uses it too); ``ShearProtocol`` the stresses and rates of the flow curve, an operation of
the split box's simulation whose state is where it is (stress k, rate j, step), the points
measured so far and the shear stage underway.
"""
from __future__ import annotations

import copy

from ...engine.operations import Operation
from .schedule import PistonServo, ShearStage

#: Consolidated: the normal stress within this fraction of its target for this long (s).
CONSOLIDATED, CONSOLIDATED_HOLD_S = 0.05, 0.05


def new_consolidation(sim) -> dict:
    """The state of a consolidation starting now: ``start`` (s), ``held_since`` (s or
    None), ``until`` (the end of the ``sim.run`` underway, s, or None)."""
    return {"start": sim.time, "held_since": None, "until": None}


def consolidate(sim, servo: PistonServo, max_time: float, progress, at: dict) -> None:
    """Run the servo until the normal stress has been within CONSOLIDATED of its target for
    CONSOLIDATED_HOLD_S, or for ``max_time`` at most, from the state ``at``
    (``new_consolidation``; kept up to date, so a checkpoint resumes it)."""
    chunk = CONSOLIDATED_HOLD_S / 5.0
    while True:
        if at["until"] is None:
            if not sim.time - at["start"] < max_time:
                return
            at["until"] = sim.time + chunk
        sim.run(until=at["until"], progress=progress)
        at["until"] = None
        ok = servo.normal_stress is not None and \
            abs(servo.normal_stress - servo.target) <= CONSOLIDATED * servo.target
        held = at["held_since"]
        at["held_since"] = (held if held is not None else sim.time) if ok else None
        if at["held_since"] is not None and sim.time - at["held_since"] >= CONSOLIDATED_HOLD_S:
            return


class ShearProtocol(Operation):
    """At each normal stress of ``test.normal_stresses_pa`` (in order): the servo's target
    set, consolidation (from the second on: the prelude consolidated at the first), the
    rest ``settle_time_s``, then a ``ShearStage`` at each rate, back and forth on alternate
    stages. ``points``: the flow curve measured so far. ``piston_height(sim)`` gives the
    sample height, ``energy(speed)`` the work the energy guard is to allow for a stage.

    The gravity-loaded box (``gravity.py``) runs it without a servo: ``servo`` None, one
    stress (``sigmas``: the layer's nominal effective weight, only a label for the fit),
    ``upper`` the upper box alone and ``normal_stress_of`` measuring the plane's stress."""

    name = "shear_protocol"
    STATE = ("at", "points")

    def __init__(self, test, servo: PistonServo | None, piston_height, energy, d_out: float,
                 area: float, log=None, sigmas=None, upper=("upper_box", "piston"),
                 normal_stress_of=None):
        self.test, self.servo, self.log = test, servo, log
        self.sigmas = list(sigmas) if sigmas is not None else list(test.normal_stresses_pa)
        self.stage_walls = {"upper": tuple(upper), "normal_stress_of": normal_stress_of}
        self.piston_height, self.energy = piston_height, energy
        self.d_out, self.area = float(d_out), float(area)
        #: k: stress index, j: rate index, stage: stages done, step: "stress",
        #: "consolidate", "settle" or "shear"; until etc.: the step's own state
        self.at = {"k": 0, "j": 0, "stage": 0, "step": "stress", "until": None}
        self.points: list[dict] = []
        self.shear: ShearStage | None = None        # the stage underway
        self._sim = None

    def attach(self, sim) -> None:
        self._sim = sim
        sim.operations.append(self)      # runs no action of its own: listed for checkpoints

    def state_dict(self) -> dict:
        out = super().state_dict()
        out["shear"] = self.shear.state_dict() if self.shear is not None else None
        return out

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        if "shear" not in state:
            raise ValueError(f"{self.name}: state lacks ['shear']")
        self.shear = (ShearStage.resumed(self.servo, state["shear"], self._sim,
                                         **self.stage_walls)
                      if state["shear"] is not None else None)

    def run(self, sim, progress=None) -> list[dict]:
        """Run the protocol from where ``at`` says (the start, or a checkpoint's); returns
        the flow curve."""
        at, test = self.at, self.test
        sigmas, rates = self.sigmas, test.shear_rates_per_s
        while at["k"] < len(sigmas):
            sigma = float(sigmas[at["k"]])
            if at["step"] == "stress":
                if self.servo is not None:
                    self.servo.target = sigma
                if at["k"] > 0:
                    at.update(step="consolidate", **new_consolidation(sim))
                else:
                    at.update(step="settle", until=None)
            if at["step"] == "consolidate":
                consolidate(sim, self.servo, test.consolidation_time_s, progress, at)
                at.update(step="settle", until=None)
            if at["step"] == "settle":
                if at["until"] is None:
                    at["until"] = sim.time + test.settle_time_s
                sim.run(until=at["until"], progress=progress)
                # j = −1: the pre-shear stage at the highest rate, before the flow curve
                at.update(step="shear", j=-1 if test.preshear_travel_diameters > 0 else 0,
                          until=None)
            while at["j"] < len(rates):
                preshear = at["j"] < 0
                rate = float(max(rates) if preshear else rates[at["j"]])
                if self.shear is None:
                    self._start_stage(sim, rate, test.preshear_travel_diameters if preshear
                                      else test.shear_travel_diameters)
                sim.run(until=self.shear.end, progress=progress)
                self._finish_stage(sim, sigma, rate, preshear)
                at["j"] += 1
                at["stage"] += 1
            at.update(k=at["k"] + 1, j=0, step="stress")
        return self.points

    def _start_stage(self, sim, rate: float, travel_diameters: float) -> None:
        h = self.piston_height(sim)
        speed = rate * h * (1.0 if self.at["stage"] % 2 == 0 else -1.0)
        st = ShearStage(self.servo, speed, travel_diameters * self.d_out,
                        self.test.measure_fraction, **self.stage_walls)
        st.attach(sim)
        sim.rearm_energy_guard()
        sim.allow_energy(self.energy(speed))
        self.at["height"] = h
        self.shear = st

    def _finish_stage(self, sim, sigma: float, rate: float, preshear: bool = False) -> None:
        st, h = self.shear, self.at["height"]
        st.finish(sim, self.area, bins=max(4, int(round(h / self.d_out))))
        point = {"normal_stress_target_pa": sigma,
                 "normal_stress_pa": st.normal_stress,
                 "shear_rate_per_s": rate, "shear_speed_m_s": abs(st.speed),
                 "sample_height_m": h, "shear_stress_pa": st.shear_stress,
                 "velocity_profile": copy.deepcopy(st.profile)}
        if preshear:
            point["preshear"] = True       # kept in the flow curve, left out of the fits
        self.points.append(point)
        if self.log:
            self.log(f"σ = {st.normal_stress:7.1f} Pa, γ̇ = {rate:g} 1/s: τ = "
                     f"{st.shear_stress:7.2f} Pa" + (" (pre-shear)" if preshear else ""))
        self.shear = None
