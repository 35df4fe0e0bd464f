"""The interface of RigidBody.fmu: the Newton-Euler body of components.rigid_body."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ...components.parameters import BODY_FIELDS, Parameters
from ...components.rigid_body import RigidBody, State, state_from_euler
from .checks import non_negative, positive
from .table import Interface, Row, Table, parameter_row

ROTORS = range(1, 5)
#: The body's Parameters fields that may be zero (the others must be > 0).
MAY_BE_ZERO = ("Jr", "t_ad", "r_ad")
#: Outputs: name, unit, description, what it is in quadcosim/components/ (the state: `RigidBody.advance`'s).
OUTPUTS = (
    ("x", "m", "position along inertial x", "position in the state"),
    ("y", "m", "position along inertial y", "position in the state"),
    ("z", "m", "height (inertial z, up)", "position in the state"),
    ("phi", "rad", "roll angle (ZYX Euler)", "`euler_angles` of the state"),
    ("theta", "rad", "pitch angle (ZYX Euler)", "`euler_angles` of the state"),
    ("psi", "rad", "yaw angle (ZYX Euler), unwrapped: continuous over turns", "`euler_angles`, `unwrap`"),
    ("vx", "m/s", "velocity along inertial x", "velocity in the state"),
    ("vy", "m/s", "velocity along inertial y", "velocity in the state"),
    ("vz", "m/s", "velocity along inertial z", "velocity in the state"),
    ("p", "rad/s", "body roll rate", "body rate in the state"),
    ("q", "rad/s", "body pitch rate", "body rate in the state"),
    ("r", "rad/s", "body yaw rate", "body rate in the state"),
    ("phi_dot", "rad/s", "roll angle rate (Eq. 22)", "`euler_rates` of the state"),
    ("theta_dot", "rad/s", "pitch angle rate (Eq. 22)", "`euler_rates` of the state"),
    ("psi_dot", "rad/s", "yaw angle rate (Eq. 22)", "`euler_rates` of the state"),
)
#: The initial state, in the order of `state_from_euler`'s arguments: name, unit, description.
INITIAL_STATE = (
    ("x0", "m", "initial x position"),
    ("y0", "m", "initial y position"),
    ("z0", "m", "initial height"),
    ("phi0", "rad", "initial roll angle"),
    ("theta0", "rad", "initial pitch angle"),
    ("psi0", "rad", "initial yaw angle"),
    ("vx0", "m/s", "initial velocity along inertial x"),
    ("vy0", "m/s", "initial velocity along inertial y"),
    ("vz0", "m/s", "initial velocity along inertial z"),
    ("p0", "rad/s", "initial body roll rate"),
    ("q0", "rad/s", "initial body pitch rate"),
    ("r0", "rad/s", "initial body yaw rate"),
)


def table(params: Parameters) -> Table:
    """The variables of RigidBody.fmu, start values from `params`."""
    return Table(
        (
            Row("w{i}", "Real", "input", "speed of rotor {i}", 0.0, unit="rad/s", index={"i": ROTORS},
                derivative_order=1, maps_to="`w` of `RigidBody.advance`"),
            *(Row(name, "Real", "output", description, 0.0, unit=unit, derivative_order=1, maps_to=maps_to)
              for name, unit, description, maps_to in OUTPUTS),
            Row("gyro_torque", "Real", "output",
                "magnitude of the rotor gyroscopic torque Jr Omega (q, -p, 0), rotor speeds of the last step",
                0.0, unit="N.m", init_depends=("w{i}",), derivative_order=1,
                maps_to="result of `RigidBody.gyro_torque`"),
            *(parameter_row(name, start=getattr(params, name), maps_to=f"`Parameters.{name}`",
                            check=non_negative if name in MAY_BE_ZERO else positive)
              for name in BODY_FIELDS),
            *(Row(name, "Real", "parameter", description, 0.0, unit=unit,
                  maps_to=f"`{name[:-1]}` of `state_from_euler`: the initial state")
              for name, unit, description in INITIAL_STATE),
            Row("rotor_reaction", "Boolean", "parameter",
                "the reaction torque Jr Omega' of accelerating rotors", True,
                maps_to="`RigidBody.rotor_reaction`"),
            Row("ground", "Boolean", "parameter", "an inelastic ground at z = 0", False,
                maps_to="`RigidBody.ground`"),
            Row("max_substep", "Real", "parameter", "largest internal RK4 substep", 1e-3, unit="s",
                check=positive, maps_to="`RigidBody.max_substep`"),
        )
    )  # fmt: skip


@dataclass(frozen=True)
class Body:
    """The configured rigid body and its initial state."""

    body: RigidBody
    state: State


def configure(values: Mapping[str, object], base: Parameters) -> Body:
    """The body of the values of every parameter (by variable name), body fields replacing `base`'s."""
    params = base.replace(**{name: values[name] for name in BODY_FIELDS})
    body = RigidBody(params, values["rotor_reaction"], values["max_substep"], values["ground"])
    return Body(body, state_from_euler(*(values[name] for name, *_ in INITIAL_STATE)))


RIGID_BODY = Interface("RigidBody", table, configure)
