"""Get and set of a list of value references in one go.

pythonfmu's own get_*/set_* call one getter or setter per value; a host asks for the same value
references every step, so each list is resolved once into one attrgetter (get) or the names of
plain inputs (set). Values and messages are those of pythonfmu's path, which takes over for
anything else (outputs set, a bad value, an unknown value reference).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from operator import attrgetter

from pythonfmu import Integer, Real


def values_of(names: list[str]) -> Callable[[object], tuple]:
    """A function of a slave: the values of its attributes `names`, as a tuple."""
    if len(names) == 1:
        name = names[0]
        return lambda slave: (getattr(slave, name),)
    return attrgetter(*names)


class BatchedAccess:
    """get_real, get_integer, set_real and set_integer of whole lists."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._batches: dict[tuple, tuple] = {}  # (type, value references) -> how to get or set them

    def _batch(self, kind: type, vrs: list[int]) -> tuple:
        """(attrgetter of the variables, any output among them, (names, checks) if all are inputs)."""
        key = (kind, tuple(vrs))
        batch = self._batches.get(key)
        if batch is None:
            variables = [self.vars[vr] for vr in vrs]
            if not variables or not all(isinstance(v, kind) and v.name in self.specs for v in variables):
                return None  # pythonfmu's path: nothing to do, its TypeError, or partners (derivatives.py)
            names = [v.name for v in variables]
            specs = [self.specs[name] for name in names]
            inputs = all(spec.causality == "input" for spec in specs)
            checked = any(spec.check is not None for spec in specs)
            checks = tuple(spec.check for spec in specs) if checked else ()  # () when none is checked
            batch = (
                values_of(names),
                any(spec.causality == "output" for spec in specs),
                (tuple(names), checks) if inputs else None,
            )
            if len(self._batches) > 256:  # a host that asks for ever new lists
                self._batches.clear()
            self._batches[key] = batch
        return batch

    def _get(self, kind: type, convert: type, vrs: list[int]) -> list | None:
        batch = self._batch(kind, vrs)
        if batch is None:
            return None
        values, outputs, _ = batch
        if outputs and self.dirty and (self.feedthrough or not self.initialized):
            self._refresh()
        return list(map(convert, values(self)))

    def _set_inputs(self, kind: type, vrs: list[int], values: list) -> bool:
        """Set inputs in one go; False when pythonfmu's path must (not all inputs, or a bad value)."""
        batch = self._batch(kind, vrs)
        inputs = None if batch is None else batch[2]
        if inputs is None or (kind is Real and not all(map(math.isfinite, values))):
            return False
        names, checks = inputs
        if checks and any(check is not None and check(v) is not None for check, v in zip(checks, values)):
            return False
        self.__dict__.update(zip(names, values))
        if self.errors:
            for name in names:
                self.errors.pop(name, None)
        self.dirty = True
        return True

    def get_real(self, vrs: list[int]) -> list[float]:
        values = self._get(Real, float, vrs)
        return super().get_real(vrs) if values is None else values

    def get_integer(self, vrs: list[int]) -> list[int]:
        values = self._get(Integer, int, vrs)
        return super().get_integer(vrs) if values is None else values

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if not self._set_inputs(Real, vrs, values):
            super().set_real(vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        if not self._set_inputs(Integer, vrs, values):
            super().set_integer(vrs, values)
