"""PD attitude control through the virtual inputs (Eqs. 28-30, Table 7) and the voltage mixing.

Virtual inputs: U1 = V1 - V3, U2 = V4 - V2, U3 = V1 - V2 + V3 - V4, U4 = V1 + V2 + V3 + V4 [V].
The PD acts on angle errors and Euler rates (the references' rates are zero):
  U1 = Kp1 (phi_ref - phi) - Kd1 phi_dot, and likewise U2 on theta, U3 on psi,
with angles and rates converted to `angle_unit` first (the paper's gains are per degree).
U4 = U4_trim (collective voltage in hover) and each U_i gets its open-loop offset U_i_ff.
The law is linear, so the outputs' time derivatives follow from the inputs' (`output_rates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import phases as ph
from .parameters import Parameters
from .propulsion import clamp_voltage, voltage_rate
from .trim import hover_voltage

#: Factor that turns radians into each supported angle unit.
ANGLE_UNITS = {"deg": 180.0 / math.pi, "rad": 1.0}


def mix(U1: float, U2: float, U3: float, U4: float) -> tuple[float, float, float, float]:
    """Motor voltages of the virtual inputs (inverse of `unmix`), before clamping.

    Parameters:
        U1: the first virtual input [V].
        U2: the second [V].
        U3: the third [V].
        U4: the fourth [V].

    Returns:
        (V1, V2, V3, V4) [V].
    """
    return (
        (U4 + 2.0 * U1 + U3) / 4.0,
        (U4 - 2.0 * U2 - U3) / 4.0,
        (U4 - 2.0 * U1 + U3) / 4.0,
        (U4 + 2.0 * U2 - U3) / 4.0,
    )


def unmix(V1: float, V2: float, V3: float, V4: float) -> tuple[float, float, float, float]:
    """Virtual inputs of the motor voltages.

    Parameters:
        V1: the voltage of motor 1 [V].
        V2: of motor 2 [V].
        V3: of motor 3 [V].
        V4: of motor 4 [V].

    Returns:
        (U1, U2, U3, U4) [V].
    """
    return (V1 - V3, V4 - V2, V1 - V2 + V3 - V4, V1 + V2 + V3 + V4)


@dataclass
class Controller:
    """The three PD laws with feed-forward, mixing and clamping; the gains are Table 7's."""

    Kp1: float
    Kd1: float
    Kp2: float
    Kd2: float
    Kp3: float
    Kd3: float
    U4_trim: float  # collective voltage in hover [V]
    V_max: float  # clamp of the motor voltages [V]
    angle_unit: str = "deg"
    U1_ff: float = 0.0
    U2_ff: float = 0.0
    U3_ff: float = 0.0
    U4_ff: float = 0.0
    phase_cmd: int = 0  # 0: derive the phase from references and offsets; 1..8: this phase

    @classmethod
    def from_parameters(cls, params: Parameters, **changes) -> Controller:
        """The paper's controller: Table 7 gains, U4_trim = 4 x the hover voltage.

        Parameters:
            params: the Parameters.
            **changes: fields of the Controller to set otherwise.

        Returns:
            The Controller.
        """
        values = dict(
            Kp1=params.Kp1,
            Kd1=params.Kd1,
            Kp2=params.Kp2,
            Kd2=params.Kd2,
            Kp3=params.Kp3,
            Kd3=params.Kd3,
            U4_trim=4.0 * hover_voltage(params),
            V_max=params.V_max,
        )
        values.update(changes)
        return cls(**values)

    def virtual_inputs(
        self, phi, theta, psi, phi_dot, theta_dot, psi_dot, phi_ref=0.0, theta_ref=0.0, psi_ref=0.0
    ) -> tuple[float, float, float, float]:
        """U1..U4 from measured angles and Euler rates and the references.

        Parameters:
            phi: the roll angle [rad].
            theta: the pitch angle [rad].
            psi: the yaw angle [rad].
            phi_dot: the roll rate [rad/s].
            theta_dot: the pitch rate [rad/s].
            psi_dot: the yaw rate [rad/s].
            phi_ref: the roll reference [rad].
            theta_ref: the pitch reference [rad].
            psi_ref: the yaw reference [rad].

        Returns:
            (U1, U2, U3, U4) [V].
        """
        k = ANGLE_UNITS[self.angle_unit]
        U1 = k * (self.Kp1 * (phi_ref - phi) - self.Kd1 * phi_dot) + self.U1_ff
        U2 = k * (self.Kp2 * (theta_ref - theta) - self.Kd2 * theta_dot) + self.U2_ff
        U3 = k * (self.Kp3 * (psi_ref - psi) - self.Kd3 * psi_dot) + self.U3_ff
        return U1, U2, U3, self.U4_trim + self.U4_ff

    def phase(self, phi_ref=0.0, theta_ref=0.0, psi_ref=0.0) -> int:
        """The commanded movement phase: `phase_cmd`, or derived from references and offsets.

        Parameters:
            phi_ref: the roll reference [rad].
            theta_ref: the pitch reference [rad].
            psi_ref: the yaw reference [rad].

        Returns:
            The phase 1..8.
        """
        if self.phase_cmd:
            return self.phase_cmd
        if theta_ref != 0.0:
            return ph.X_TRANSLATION
        if phi_ref != 0.0:
            return ph.Y_TRANSLATION
        if self.U4_ff > 0.0:
            return ph.CLIMB
        if self.U4_ff < 0.0:
            return ph.DESCEND
        if self.U2_ff != 0.0:
            return ph.PITCH_ROTATION
        if self.U1_ff != 0.0:
            return ph.ROLL_ROTATION
        if self.U3_ff != 0.0 or psi_ref != 0.0:
            return ph.YAW_ROTATION
        return ph.HOVER

    def outputs(self, phi, theta, psi, phi_dot, theta_dot, psi_dot, phi_ref=0.0, theta_ref=0.0, psi_ref=0.0):
        """The controller's outputs: clamped voltages, virtual inputs and phase.

        Parameters:
            phi: the roll angle [rad].
            theta: the pitch angle [rad].
            psi: the yaw angle [rad].
            phi_dot: the roll rate [rad/s].
            theta_dot: the pitch rate [rad/s].
            psi_dot: the yaw rate [rad/s].
            phi_ref: the roll reference [rad].
            theta_ref: the pitch reference [rad].
            psi_ref: the yaw reference [rad].

        Returns:
            (V1, V2, V3, V4, U1, U2, U3, U4, phase): clamped voltages [V], virtual inputs [V], phase.
        """
        U = self.virtual_inputs(phi, theta, psi, phi_dot, theta_dot, psi_dot, phi_ref, theta_ref, psi_ref)
        V = mix(*U)
        V_max = self.V_max
        return (
            clamp_voltage(V[0], V_max),
            clamp_voltage(V[1], V_max),
            clamp_voltage(V[2], V_max),
            clamp_voltage(V[3], V_max),
            U[0],
            U[1],
            U[2],
            U[3],
            self.phase(phi_ref, theta_ref, psi_ref),
        )

    def output_rates(self, inputs, input_rates):
        """Time derivatives of the outputs.

        A voltage clamped at 0 or V_max has rate 0 (see `voltage_rate`).

        Parameters:
            inputs: the arguments of `outputs` (phi, theta, psi [rad], phi_dot, theta_dot, psi_dot
                [rad/s], phi_ref, theta_ref, psi_ref [rad]).
            input_rates: their time derivatives (the Euler rates, the Euler accelerations [rad/s^2],
                the references' rates).

        Returns:
            (V1'..V4', U1'..U4') [V/s].
        """
        k = ANGLE_UNITS[self.angle_unit]
        d_phi, d_theta, d_psi, dd_phi, dd_theta, dd_psi, d_phi_ref, d_theta_ref, d_psi_ref = input_rates
        dU = (
            k * (self.Kp1 * (d_phi_ref - d_phi) - self.Kd1 * dd_phi),
            k * (self.Kp2 * (d_theta_ref - d_theta) - self.Kd2 * dd_theta),
            k * (self.Kp3 * (d_psi_ref - d_psi) - self.Kd3 * dd_psi),
            0.0,
        )
        V = mix(*self.virtual_inputs(*inputs))
        dV = mix(*dU)
        return tuple(voltage_rate(V[i], dV[i], self.V_max) for i in range(4)) + dU
