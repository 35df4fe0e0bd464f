"""Rigid body of the quadrotor by Newton-Euler (Eqs. 9-27), as corrected in docs/model.md.

Frames: inertial z up; body z along the thrust; ZYX Euler angles. The attitude is integrated as a
unit quaternion, so nothing is singular at theta = +-90 deg; Euler angles and Euler rates (Eq. 22)
are outputs only.

State (13 floats): x, y, z [m] and vx, vy, vz [m/s] in the inertial frame, the quaternion
q0..q3 (body to inertial), and the body rates p, q, r [rad/s].

Equations, with T_i = b w_i^2 and Omega = w1 - w2 + w3 - w4 (rotors 1, 3 spin about +z):
  m v'  = R [0, 0, sum T_i] - m g e_z - t_ad v
  I w'  = M_b - w x (I w + [0, 0, Jr Omega]) - [0, 0, Jr Omega'] - r_ad w
  M_b   = [l (T1 - T3), l (T4 - T2), d (-w1^2 + w2^2 - w3^2 + w4^2)]
Rotor speeds are held constant over an interval, so the reaction term Jr Omega' is an impulse at
the interval's start: r jumps by -Jr dOmega / Iz, which keeps Iz r + Jr Omega continuous. Given
their rates, the speeds are ramps instead and Jr Omega' is a smooth torque within the interval; the
impulse is then left for a jump between the previous interval's end and this one's start.
"""

from __future__ import annotations

import itertools
import math

from .parameters import Parameters

State = tuple  # 13 floats, see the module docstring

#: Smallest |cos(theta)| used in the Euler-rate matrix of Eq. 22 (which is singular at 90 deg).
COS_THETA_MIN = 1e-12


def state_from_euler(x, y, z, phi, theta, psi, vx, vy, vz, p, q, r) -> State:
    """State from position, ZYX Euler angles, inertial velocity and body rates.

    Parameters:
        x: the position along x [m].
        y: along y [m].
        z: along z [m].
        phi: the roll angle [rad].
        theta: the pitch angle [rad].
        psi: the yaw angle [rad].
        vx: the inertial velocity along x [m/s].
        vy: along y [m/s].
        vz: along z [m/s].
        p: the body rate about x [rad/s].
        q: about y [rad/s].
        r: about z [rad/s].

    Returns:
        The State (13 floats, see the module docstring).
    """
    c1, s1 = math.cos(0.5 * phi), math.sin(0.5 * phi)
    c2, s2 = math.cos(0.5 * theta), math.sin(0.5 * theta)
    c3, s3 = math.cos(0.5 * psi), math.sin(0.5 * psi)
    q0 = c3 * c2 * c1 + s3 * s2 * s1
    q1 = c3 * c2 * s1 - s3 * s2 * c1
    q2 = c3 * s2 * c1 + s3 * c2 * s1
    q3 = s3 * c2 * c1 - c3 * s2 * s1
    return (x, y, z, vx, vy, vz, q0, q1, q2, q3, p, q, r)


def euler_angles(s: State) -> tuple[float, float, float]:
    """ZYX Euler angles of a state; psi in (-pi, pi].

    Parameters:
        s: the State.

    Returns:
        (phi, theta, psi) [rad].
    """
    q0, q1, q2, q3 = s[6], s[7], s[8], s[9]
    phi = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    sin_theta = 2.0 * (q0 * q2 - q3 * q1)
    theta = math.asin(1.0 if sin_theta > 1.0 else (-1.0 if sin_theta < -1.0 else sin_theta))
    psi = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    return phi, theta, psi


