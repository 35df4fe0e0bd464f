"""Input rates and output derivatives, through partner variables.

pythonfmu 0.7.0's library answers fmi2SetRealInputDerivatives and fmi2GetRealOutputDerivatives
with fmi2Error and never calls Python. An FMU built with a C compiler at hand carries a library of
ours in front of it (quadcosim/fmus/shim/shim.c) that turns the two calls into fmi2SetReal and fmi2GetReal
of partner variables: one per variable of the interface table with derivatives
(`derivative_order`), declared after the table's variables and left out of the modelDescription.
The partner of the k-th such variable (in table order) has value reference len(table) + k:
`partners` is the one place that says so, for the slave and for the shim's header.

Semantics (those of the native propulsion, quadcosim/fmus/native/propulsion.c): the rate of an input stays
until another is set (fmi2SetReal of the input does not reset it); over a step the input is the
ramp u + rate (t - t_i), and after the step it has moved along its ramp; rates of 0 (the start,
and after fmi2Reset) are the constant step bit for bit; the rates are part of the FMU state. The
derivative of an output is its time derivative now, from the current inputs and their rates.
"""

from __future__ import annotations

import math

from pythonfmu import Real
from pythonfmu.enums import Fmi2Causality, Fmi2Variability

from ..interface.table import Table, Variable


def partners(table: Table) -> tuple[tuple[Variable, int], ...]:
    """(variable, value reference of its partner) of each variable with derivatives, in table order."""
    differentiable = [v for v in table.variables if v.derivative_order > 0]
    return tuple((v, len(table.variables) + k) for k, v in enumerate(differentiable))


class Derivatives:
    """The partners of a slave, the rates of its inputs, and the derivatives of its outputs.

    A subclass reads `ramps()` in `advance` and implements `output_derivatives`.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.input_rates: tuple[float, ...] = ()  # the rate of each input with derivatives [unit/s]
        self.interpolated: tuple[str, ...] = ()  # those inputs, in table order
        self.differentiated: tuple[str, ...] = ()  # the outputs with derivatives, in table order
        self._rate_of: dict[int, int] = {}  # partner value reference -> index in input_rates
        self._derivative_of: dict[int, str] = {}  # partner value reference -> output name

    def declare(self, table: Table) -> None:
        super().declare(table)
        for variable, vr in partners(table):
            self._declare_partner(variable, vr)
        self.input_rates = (0.0,) * len(self.interpolated)

    def _declare_partner(self, variable: Variable, vr: int) -> None:
        name = variable.name
        if variable.causality == "input":
            index = len(self.interpolated)
            self.interpolated += (name,)
            self._rate_of[vr] = index
            getter, setter = (lambda: self.input_rates[index]), (lambda value: self._set_rates([vr], [value]))
        else:
            self.differentiated += (name,)
            self._derivative_of[vr] = name
            getter, setter = (lambda: self._derivatives()[name]), (lambda value: self._refuse_output(name))
        partner = Real(f"der({name})", causality=Fmi2Causality[variable.causality],
                       variability=Fmi2Variability.continuous, getter=getter, setter=setter)  # fmt: skip
        self.register_variable(partner, nested=False)
        if partner.value_reference != vr:
            raise RuntimeError(f"der({name}): the partners must follow the table's variables")

    def ramps(self) -> tuple[float, ...] | None:
        """The rates of the inputs with derivatives (`interpolated` order), or None when all are 0."""
        return self.input_rates if any(self.input_rates) else None

    def output_derivatives(self) -> dict[str, float]:
        """The time derivative now of each output with derivatives, by name."""
        raise NotImplementedError

    def _set_rates(self, vrs: list[int], values: list[float]) -> None:
        rates = list(self.input_rates)
        for vr, value in zip(vrs, values):
            name = self.interpolated[self._rate_of[vr]]
            if math.isfinite(value):
                rates[self._rate_of[vr]] = float(value)
            else:  # the shim refuses these; a host that sets the partner itself is told
                self.report(f"the rate of {name} = {value!r} refused: not finite")
        self.input_rates = tuple(rates)

    def _derivatives(self) -> dict[str, float]:
        """`output_derivatives` with the outputs up to date; NaN (the shim's fmi2Error) when it fails."""
        if self.dirty and (self.feedthrough or not self.initialized):
            self._refresh()
        try:
            return self.output_derivatives()
        except Exception as error:  # noqa: BLE001 - a getter must not raise (fmi2Fatal)
            self.report(f"output derivatives failed: {type(error).__name__}: {error}")
            return dict.fromkeys(self.differentiated, math.nan)

    # Reached for lists of partners only (BatchedAccess takes every list of the table's variables)
    def get_real(self, vrs: list[int]) -> list[float]:
        if vrs and all(vr in self._derivative_of for vr in vrs):
            derivatives = self._derivatives()
            return [derivatives[self._derivative_of[vr]] for vr in vrs]
        return super().get_real(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs and all(vr in self._rate_of for vr in vrs):
            self._set_rates(vrs, values)
        else:
            super().set_real(vrs, values)
