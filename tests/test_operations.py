"""The scenes' schedules and monitors as attached operations: each one's state round-trips
through state_dict/load_state_dict (as plain JSON), and an operation restored mid-run goes
on exactly as the one it was saved from."""
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from scc_dem.engine.operations import load_operations_state, operations_state
from scc_dem.scenes.slump.schedule import ConeLift, FlowCeased
from scc_dem.scenes.vfunnel.schedule import DischargeMonitor, GateOpening


class FakeSim:
    """What the operations use of a Simulation: schedule, attach, request_stop, dt, walls."""

    def __init__(self, dt=1e-3):
        self.dt, self.time, self.step = dt, 0.0, 0
        self.scheduled, self.observers, self.stopped = [], [], None
        self.walls = SimpleNamespace(moved={}, removed=[],
                                     move=lambda n, v: self.walls.moved.__setitem__(n, v),
                                     remove=lambda n: self.walls.removed.append(n))

    def schedule(self, at, action, label=""):
        self.scheduled.append((at, action))

    def attach(self, fn, every_s=None):
        self.observers.append(fn)

    def request_stop(self, reason):
        self.stopped = (reason, self.time)


def snap(t, ke, z_top=0.05, n=4):
    pos = np.zeros((n, 2))
    pos[:, 1] = np.linspace(0.01, z_top, n)
    return SimpleNamespace(time=t, kinetic_energy=ke, position=pos,
                           outer_radius=np.full(n, 0.002), mass=np.full(n, 0.25))


def roundtrip(op, fresh):
    state = op.state_dict()
    fresh.load_state_dict(json.loads(json.dumps(state)))   # plain JSON values
    assert fresh.state_dict() == state
    return state


def make_lift():
    return ConeLift(start=0.3, duration=0.5, speed=0.3, lifted=("cone", "hopper"),
                    total_mass=1.0)


def test_cone_lift_moves_removes_and_round_trips():
    sim = FakeSim()
    sim.state = SimpleNamespace(dimension=2, position=snap(0, 0).position,
                                outer_radius=np.full(4, 0.002), kinetic_energy=lambda: 2e-6)
    lift = make_lift()
    lift.attach(sim)
    assert [at for at, _ in sim.scheduled] == [0.3, pytest.approx(0.8)]
    sim.time = 0.3
    sim.scheduled[0][1](sim)
    assert sim.walls.moved == {"cone": (0.0, 0.3), "hopper": (0.0, 0.3)}
    assert lift.settled_speed == pytest.approx(math.sqrt(4e-6))
    assert lift.rim_height(0.5) == pytest.approx(0.06)
    state = roundtrip(lift, make_lift())
    assert state["started_at"] == 0.3 and state["removed_at"] is None
    sim.time = 0.8
    sim.scheduled[1][1](sim)
    assert sim.walls.removed == ["cone", "hopper"] and lift.removed_at == 0.8


def flow_series():
    """Mean speed (M = 1 kg) high, quiet, a short burst, then quiet for good."""
    speeds = [5e-3] * 40 + [1e-3] * 10 + [4e-3] * 3 + [1e-3] * 400
    return [(0.30 + 0.01 * k, 0.5 * v * v) for k, v in enumerate(speeds)]


def run_flow(op, sim, series):
    for t, ke in series:
        sim.time = t
        op._watch(snap(t, ke, z_top=0.02))
        if sim.stopped:
            return sim.stopped
    return None


@pytest.mark.parametrize("split", [10, 45, 51, 60])
def test_flow_ceased_restored_mid_run_stops_at_the_same_time(split):
    series = flow_series()
    whole = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01)
    whole.attach(FakeSim())
    expected = run_flow(whole, whole._sim, series)
    assert expected is not None and expected[0] == "flow_ceased"

    first = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01)
    first.attach(FakeSim())
    assert run_flow(first, first._sim, series[:split]) is None
    saved = operations_state([first])
    second = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01)
    second.attach(FakeSim())
    load_operations_state([second], json.loads(json.dumps(saved)))
    assert second.state_dict() == first.state_dict()
    assert run_flow(second, second._sim, series[split:]) == expected
    assert second.ceased_at == whole.ceased_at


