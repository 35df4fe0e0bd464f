"""Checked values: a setter never raises.

A bad value (non-finite Real, out-of-range Integer, unknown String: the interface table's check)
is refused, the last good value is kept, an error naming the variable and the value is logged,
and it stays pending in `errors` (every doStep returns fmi2Discard) until the variable gets a good
value. Outputs are evaluated when read while they are out of date (`dirty`); an exception of the
evaluation becomes a pending error too.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pythonfmu.enums import Fmi2Status


class CheckedValues:
    """Values set through pythonfmu's per-variable setters, and outputs evaluated when read."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.errors: dict[str, str] = {}  # variable (or what failed) -> why, pending until fixed
        self.dirty = True  # outputs are out of date with the inputs and parameters

    def report(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        """Log through the FMI logger, with the category of `status`."""
        self.log(message, status, f"logStatus{status.name.capitalize()}")

    def _set(self, name: str, value) -> None:
        spec = self.specs[name]
        if spec.causality == "parameter" and not spec.tunable and self.initialized:
            self.refuse(f"{name} = {value!r} ignored: a fixed parameter cannot change after initialization")
            return
        reason = None
        if isinstance(value, float) and not math.isfinite(value):
            reason = "not finite"
        elif spec.check is not None:
            reason = spec.check(value)
        if reason is not None:
            self.errors[name] = f"{name} = {value!r} refused: {reason}"
            self.report(f"{self.errors[name]} (the previous value {getattr(self, name)!r} is kept)")
            return
        self.errors.pop(name, None)
        setattr(self, name, value)
        self.dirty = True

    def _refuse_output(self, name: str) -> None:
        self.report(f"{name} is an output and cannot be set")

    def _output(self, name: str):
        if self.dirty and (self.feedthrough or not self.initialized):
            self._refresh()
        return getattr(self, name)

    def _guarded(self, what: str, action: Callable[[], None]) -> bool:
        """Run `action`; an exception becomes a pending error under `what`, logged."""
        try:
            action()
        except Exception as error:  # noqa: BLE001 - any error must reach the host as a message
            self.errors[what] = f"{what} failed: {type(error).__name__}: {error}"
            self.report(self.errors[what])
            return False
        self.errors.pop(what, None)
        return True

    def _refresh(self) -> None:
        def refresh():
            if not self.initialized:
                self._build()  # state.py: known to the next restore
            self.evaluate()

        self._guarded("evaluation", refresh)
        self.dirty = False
