"""The slave class of RigidBody.fmu: the quadrotor's Newton-Euler equations of components.rigid_body.

Its variables and their meaning are the interface table of quadcosim/fmus/interface/rigid_body.py. The FMU's
script (quadcosim/fmus/quadcosim_rigid_body_fmu.py) only imports it: see quadcosim/fmus/slaves/__init__.py.
"""

import math

from ...components.parameters import load_parameters
from ...components.rigid_body import (
    euler_accelerations,
    euler_angles,
    euler_rates,
    rotor_momentum_speed,
    rotor_ramp,
    state_from_euler,
    unwrap,
)
from ..interface.rigid_body import RIGID_BODY
from ..runtime.base import SlaveBase, once


class RigidBody(SlaveBase):
    """The quadrotor body of Norouzi Ghazbi et al. (Eqs. 9-27, corrected), driven by rotor speeds."""

    description = (
        "Rigid body of the quadrotor (Norouzi Ghazbi et al., Eqs. 9-27 as corrected in docs/model.md): "
        "thrust T_i = b w_i^2 along body z, drag -t_ad v and -r_ad w, rotor torques, gyroscopic and "
        "reaction terms of the rotors; attitude integrated as a quaternion by RK4 substeps of at most "
        "max_substep, rotor speeds held over each step. Inertial frame z up. No direct feedthrough."
    )
    state_attributes = ("body_state", "w_prev")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.defaults = once("parameters", load_parameters)
        self.declare(RIGID_BODY.table(self.defaults))
        self.body_state = state_from_euler(*(0.0,) * 12)
        self.w_prev = (0.0, 0.0, 0.0, 0.0)

    def build(self) -> None:
        setup = RIGID_BODY.configure(vars(self), self.defaults)
        self.body, self.initial_state = setup.body, setup.state

    def _outputs(self, s, w, psi_prev: float) -> None:
        angles = euler_angles(s)
        rates = euler_rates(s, angles)
        phi, theta, psi = angles
        psi = unwrap(psi, psi_prev)
        torque = self.body.gyro_torque(s, w)
        self.x, self.y, self.z, self.vx, self.vy, self.vz = s[:6]
        self.phi, self.theta, self.psi = phi, theta, psi
        self.p, self.q, self.r = s[10:13]
        self.phi_dot, self.theta_dot, self.psi_dot = rates
        self.gyro_torque = torque
        self.body_state, self.w_prev = s, w

    def evaluate(self) -> None:
        self._outputs(self.initial_state, (self.w1, self.w2, self.w3, self.w4), self.psi0)

    def advance(self, h: float) -> None:
        w, w_dot = (self.w1, self.w2, self.w3, self.w4), self.ramps()
        s = self.body.advance(self.body_state, w, h, w_prev=self.w_prev, w_dot=w_dot)
        if w_dot is not None:  # each speed moves along its ramp (stopped at 0)
            ends, _ = rotor_ramp(w, w_dot, h)
            w = tuple(end if rate else wi for wi, end, rate in zip(w, ends, w_dot))
            self.w1, self.w2, self.w3, self.w4 = w
        self._outputs(s, w, self.psi)

    def output_derivatives(self) -> dict[str, float]:
        """The time derivatives now of the outputs, from the state the next step starts from (after
        the rotor-reaction impulse of a jump in the speeds), the speeds and their rates."""
        body, s, w, w_dot = self.body, self.body_state, (self.w1, self.w2, self.w3, self.w4), self.ramps()
        if body.rotor_reaction:
            s = body.rotor_reaction_impulse(s, self.w_prev, w)
        speeds, rates = (w, (0.0,) * 4) if w_dot is None else rotor_ramp(w, w_dot, 0.0)
        Omega_dot = rotor_momentum_speed(rates)
        s_dot = body.derivatives(s, speeds, Omega_dot if body.rotor_reaction else 0.0)
        if body.ground and s[2] <= 0.0 and s[5] <= 0.0 and s_dot[5] < 0.0:  # resting on the ground
            s_dot = (*s_dot[:3], 0.0, 0.0, 0.0, *s_dot[6:])
        angles = euler_angles(s)
        values = (
            *s_dot[:3],
            *euler_rates(s, angles),
            *s_dot[3:6],
            *s_dot[10:13],
            *euler_accelerations(s, s_dot, angles),
            self._gyro_torque_rate(s, s_dot, speeds, Omega_dot),
        )
        return dict(zip(self.differentiated, values))

    def _gyro_torque_rate(self, s, s_dot, w, Omega_dot: float) -> float:
        """d/dt of |Jr Omega| hypot(p, q) [N m/s]; from the right where Omega or (p, q) is 0."""
        H, H_dot = self.body.params.Jr * rotor_momentum_speed(w), self.body.params.Jr * Omega_dot
        p, q, p_dot, q_dot = s[10], s[11], s_dot[10], s_dot[11]
        B = math.hypot(p, q)
        A_dot = (H_dot if H > 0.0 else -H_dot) if H != 0.0 else abs(H_dot)  # d|H|/dt
        B_dot = (p * p_dot + q * q_dot) / B if B > 0.0 else math.hypot(p_dot, q_dot)
        return A_dot * B + abs(H) * B_dot
