"""Trim of the eight movement phases of Table 1: per-rotor speeds, voltages and motor models.

Each phase fixes the operating point of Table 1 and four equations in the squared rotor speeds
W_i = w_i^2, which are linear in W and solved in closed form:
  - climb / descend / hover: T1 = T2 = T3 = T4, b sum(W) = m g + t_ad vz (drag of the climb);
  - x / y translation: T1 = T2 = T3 = T4, b sum(W) cos(angle) = m g;
  - rotation about y (rate q): T1 = T3, sum T = m g, no net yaw torque, l b (W4 - W2) = r_ad q;
  - rotation about x (rate p): T2 = T4, sum T = m g, no net yaw torque, l b (W1 - W3) = r_ad p;
  - rotation about z (rate r): T1 = T3, T2 = T4, sum T = m g, d (-W1 + W2 - W3 + W4) = r_ad r.
The torque balances against rotational drag are this project's reading of Table 1's
"rotation at 0.087 rad/s" (docs/model.md). Each rotor then gets the model of Table 5 whose
Table 4 speed is nearest its trim speed, and the voltage that holds that speed with that model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import phases as ph
from .parameters import RPM, Parameters

#: Table 1's operating points: vertical speed [m/s], rotation rate [rad/s], tilt [rad].
CLIMB_SPEED = 0.45
ROTATION_RATE = 0.087
TILT = 0.087


@dataclass(frozen=True)
class Trim:
    """Operating point of one movement phase."""

    phase: int
    w: tuple[float, float, float, float]  # rotor speeds [rad/s]
    models: tuple[int, int, int, int]  # 1-based Table 5 model of each rotor
    V: tuple[float, float, float, float]  # voltages that hold w with those models [V]

    @property
    def rpm(self) -> tuple[float, ...]:
        """Rotor speeds [rpm]."""
        return tuple(w / RPM for w in self.w)


def squared_speeds(phase: int, params: Parameters) -> tuple[float, float, float, float]:
    """The trim's w_i^2 from Table 1's equations for `phase`.

    Parameters:
        phase: the movement phase 1..8.
        params: the Parameters.

    Returns:
        (w1^2, w2^2, w3^2, w4^2) [rad^2/s^2].
    """
    p = params
    weight = p.m * p.g
    if phase in (ph.CLIMB, ph.DESCEND, ph.HOVER):
        vz = {ph.CLIMB: CLIMB_SPEED, ph.DESCEND: -CLIMB_SPEED, ph.HOVER: 0.0}[phase]
        W = (weight + p.t_ad * vz) / (4.0 * p.b)
        return (W, W, W, W)
    if phase in (ph.X_TRANSLATION, ph.Y_TRANSLATION):
        W = weight / (4.0 * p.b * math.cos(TILT))
        return (W, W, W, W)
    pair = weight / (2.0 * p.b)  # W1 + W3 = W2 + W4: no net yaw torque
    if phase == ph.PITCH_ROTATION:
        diff = p.r_ad * ROTATION_RATE / (p.l * p.b)  # W4 - W2
        return (pair / 2, (pair - diff) / 2, pair / 2, (pair + diff) / 2)
    if phase == ph.ROLL_ROTATION:
        diff = p.r_ad * ROTATION_RATE / (p.l * p.b)  # W1 - W3
        return ((pair + diff) / 2, pair / 2, (pair - diff) / 2, pair / 2)
    if phase == ph.YAW_ROTATION:
        # W1 = W3, W2 = W4: d (-W1 + W2 - W3 + W4) = 2 d (W2 - W1) = r_ad r
        diff = p.r_ad * ROTATION_RATE / (2.0 * p.d)  # W2 - W1
        total = weight / p.b  # W1 + W2 + W3 + W4
        W1 = (total / 2 - diff) / 2
        W2 = (total / 2 + diff) / 2
        return (W1, W2, W1, W2)
    raise ValueError(f"phase = {phase!r}: expected 1..8")


def nearest_model(w: float, params: Parameters) -> int:
    """1-based index of the Table 5 model whose Table 4 speed is nearest w.

    Parameters:
        w: the rotor speed [rad/s].
        params: the Parameters.

    Returns:
        The model's index.
    """
    distances = [abs(model.speed - w) for model in params.models]
    return distances.index(min(distances)) + 1


def trim(phase: int, params: Parameters) -> Trim:
    """Rotor speeds, models and voltages of one movement phase.

    Parameters:
        phase: the movement phase 1..8.
        params: the Parameters.

    Returns:
        The Trim.
    """
    w = tuple(math.sqrt(W) for W in squared_speeds(phase, params))
    models = tuple(nearest_model(wi, params) for wi in w)
    V = tuple(wi * params.models[m - 1].a / params.models[m - 1].K for wi, m in zip(w, models))
    return Trim(phase, w, models, V)


def trim_table(params: Parameters) -> tuple[Trim, ...]:
    """The trims of the eight phases, in phase order.

    Parameters:
        params: the Parameters.

    Returns:
        The eight Trims.
    """
    return tuple(trim(phase, params) for phase in ph.PHASES)


def phase_map(params: Parameters) -> tuple[tuple[int, int, int, int], ...]:
    """Model of each rotor in each phase: `phase_map(p)[phase - 1][rotor - 1]`.

    Parameters:
        params: the Parameters.

    Returns:
        Eight 4-tuples of 1-based model indices.
    """
    return tuple(t.models for t in trim_table(params))


def hover_voltage(params: Parameters) -> float:
    """Voltage of each motor in hover; U4 in hover is four times it.

    Parameters:
        params: the Parameters.

    Returns:
        The voltage [V].
    """
    return trim(ph.HOVER, params).V[0]
