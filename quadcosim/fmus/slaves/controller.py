"""The slave class of Controller.fmu: the PD attitude controller with mixing of components.controller.

Its variables and their meaning are the interface table of quadcosim/fmus/interface/controller.py. The FMU's
script (quadcosim/fmus/quadcosim_controller_fmu.py) only imports it: see quadcosim/fmus/slaves/__init__.py.
"""

from operator import attrgetter

from ...components.parameters import load_parameters
from ..interface.controller import CONTROLLER, FIELDS, INPUTS
from ..runtime.base import SlaveBase, once

LAW_FIELDS = attrgetter(*FIELDS)  # the law's parameters, in its field order
INPUT_NAMES = tuple(name for name, *_ in INPUTS)  # in the order of Controller.outputs' arguments
INPUT_VALUES = attrgetter(*INPUT_NAMES)


class Controller(SlaveBase):
    """PD control of roll, pitch and yaw through the virtual inputs (Eqs. 28-30, Table 7)."""

    description = (
        "PD attitude controller of Norouzi Ghazbi et al. (Eqs. 28-30, Table 7): U1 = Kp1 (phi_ref - phi) "
        "- Kd1 phi_dot + U1_ff, likewise U2 on theta and U3 on psi (angles in angle_unit), "
        "U4 = U4_trim + U4_ff; V = mix(U) clamped to [0, V_max]; the movement phase follows the "
        "references and offsets unless phase_cmd sets it. Algebraic: outputs depend directly on inputs."
    )
    feedthrough = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.defaults = once("parameters", load_parameters)
        self.law_fields = None  # the parameters `self.law` was made from (evaluate)
        self.declare(CONTROLLER.table(self.defaults))

    def evaluate(self) -> None:
        fields = LAW_FIELDS(self)
        if fields != self.law_fields:  # a parameter changed since the law was made (or no law yet)
            self.law, self.law_fields = CONTROLLER.configure(vars(self), self.defaults).controller, fields
        values = self.law.outputs(*INPUT_VALUES(self))
        (self.V1, self.V2, self.V3, self.V4, self.U1, self.U2, self.U3, self.U4, self.phase) = values

    def advance(self, h: float) -> None:
        """Nothing to integrate: the outputs follow the inputs (evaluated when read), which move
        along their ramps."""
        rates = self.ramps()
        if rates is not None:
            for name, value, rate in zip(INPUT_NAMES, INPUT_VALUES(self), rates):
                if rate:
                    setattr(self, name, value + rate * h)
            self.dirty = True

    def output_derivatives(self) -> dict[str, float]:
        """V1'..V4', U1'..U4' [V/s] now: `Controller.output_rates` of the inputs and their rates."""
        return dict(zip(self.differentiated, self.law.output_rates(INPUT_VALUES(self), self.input_rates)))
