"""The slave class of Propulsion.fmu: the four switched first-order DC motors of components.propulsion.

Its variables and their meaning are the interface table of quadcosim/fmus/interface/propulsion.py. The FMU's
script (quadcosim/fmus/quadcosim_propulsion_fmu.py) only imports it: see quadcosim/fmus/slaves/__init__.py.
"""

from ...components.parameters import load_parameters
from ..interface.propulsion import PROPULSION
from ..runtime.base import SlaveBase, once


class Propulsion(SlaveBase):
    """Four DC motors of Norouzi Ghazbi et al., w' = -a w + K V, switched between Table 5's models."""

    description = (
        "Four first-order DC motors w_i' = -a w_i + K V_i (Norouzi Ghazbi et al., Tables 3-5), "
        "V_i clamped to [0, V_max], w_i >= 0, solved exactly over each step. At the start of each "
        "step every rotor takes a Table 5 model (K, a): by the commanded phase (phaseP_modelI), by "
        "its speed with hysteresis, or interpolated in speed. No direct feedthrough."
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.defaults = once("parameters", load_parameters)
        self.declare(PROPULSION.table(self.defaults))

    def _outputs(self, w, models) -> None:
        self.w1, self.w2, self.w3, self.w4 = w
        self.model1, self.model2, self.model3, self.model4 = models

    def _models(self):
        """(models, K, a) of each rotor for the step from now: `Propulsion.select`."""
        w = (self.w1, self.w2, self.w3, self.w4)
        return self.motors.select(w, self.phase, (self.model1, self.model2, self.model3, self.model4))

    def build(self) -> None:
        setup = PROPULSION.configure(vars(self), self.defaults)  # V_max is passed to each step: it is tunable
        self.motors, self.w0 = setup.propulsion, setup.w0

    def evaluate(self) -> None:
        self._outputs(self.w0, self.motors.initial_models(self.w0, self.phase))

    def advance(self, h: float) -> None:
        w, V, dV = (self.w1, self.w2, self.w3, self.w4), (self.V1, self.V2, self.V3, self.V4), self.ramps()
        models, K, a = self._models()
        w = self.motors.advance(w, V, K, a, h, self.V_max, dV)
        if dV is not None:  # each voltage moves along its ramp
            self.V1, self.V2, self.V3, self.V4 = (v + r * h if r else v for v, r in zip(V, dV))
        self._outputs(w, models)

    def output_derivatives(self) -> dict[str, float]:
        """w' = -a w + K clamp(V) [rad/s^2] of each rotor now, with the model the next step starts with."""
        _, K, a = self._models()
        w, V = (self.w1, self.w2, self.w3, self.w4), (self.V1, self.V2, self.V3, self.V4)
        return dict(zip(self.differentiated, self.motors.rates(w, V, K, a, self.V_max)))
