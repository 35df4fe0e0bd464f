"""The interface of Controller.fmu: the PD attitude control with mixing of components.controller."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from ...components import phases
from ...components.controller import ANGLE_UNITS, Controller
from ...components.parameters import GAIN_FIELDS, Parameters
from .checks import between, non_negative, one_of
from .table import Interface, Row, Table, parameter_row

ROLL = ("phi", "phi_dot", "phi_ref")
PITCH = ("theta", "theta_dot", "theta_ref")
YAW = ("psi", "psi_dot", "psi_ref")
REFERENCES = ("phi_ref", "theta_ref", "psi_ref")
#: Inputs, in the order of `Controller.outputs`' arguments: name, unit, description.
INPUTS = (
    ("phi", "rad", "measured roll angle"),
    ("theta", "rad", "measured pitch angle"),
    ("psi", "rad", "measured yaw angle"),
    ("phi_dot", "rad/s", "measured roll angle rate"),
    ("theta_dot", "rad/s", "measured pitch angle rate"),
    ("psi_dot", "rad/s", "measured yaw angle rate"),
    ("phi_ref", "rad", "roll angle reference"),
    ("theta_ref", "rad", "pitch angle reference"),
    ("psi_ref", "rad", "yaw angle reference"),
)
#: Outputs [V] and the inputs each depends on directly (V = mix(U), then clamped).
OUTPUTS = (
    ("V1", "voltage of motor 1, (U4 + 2 U1 + U3) / 4 clamped to [0, V_max]", ROLL + YAW),
    ("V2", "voltage of motor 2, (U4 - 2 U2 - U3) / 4 clamped to [0, V_max]", PITCH + YAW),
    ("V3", "voltage of motor 3, (U4 - 2 U1 + U3) / 4 clamped to [0, V_max]", ROLL + YAW),
    ("V4", "voltage of motor 4, (U4 + 2 U2 - U3) / 4 clamped to [0, V_max]", PITCH + YAW),
    ("U1", "roll virtual input V1 - V3: PD on phi plus U1_ff, before clamping", ROLL),
    ("U2", "pitch virtual input V4 - V2: PD on theta plus U2_ff, before clamping", PITCH),
    ("U3", "yaw virtual input V1 - V2 + V3 - V4: PD on psi plus U3_ff, before clamping", YAW),
    ("U4", "collective virtual input V1 + V2 + V3 + V4: U4_trim + U4_ff", ()),
)
#: The fields of the law, each a parameter of the same name.
FIELDS = tuple(field.name for field in dataclasses.fields(Controller))
N_PHASES = len(phases.PHASES)


def table(params: Parameters) -> Table:
    """The variables of Controller.fmu, start values from `params` (U4_trim: 4 x the hover voltage)."""
    law = Controller.from_parameters(params)
    return Table(
        (
            *(Row(name, "Real", "input", description, 0.0, unit=unit, derivative_order=1,
                  maps_to=f"`{name}` of `Controller.outputs`")
              for name, unit, description in INPUTS),
            *(Row(name, "Real", "output", description, 0.0, unit="V", depends=depends, derivative_order=1,
                  maps_to="result of `Controller.outputs`")
              for name, description, depends in OUTPUTS),
            Row("phase", "Integer", "output", f"commanded movement phase 1..{N_PHASES} (Table 1 order)",
                phases.HOVER, minimum=1, maximum=N_PHASES, depends=REFERENCES,
                maps_to="result of `Controller.phase`"),
            *(parameter_row(name, then="; per rad when angle_unit = rad", start=getattr(law, name),
                            tunable=True, maps_to=f"`Controller.{name}`")
              for name in GAIN_FIELDS),
            Row("angle_unit", "String", "parameter", "unit the gains act on: deg (the paper's) or rad",
                law.angle_unit, check=one_of(*ANGLE_UNITS), maps_to="`Controller.angle_unit`"),
            Row("U4_trim", "Real", "parameter", "collective voltage in hover (4 x the hover voltage)",
                law.U4_trim, unit="V", tunable=True, maps_to="`Controller.U4_trim`"),
            Row("U{i}_ff", "Real", "parameter", "open-loop offset added to U{i}", 0.0, unit="V", tunable=True,
                index={"i": range(1, 5)}, maps_to="`Controller.U1_ff`..`U4_ff`"),
            Row("V_max", "Real", "parameter", "clamp of the motor voltages", law.V_max, unit="V",
                tunable=True, check=non_negative, minimum=0.0, maps_to="`Controller.V_max`"),
            Row("phase_cmd", "Integer", "parameter",
                f"0: derive the phase from references and offsets; 1..{N_PHASES}: command this phase",
                0, tunable=True, check=between(0, N_PHASES), minimum=0, maximum=N_PHASES,
                maps_to="`Controller.phase_cmd`"),
        )
    )  # fmt: skip


@dataclass(frozen=True)
class Control:
    """The configured law and the references (phi_ref, theta_ref, psi_ref) [rad] it starts with."""

    controller: Controller
    references: tuple[float, float, float]


def configure(values: Mapping[str, object], base: Parameters) -> Control:
    """The law of the values of every parameter and of the references (by variable name).

    `base` is not read: every field of the law is a parameter.
    """
    law = Controller(**{name: values[name] for name in FIELDS})
    return Control(law, tuple(values[name] for name in REFERENCES))


CONTROLLER = Interface("Controller", table, configure, configured_inputs=REFERENCES)
