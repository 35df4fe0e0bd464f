"""The FMU state (fmi2GetFMUstate, fmi2SetFMUstate, serialized as JSON by pythonfmu).

The state is the whole state: every variable, the time, whether the instance is initialized, the
pending errors, whether outputs are out of date, the rates of the inputs (derivatives.py) and each
slave's `state_attributes`: the names `_saved_names`, in that order.

pythonfmu 0.7.0's fmi2GetFMUstate keeps the object `_get_fmu_state` returns as the state, and
fmi2FreeFMUstate releases it; its fmi2SetFMUstate hands it to `_set_fmu_state`, as often as the host
restores it. So a save is one shallow copy of the instance's attribute dict (`vars(self)`), the
cheapest snapshot Python has, and a restore takes back the saved names alone: what the instance
holds besides (its physics objects, pythonfmu's bookkeeping) is not restored. A shallow copy is a
snapshot because every saved value is immutable (numbers, strings, tuples) but `errors`, a dict
changed in place, which a save and a restore copy: a subclass's `state_attributes` must be
immutable too. Serialized, a state is its saved names alone, as JSON.

A restore rebuilds the physics objects from the restored parameters (`build`), unless they are
already those of these very parameter values: built from the same objects, hence the same bits.
That holds because `build` reads the parameters alone and no step changes what it made, and every
build goes through `_build`, which records the parameters it was made from.
"""

from __future__ import annotations

import json
from operator import is_not, itemgetter

from .batched import values_of


def _thawed(value):
    """A state value as it was saved: JSON turns tuples into lists."""
    if isinstance(value, list):
        return tuple(_thawed(item) for item in value)
    if isinstance(value, dict):
        return {key: _thawed(item) for key, item in value.items()}
    return value


class SavedState:
    """pythonfmu's _get_fmu_state and _set_fmu_state of the whole state, and a build that is
    skipped when the parameters are those of the physics objects."""

    #: Attributes, besides the variables, that make up the state of a subclass (immutable values).
    state_attributes: tuple[str, ...] = ()

    def declare(self, table) -> None:
        super().declare(table)
        names = (*self.specs, "time", "initialized", "errors", "dirty", "input_rates", *self.state_attributes)
        self._saved_names = names  # the state's names, in the order they are serialized in
        self._saved_values = itemgetter(*names)  # of a state: its values, in that order
        parameters = [name for name, spec in self.specs.items() if spec.causality == "parameter"]
        self._parameter_values = values_of(parameters) if parameters else (lambda slave: ())
        self._built_from = None  # the parameter values of the physics objects (None: to be built)

    def _get_fmu_state(self) -> dict:
        state = self.__dict__.copy()
        state["errors"] = dict(self.errors)
        return state

    def _set_fmu_state(self, state: dict) -> None:
        self.__dict__.update(zip(self._saved_names, self._saved_values(state)))
        self.errors = dict(state["errors"])  # the live errors change in place: never the state's
        if self.initialized:
            self._guarded("restore", self._build)

    def _build(self) -> None:
        """`build`, unless the physics objects were built from the very objects the parameters
        hold now (so from the same values, bit for bit)."""
        values = self._parameter_values(self)
        if self._built_from is None or any(map(is_not, values, self._built_from)):
            self._built_from = None  # until the build succeeds
            self.build()
            self._built_from = values

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps({name: state[name] for name in state["_saved_names"]}).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict:
        """The state as `_get_fmu_state` made it: its saved names, with tuples again."""
        restored = _thawed(json.loads(state.decode("utf-8")))
        restored["_saved_names"] = tuple(restored)
        return restored