def euler_rates(s: State, angles: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
    """Euler angle rates from the body rates (Eq. 22).

    Parameters:
        s: the State.
        angles: euler_angles(s), when the caller has them already (default: computed).

    Returns:
        (phi_dot, theta_dot, psi_dot) [rad/s].
    """
    phi, theta, _ = euler_angles(s) if angles is None else angles
    p, q, r = s[10], s[11], s[12]
    sp, cp, ct, tt = _euler_terms(phi, theta)
    return p + (sp * q + cp * r) * tt, cp * q - sp * r, (sp * q + cp * r) / ct


def _euler_terms(phi: float, theta: float) -> tuple[float, float, float, float]:
    """sin(phi), cos(phi), cos(theta) (kept from 0 by COS_THETA_MIN) and tan(theta) of Eq. 22."""
    ct = math.cos(theta)
    if abs(ct) < COS_THETA_MIN:
        ct = math.copysign(COS_THETA_MIN, ct)
    return math.sin(phi), math.cos(phi), ct, math.sin(theta) / ct


def unwrap(psi: float, psi_prev: float) -> float:
    """psi shifted by whole turns to lie within pi of psi_prev: a continuous yaw.

    Parameters:
        psi: the yaw angle [rad].
        psi_prev: the previous yaw angle [rad].

    Returns:
        The shifted psi [rad].
    """
    return psi + 2.0 * math.pi * round((psi_prev - psi) / (2.0 * math.pi))


def rotor_momentum_speed(w) -> float:
    """Net rotor speed Omega = w1 - w2 + w3 - w4 (rotors 1 and 3 spin about +z).

    Parameters:
        w: the four rotor speeds [rad/s].

    Returns:
        Omega [rad/s].
    """
    return w[0] - w[1] + w[2] - w[3]


def rotor_ramp(w, w_dot, t: float):
    """Speeds and their rates at t on the ramps w + w_dot t, stopped at 0.

    Parameters:
        w: the speeds at t = 0 [rad/s].
        w_dot: their rates [rad/s^2].
        t: the time into the ramp [s].

    Returns:
        (speeds [rad/s], rates [rad/s^2]).
    """
    speeds, rates = [], []
    for wi, ri in zip(w, w_dot):
        speed = wi + ri * t
        if speed < 0.0 or (speed == 0.0 and ri < 0.0):
            speed, ri = 0.0, 0.0
        speeds.append(speed)
        rates.append(ri)
    return tuple(speeds), tuple(rates)


def euler_accelerations(s: State, s_dot: State, angles=None) -> tuple[float, float, float]:
    """Time derivatives (phi'', theta'', psi'') of the Euler rates of Eq. 22.

    Parameters:
        s: the State.
        s_dot: its time derivative (body accelerations p', q', r' in s_dot[10:13]).
        angles: euler_angles(s), when the caller has them already (default: computed).

    Returns:
        (phi'', theta'', psi'') [rad/s^2].
    """
    phi, theta, _ = euler_angles(s) if angles is None else angles
    phi_dot, theta_dot, _ = euler_rates(s, (phi, theta, 0.0))
    q, r = s[11], s[12]
    p_dot, q_dot, r_dot = s_dot[10], s_dot[11], s_dot[12]
    sp, cp, ct, tt = _euler_terms(phi, theta)
    A = sp * q + cp * r  # psi_dot cos(theta)
    A_dot = phi_dot * theta_dot + sp * q_dot + cp * r_dot
    sec2 = theta_dot / (ct * ct)  # d tan(theta) / dt
    return (
        p_dot + A_dot * tt + A * sec2,
        -phi_dot * A + cp * q_dot - sp * r_dot,
        (A_dot + A * tt * theta_dot) / ct,
    )


def rotation_matrix(s: State):
    """Rows of the rotation matrix body -> inertial of a state's quaternion.

    Parameters:
        s: the State.

    Returns:
        The matrix's three rows.
    """
    q0, q1, q2, q3 = s[6], s[7], s[8], s[9]
    return (
        (1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)),
        (2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)),
        (2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)),
    )


