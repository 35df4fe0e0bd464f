"""Calls in the wrong state, and doStep guarded.

pythonfmu's setters can only answer fmi2OK or fmi2Fatal, and any exception becomes fmi2Fatal,
after which the instance is freed. So a call in the wrong state (a fixed parameter set after
initialization, doStep before initialization or after fmi2Terminate) is refused and logged and
the next doStep returns fmi2Discard; doStep checks the step size and the communication point, and
turns any exception of the physics into a logged fmi2Discard with the state of before the step.
"""

from __future__ import annotations

import math

#: Relative tolerance on the communication point a host passes to doStep (hosts count time in
#: their own units: libcosim in integer nanoseconds).
TIME_TOLERANCE = 1e-9
_INF = math.inf


class Lifecycle:
    """The FMI calls that move an instance through its states, and the refusals they lead to."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0  # the communication point the FMU is at [s]
        self.initialized = False
        self.terminated = False
        self.refused: list[str] = []  # calls refused in the wrong state, told by the next doStep

    def refuse(self, message: str) -> None:
        """Refuse a call made in the wrong state: log it, and discard the next doStep with it."""
        self.refused.append(message)
        self.report(message)

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        if math.isfinite(start_time):
            self.time = start_time
        else:
            self.errors["startTime"] = f"startTime = {start_time!r} refused: not finite"
            self.report(self.errors["startTime"])

    def exit_initialization_mode(self):
        self.dirty = True
        self._refresh()
        self.initialized = True

    def terminate(self):
        self.terminated = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        t = self.time
        if (  # the usual step, which `_step_problem` would pass, checked at a third of its cost
            self.initialized
            and not (self.terminated or self.errors or self.refused)
            and 0.0 < step_size < _INF
            and abs(current_time - t) <= TIME_TOLERANCE * (t if t > 1.0 else -t if t < -1.0 else 1.0)
        ):
            problem = None
        else:
            problem = self._step_problem(current_time, step_size)
        if problem is None:
            state = self.__dict__
            before = state.copy()  # the values are immutable: a shallow copy is a snapshot
            try:
                self.advance(step_size)
            except Exception as error:  # noqa: BLE001 - fmi2Discard, never fmi2Fatal
                state.update(before)
                problem = f"unexpected {type(error).__name__}: {error}"
            else:
                self.time = current_time + step_size
                return True
        self.report(f"doStep(t = {current_time!r}, h = {step_size!r}) discarded: {problem}")
        return False

    def _step_problem(self, current_time: float, step_size: float) -> str | None:
        if not self.initialized:
            return "called before exitInitializationMode"
        if self.terminated:
            return "called after fmi2Terminate"
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"communicationStepSize = {step_size!r} refused: must be finite and > 0"
        tolerance = TIME_TOLERANCE * max(1.0, abs(self.time))
        if not (math.isfinite(current_time) and abs(current_time - self.time) <= tolerance):
            return f"currentCommunicationPoint = {current_time!r} refused: the FMU is at t = {self.time!r}"
        if self.errors or self.refused:
            problem = "; ".join([*self.errors.values(), *self.refused])
            self.refused.clear()  # a refused call is told once
            return problem
        return None
