"""Manipulators change values while a run goes on; the scenario manager applies timed events and
input tables."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..fmi.instance import Instance
from ..systems.inputs import InputTable
from ..systems.system import Endpoint


@dataclass(frozen=True)
class Event:
    """At `time` [s], set `target` (an input or a tunable parameter) to `value`."""

    time: float
    target: Endpoint
    value: object


class ScenarioManager:
    """Applies events in time order at the first communication point at or after their time, and
    the input tables' values at every communication point.

    Fixed-step masters meet an event at the first grid point t >= time (to within 1e-9 of a
    step); the adaptive master shortens its step to land on it exactly (`next_time`). With input
    tables the manager is due at every point (`every_point`): an input set at t_k holds over the
    step from t_k, as fmpy sets its inputs before each step.
    """

    def __init__(self, events: list[Event], inputs: tuple[InputTable, ...] = ()):
        self.events = sorted(events, key=lambda e: e.time)
        self.applied = 0
        self.next_time = self.events[0].time if self.events else math.inf
        self.inputs = tuple(inputs)
        self.every_point = bool(self.inputs)

    def start(self, slaves: dict[str, Instance], step: float) -> None:
        """Bind to the instances the events set.

        Parameters:
            slaves: instance name -> its Instance.
            step: the macro step [s]; an event is met to within 1e-9 of it.
        """
        self.slaves = slaves
        self.slack = 1e-9 * step
        self._setters = []  # (table, its columns of one instance, that instance's batched setter)
        for table in self.inputs:
            columns: dict[str, list[int]] = {}
            for k, signal in enumerate(table.signals):
                columns.setdefault(signal.target.instance, []).append(k)
            for instance, ks in columns.items():
                setter = slaves[instance].setter([table.signals[k].target.variable for k in ks])
                self._setters.append((table, ks, setter))

    def due(self, t: float) -> bool:
        """Whether the next event is due at t.

        Parameters:
            t: the communication point [s].

        Returns:
            True when t is at or past the next event's time (to within 1e-9 of a step), or
            there are input tables.
        """
        return self.every_point or t >= self.next_time - self.slack

    def position(self) -> int:
        """How many events were applied (for `seek`, after a restored Simulation state)."""
        return self.applied

    def seek(self, applied: int) -> None:
        """Back to a `position` taken before: the events after it are due again.

        Parameters:
            applied: what `position` returned.
        """
        self.applied = applied
        self.next_time = self.events[applied].time if applied < len(self.events) else math.inf

    def apply(self, t: float) -> None:
        """Apply every event due at t, then the input tables' values at t.

        Parameters:
            t: the communication point [s].
        """
        while self.applied < len(self.events) and t >= self.events[self.applied].time - self.slack:
            event = self.events[self.applied]
            self.slaves[event.target.instance].set_value(event.target.variable, event.value)
            self.applied += 1
        self.next_time = self.events[self.applied].time if self.applied < len(self.events) else math.inf
        for table, ks, setter in self._setters:
            values = table.values(t, self.slack)
            setter([values[k] for k in ks])