class RigidBody:
    """The body's equations of motion with a fixed-step RK4 integrator.

    `rotor_reaction` switches the Jr Omega' reaction torque, `max_substep` [s] bounds the RK4
    substep, `ground` adds an inelastic ground at z = 0 (off, as in the paper's test one).
    """

    def __init__(
        self, params: Parameters, rotor_reaction: bool = True, max_substep: float = 1e-3, ground: bool = False
    ):
        if not (max_substep > 0.0 and math.isfinite(max_substep)):
            raise ValueError(f"max_substep = {max_substep}: must be a positive number of seconds")
        self.params = params
        self.rotor_reaction = rotor_reaction
        self.max_substep = max_substep
        self.ground = ground

    def derivatives(self, s: State, w, Omega_dot: float = 0.0) -> State:
        """Time derivative of the state.

        Parameters:
            s: the State.
            w: the rotor speeds [rad/s].
            Omega_dot: the net rotor speed's rate Omega' [rad/s^2].

        Returns:
            ds/dt, a State's 13 floats.
        """
        P = self.params
        x, y, z, vx, vy, vz, q0, q1, q2, q3, p, q, r = s
        W1, W2, W3, W4 = w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]
        T = P.b * (W1 + W2 + W3 + W4)
        # thrust direction: third column of the rotation matrix (Eq. 15)
        ex = 2.0 * (q1 * q3 + q0 * q2)
        ey = 2.0 * (q2 * q3 - q0 * q1)
        ez = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
        ax = (T * ex - P.t_ad * vx) / P.m
        ay = (T * ey - P.t_ad * vy) / P.m
        az = (T * ez - P.t_ad * vz) / P.m - P.g
        tau_x = P.l * P.b * (W1 - W3)
        tau_y = P.l * P.b * (W4 - W2)
        tau_z = P.d * (-W1 + W2 - W3 + W4)
        H_r = P.Jr * (w[0] - w[1] + w[2] - w[3])
        p_dot = (tau_x - P.r_ad * p - (P.Iz - P.Iy) * q * r - H_r * q) / P.Ix
        q_dot = (tau_y - P.r_ad * q - (P.Ix - P.Iz) * p * r + H_r * p) / P.Iy
        r_dot = (tau_z - P.r_ad * r - (P.Iy - P.Ix) * p * q - P.Jr * Omega_dot) / P.Iz
        return (
            vx,
            vy,
            vz,
            ax,
            ay,
            az,
            0.5 * (-q1 * p - q2 * q - q3 * r),
            0.5 * (q0 * p + q2 * r - q3 * q),
            0.5 * (q0 * q - q1 * r + q3 * p),
            0.5 * (q0 * r + q1 * q - q2 * p),
            p_dot,
            q_dot,
            r_dot,
        )

    def rotor_reaction_impulse(self, s: State, w_prev, w) -> State:
        """The state after the rotor speeds jump from w_prev to w: r changes by -Jr dOmega / Iz.

        Parameters:
            s: the State.
            w_prev: the speeds before the jump [rad/s].
            w: the speeds after it [rad/s].

        Returns:
            The new State.
        """
        dOmega = rotor_momentum_speed(w) - rotor_momentum_speed(w_prev)
        if dOmega == 0.0:
            return s
        return s[:12] + (s[12] - self.params.Jr * dOmega / self.params.Iz,)

    def advance(self, s: State, w, h: float, w_prev=None, w_dot=None) -> State:
        """State after h seconds (RK4 substeps).

        The rotor speeds w are held constant or, given their rates w_dot, follow the ramps
        `rotor_ramp(w, w_dot, t)`, the reaction torque -Jr Omega' then acting within the step (when
        `rotor_reaction` is on).

        Parameters:
            s: the State.
            w: the rotor speeds [rad/s].
            h: the step [s].
            w_prev: the speeds at the end of the previous interval: when given (and `rotor_reaction` is
                on) the reaction impulse of their jump to w is applied first (default: none).
            w_dot: the speeds' rates [rad/s^2] (default: held constant).

        Returns:
            The State after h.
        """
        if self.rotor_reaction and w_prev is not None:
            s = self.rotor_reaction_impulse(s, w_prev, w)
        n = max(1, math.ceil(h / self.max_substep - 1e-9))
        dt = h / n
        f = self.derivatives
        half, sixth = 0.5 * dt, dt / 6.0
        for (w1, o1), (w2, o2), (w4, o4) in self._stages(w, w_dot, n, dt):
            k1 = f(s, w1, o1)
            k2 = f([si + half * ki for si, ki in zip(s, k1)], w2, o2)
            k3 = f([si + half * ki for si, ki in zip(s, k2)], w2, o2)
            k4 = f([si + dt * ki for si, ki in zip(s, k3)], w4, o4)
            s = self._normalized(
                [si + sixth * (a + 2.0 * (b + c) + d) for si, a, b, c, d in zip(s, k1, k2, k3, k4)]
            )
        return s

    def _stages(self, w, w_dot, n: int, dt: float):
        """For each of n RK4 substeps of dt [s], the (speeds, Omega') at its start, middle and end."""
        if w_dot is None:
            return itertools.repeat(((w, 0.0),) * 3, n)

        def at(t: float):
            speeds, rates = rotor_ramp(w, w_dot, t)
            return speeds, rotor_momentum_speed(rates) if self.rotor_reaction else 0.0

        stages, start = [], at(0 * dt)
        for k in range(n):  # a substep's end is the next one's start, k dt the same double
            end = at((k + 1) * dt)
            stages.append((start, at((k + 0.5) * dt), end))
            start = end
        return stages

    def _normalized(self, s: list) -> State:
        q0, q1, q2, q3 = s[6], s[7], s[8], s[9]
        n = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        s[6], s[7], s[8], s[9] = q0 * n, q1 * n, q2 * n, q3 * n
        if self.ground and s[2] < 0.0:
            s[2], s[3], s[4], s[5] = 0.0, 0.0, 0.0, max(s[5], 0.0)
        return tuple(s)

    def gyro_torque(self, s: State, w) -> float:
        """Magnitude of the rotor gyroscopic torque Jr Omega (q, -p, 0).

        Parameters:
            s: the State.
            w: the rotor speeds [rad/s].

        Returns:
            The torque's magnitude [N m].
        """
        H_r = self.params.Jr * rotor_momentum_speed(w)
        return abs(H_r) * math.hypot(s[10], s[11])
