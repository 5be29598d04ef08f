"""Operations: the schedules and monitors a scene attaches to a ``Simulation`` (in the
manner of HOOMD-blue's operations and triggers).

An operation is a small object that owns its state. ``attach(sim)`` registers it with
the simulation — an action at a time (``sim.schedule``: lift the cone, open the gate), an
observer every so often (``sim.attach``: watch the flow, the discharge) — and
``state_dict()`` / ``load_state_dict()`` give and take that state as plain numbers, so a
checkpoint holds it beside ``Simulation.checkpoint_state()``. To resume, the scene builds
its operations again in the same order, loads their states, then restores the simulation.

A subclass sets ``name`` and lists its state in ``STATE`` (attribute names); the default
``state_dict``/``load_state_dict`` copy those attributes, and one holding a nested
detector (``measure.FlowCeasedMonitor``, ``measure.DischargeMonitor``) saves it through its
own pair.
"""
from __future__ import annotations

import copy
from typing import Any, ClassVar


class Operation:
    """Base of the attached operations (see the module docstring)."""

    name: ClassVar[str] = "operation"
    #: attribute names of the operation's own state (plain numbers, None, dicts of them)
    STATE: ClassVar[tuple[str, ...]] = ()
    #: True for an operation that changes the state it is called with (a force applied as a
    #: kick): the Simulation calls those after the ones that only look, so that a writer's
    #: frame at a step is the state before the kick (the first frame: the initial state)
    MODIFIES_STATE: ClassVar[bool] = False

    def attach(self, sim) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def state_dict(self) -> dict[str, Any]:
        """The operation's state: a dict of plain values (a deep copy)."""
        out = {}
        for k in self.STATE:
            v = getattr(self, k)
            out[k] = v.state_dict() if hasattr(v, "state_dict") else copy.deepcopy(v)
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Take back what ``state_dict`` gave (after ``attach``, before the run resumes)."""
        missing = set(self.STATE) - set(state)
        if missing:
            raise ValueError(f"{self.name}: state lacks {sorted(missing)}")
        for k in self.STATE:
            v = getattr(self, k)
            if hasattr(v, "load_state_dict"):
                v.load_state_dict(state[k])
            else:
                setattr(self, k, copy.deepcopy(state[k]))


def operations_state(operations) -> dict[str, dict]:
    """name → state of each operation (names must be distinct)."""
    out: dict[str, dict] = {}
    for op in operations:
        if op.name in out:
            raise ValueError(f"two operations named {op.name!r}")
        out[op.name] = op.state_dict()
    return out


def load_operations_state(operations, saved: dict[str, dict]) -> None:
    """Give each operation its state from ``operations_state``'s dict."""
    for op in operations:
        op.load_state_dict(saved[op.name])
