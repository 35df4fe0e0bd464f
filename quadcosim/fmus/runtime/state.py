"""The FMU state (fmi2GetFMUstate, fmi2SetFMUstate, serialized as JSON by pythonfmu).

The state is the whole state: every variable, the time, whether the instance is initialized, the
pending errors, whether outputs are out of date, the rates of the inputs (derivatives.py) and each
slave's `state_attributes`. Restoring it rebuilds the physics objects from the restored parameters.
"""

from __future__ import annotations


def _thawed(value):
    """A state value as it was saved: JSON turns tuples into lists."""
    if isinstance(value, list):
        return tuple(_thawed(item) for item in value)
    if isinstance(value, dict):
        return {key: _thawed(item) for key, item in value.items()}
    return value


class SavedState:
    """pythonfmu's _get_fmu_state and _set_fmu_state of the whole state."""

    #: Attributes, besides the variables, that make up the state of a subclass.
    state_attributes: tuple[str, ...] = ()

    def _state_names(self) -> list[str]:
        return [*self.specs, "time", "initialized", "errors", "dirty", "input_rates", *self.state_attributes]

    def _get_fmu_state(self) -> dict:
        state = {name: getattr(self, name) for name in self._state_names()}
        state["errors"] = dict(self.errors)
        return state

    def _set_fmu_state(self, state: dict) -> None:
        for name in self._state_names():
            setattr(self, name, _thawed(state[name]))
        if self.initialized:
            self._guarded("restore", self.build)
