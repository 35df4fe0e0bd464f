"""The whole closed loop (controller, motors, body) as one ODE, with no FMI in between.

State y (17 floats): the rigid body's 13 (components.rigid_body) followed by the rotor speeds
w1..w4 [rad/s]. The controller is algebraic: it reads the Euler angles and rates of y. The motor
models come from the commanded phase through the propulsion's switching rule ("phase" or
"interpolated"; the "speed" rule needs memory and is not offered here). This is the model that
the co-simulation approximates, used by the reference solution and the no-FMI benchmark.
"""

from __future__ import annotations

from .controller import Controller
from .propulsion import Propulsion, clamp_voltage
from .rigid_body import RigidBody, euler_angles, euler_rates


class ClosedLoop:
    """The monolithic model; `references` are (phi_ref, theta_ref, psi_ref) [rad]."""

    def __init__(
        self, body: RigidBody, propulsion: Propulsion, controller: Controller, references=(0.0, 0.0, 0.0)
    ):
        if propulsion.switching == "speed":
            raise ValueError(
                "switching = 'speed' has memory: the monolithic model takes 'phase' or 'interpolated'"
            )
        self.body = body
        self.propulsion = propulsion
        self.controller = controller
        self.references = tuple(references)

    def voltages(self, y):
        """Clamped motor voltages and the commanded phase at state y.

        Parameters:
            y: the state (17 floats, see the module docstring).

        Returns:
            (V1..V4 [V], the phase 1..8).
        """
        phi, theta, psi = euler_angles(y)
        out = self.controller.outputs(phi, theta, psi, *euler_rates(y), *self.references)
        return out[:4], out[8]

    def derivatives(self, t, y):
        """dy/dt at time t.

        Parameters:
            t: the time [s] (unused: the loop is autonomous between events).
            y: the state (17 floats, see the module docstring).

        Returns:
            dy/dt, 17 floats.
        """
        V, phase = self.voltages(y)
        w = y[13:17]
        _, K, a = self.propulsion.select(w, phase, None)
        V_max = self.propulsion.V_max
        w_dot = [-a[i] * w[i] + K[i] * clamp_voltage(V[i], V_max) for i in range(4)]
        for i in range(4):
            if w[i] <= 0.0 and w_dot[i] < 0.0:
                w_dot[i] = 0.0
        Omega_dot = w_dot[0] - w_dot[1] + w_dot[2] - w_dot[3] if self.body.rotor_reaction else 0.0
        return list(self.body.derivatives(tuple(y[:13]), w, Omega_dot)) + w_dot