def test_flow_ceased_sees_a_deposit_at_rest_that_still_vibrates():
    """The mean speed stays at 5 mm/s (above the 2 mm/s threshold: elements vibrating in
    place) but the deposit's front and height stopped at t = 1.0 s: the watch ends the run
    one hold later, by "deposit_at_rest"; without the deposit watch it never would. Its
    state (both monitors) round-trips mid-run."""
    def deposit(sn):                      # front diameter, height (m): moving until 1.0 s
        return 0.4 + 0.2 * min(sn.time, 1.0), 0.05 - 0.02 * min(sn.time, 1.0)
    series = [(0.30 + 0.01 * k, 0.5 * 5e-3 ** 2) for k in range(300)]
    op = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01, deposit=deposit)
    op.attach(FakeSim())
    stopped = run_flow(op, op._sim, series)
    assert stopped is not None and stopped[0] == "flow_ceased"
    assert op.ceased_by == "deposit_at_rest"
    assert op.ceased_at == pytest.approx(1.0, abs=0.011) and stopped[1] == pytest.approx(1.2, abs=0.011)
    plain = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01)
    plain.attach(FakeSim())
    assert run_flow(plain, plain._sim, series) is None and plain.ceased_by is None
    first = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01, deposit=deposit)
    first.attach(FakeSim())
    run_flow(first, first._sim, series[:80])
    second = FlowCeased(make_lift(), 1.0, 2e-3, 0.2, every_s=0.01, deposit=deposit)
    second.attach(FakeSim())
    load_operations_state([second], json.loads(json.dumps(operations_state([first]))))
    assert run_flow(second, second._sim, series[80:]) == stopped


def funnel_geom():
    return SimpleNamespace(outlet_width=0.065, depth=0.075, dimension=2, outlet_height=0.15,
                           taper_height=0.45, fill_height=0.6)


def make_discharge(removed):
    return DischargeMonitor(funnel_geom(), total_mass=1.0, empty_fraction=0.005,
                            blocked_after=1.0, every_s=0.01,
                            remove=lambda sim, keep: removed.append(int((~keep).sum())) or
                            int((~keep).sum()))


def discharge_snap(t):
    """Four elements of 0.25 kg falling out one after another, then below the removal level."""
    z = np.array([0.1, 0.2, 0.3, 0.4]) - 0.5 * t
    pos = np.column_stack([np.zeros(4), z])
    return SimpleNamespace(time=t, position=pos, outer_radius=np.full(4, 0.002),
                           mass=np.full(4, 0.25))


def run_discharge(op, sim, times):
    for t in times:
        sim.time, sim.step = t, int(round(t / sim.dt))
        op._watch(discharge_snap(t))
        if sim.stopped:
            return sim.stopped
    return None


def start(op, sim):
    sim.time = 0.0
    sim.state = SimpleNamespace(n=4, position=discharge_snap(0.0).position,
                                mass=np.full(4, 0.25))
    op.start(sim)


@pytest.mark.parametrize("split", [5, 30, 70])
def test_discharge_monitor_restored_mid_run_ends_alike(split):
    times = [0.01 * k for k in range(1, 120)]
    removed_whole: list = []
    whole = make_discharge(removed_whole)
    whole.attach(FakeSim())
    start(whole, whole._sim)
    expected = run_discharge(whole, whole._sim, times)
    assert expected is not None and expected[0] == "empty"

    first = make_discharge([])
    first.attach(FakeSim())
    start(first, first._sim)
    assert run_discharge(first, first._sim, times[:split]) is None
    second = make_discharge([])
    second.attach(FakeSim())
    roundtrip(first, second)
    second._sim.state = first._sim.state
    assert run_discharge(second, second._sim, times[split:]) == expected
    assert second.detector.flow_time == pytest.approx(whole.detector.flow_time, abs=0)
    assert (second.opened_at, second.light_at) == (whole.opened_at, whole.light_at)


def test_gate_opening_measures_the_rest_removes_the_gate_and_round_trips():
    discharge = make_discharge([])
    sim = FakeSim()
    discharge.attach(sim)
    gate = GateOpening(1.0, discharge, total_mass=1.0, thickness=0.002)
    gate.attach(sim)
    sim.time = 1.0
    sim.state = SimpleNamespace(n=4, position=discharge_snap(0.0).position,
                                outer_radius=np.full(4, 0.002), mass=np.full(4, 0.25),
                                kinetic_energy=lambda: 0.5e-6)
    sim.scheduled[0][1](sim)
    assert sim.walls.removed == ["gate"] and discharge.opened_at == 1.0
    assert gate.rest["speed"] == pytest.approx(1e-3)
    assert gate.rest["top"] == pytest.approx(0.402)
    roundtrip(gate, GateOpening(1.0, make_discharge([]), total_mass=1.0, thickness=0.002))


def test_operation_names_are_distinct_and_state_must_be_complete():
    with pytest.raises(ValueError, match="two operations"):
        operations_state([make_lift(), make_lift()])
    with pytest.raises(ValueError, match="lacks"):
        make_lift().load_state_dict({"started_at": 0.3})
