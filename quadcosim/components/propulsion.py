"""Four first-order DC motors, w' = -a w + K V, switched between the models of Table 5.

The model (K, a) a rotor uses is chosen at the start of each interval by one of three rules:
  - "phase" (the paper's, default): the commanded movement phase picks the model of each rotor
    through the phase map (see components.trim.phase_map);
  - "speed": the model whose Table 4 speed is nearest the rotor's speed, with hysteresis;
  - "interpolated": K and a interpolated linearly in speed between the Table 4 points.
A switch changes K and a, never w. Within an interval (K, a) are constant and V is constant or,
given its rate dV, the linear ramp V + dV t, clamped to [0, V_max]: both steps are exact (the ramp
is split where it crosses 0 or V_max).
"""

from __future__ import annotations

import math

from .parameters import Parameters
from .trim import nearest_model

SWITCHING_RULES = ("phase", "speed", "interpolated")

#: Hysteresis of the "speed" rule: how far past the midpoint between two operating speeds a
#: rotor must go before it changes model [rad/s] (about 1 rpm).
DEFAULT_HYSTERESIS = 0.1


def clamp_voltage(V: float, V_max: float) -> float:
    """The voltage a motor gets from a command V: clamped to [0, V_max].

    Parameters:
        V: the command [V].
        V_max: the supply voltage [V].

    Returns:
        The clamped voltage [V].
    """
    return 0.0 if V < 0.0 else (V_max if V > V_max else V)


def motor_step(w: float, V: float, K: float, a: float, h: float) -> float:
    """Exact solution of w' = -a w + K V after h seconds at constant V; never below 0.

    Parameters:
        w: the speed at the step's start [rad/s].
        V: the voltage [V].
        K: the input gain [rad/s^2 per V].
        a: the pole [1/s].
        h: the step [s].

    Returns:
        The speed after h [rad/s].
    """
    if a == 0.0:
        w_new = w + K * V * h
    else:
        w_ss = K * V / a
        w_new = w_ss + (w - w_ss) * math.exp(-a * h)
    return w_new if w_new > 0.0 else 0.0


def _linear_piece(w: float, V: float, dV: float, K: float, a: float, h: float) -> float:
    """Exact solution of w' = -a w + K (V + dV t) after h seconds [rad/s]; never below 0."""
    if a == 0.0:
        w_new = w + K * (V * h + 0.5 * dV * h * h)
    else:
        rise = -math.expm1(-a * h)  # 1 - exp(-a h), exact for small a h
        w_new = w * math.exp(-a * h) + (K / a) * (V * rise + dV * (h - rise / a))
    return w_new if w_new > 0.0 else 0.0


def motor_ramp_step(w: float, V: float, dV: float, K: float, a: float, h: float, V_max: float) -> float:
    """Exact solution of w' = -a w + K clamp(V + dV t) after h seconds; never below 0.

    The clamp to [0, V_max] splits the step where the ramp crosses 0 or V_max. With dV = 0 this is
    `motor_step`, bit for bit.

    Parameters:
        w: the speed at the step's start [rad/s].
        V: the command at the step's start [V].
        dV: its rate [V/s].
        K: the input gain [rad/s^2 per V].
        a: the pole [1/s].
        h: the step [s].
        V_max: the supply voltage [V].

    Returns:
        The speed after h [rad/s].
    """
    if dV == 0.0:
        return motor_step(w, clamp_voltage(V, V_max), K, a, h)
    crossings = sorted(t for t in (-V / dV, (V_max - V) / dV) if 0.0 < t < h)
    start = 0.0
    for end in (*crossings, h):
        middle = V + dV * (0.5 * (start + end))
        if 0.0 < middle < V_max:
            w = _linear_piece(w, clamp_voltage(V + dV * start, V_max), dV, K, a, end - start)
        else:
            w = motor_step(w, clamp_voltage(middle, V_max), K, a, end - start)
        start = end
    return w


def voltage_rate(V: float, dV: float, V_max: float) -> float:
    """Rate of the clamped voltage clamp(V + dV t) at t = 0+: dV, or 0 where it is saturated.

    Parameters:
        V: the command [V].
        dV: its rate [V/s].
        V_max: the supply voltage [V].

    Returns:
        The rate [V/s].
    """
    if V < 0.0 or V > V_max or (V == 0.0 and dV < 0.0) or (V == V_max and dV > 0.0):
        return 0.0
    return dV


class Propulsion:
    """The four motors with their switching rule; holds no state of its own.

    `phase_map[phase - 1][i]` is the 1-based model index of rotor i+1 in that phase; `V_max` the
    supply voltage [V] (default: the parameters').
    """

    def __init__(
        self,
        params: Parameters,
        phase_map: tuple[tuple[int, int, int, int], ...],
        switching: str = "phase",
        hysteresis: float = DEFAULT_HYSTERESIS,
        V_max: float | None = None,
    ):
        if switching not in SWITCHING_RULES:
            raise ValueError(f"switching = {switching!r}: expected one of {', '.join(SWITCHING_RULES)}")
        if len(phase_map) != 8 or any(len(row) != 4 for row in phase_map):
            raise ValueError("phase_map needs 8 rows (phases) of 4 model indices (rotors)")
        n = len(params.models)
        for p, row in enumerate(phase_map, start=1):
            for i, model in enumerate(row, start=1):
                if not 1 <= model <= n:
                    raise ValueError(f"phase_map: phase {p} rotor {i} has model {model}, not in 1..{n}")
        self.params = params
        self.phase_map = tuple(tuple(row) for row in phase_map)
        self.switching = switching
        self.hysteresis = hysteresis
        self.V_max = params.V_max if V_max is None else V_max
        self.speeds = tuple(model.speed for model in params.models)
        self.K = tuple(model.K for model in params.models)
        self.a = tuple(model.a for model in params.models)

    def nearest_model(self, w: float) -> int:
        """1-based index of the model whose operating speed is nearest w.

        Parameters:
            w: the rotor speed [rad/s].

        Returns:
            The model's index.
        """
        return nearest_model(w, self.params)

    def _speed_rule(self, w: float, current: int) -> int:
        j = current - 1
        speeds = self.speeds
        low = -math.inf if j == 0 else 0.5 * (speeds[j - 1] + speeds[j]) - self.hysteresis
        high = math.inf if j == len(speeds) - 1 else 0.5 * (speeds[j] + speeds[j + 1]) + self.hysteresis
        return current if low <= w <= high else self.nearest_model(w)

    def _interpolate(self, w: float) -> tuple[float, float]:
        speeds = self.speeds
        if w <= speeds[0]:
            return self.K[0], self.a[0]
        if w >= speeds[-1]:
            return self.K[-1], self.a[-1]
        j = 1
        while speeds[j] < w:
            j += 1
        s = (w - speeds[j - 1]) / (speeds[j] - speeds[j - 1])
        K, a = self.K, self.a
        return K[j - 1] + s * (K[j] - K[j - 1]), a[j - 1] + s * (a[j] - a[j - 1])

    def select(self, w, phase: int, current):
        """Models for the next interval.

        Parameters:
            w: the rotor speeds at the interval's start [rad/s].
            phase: the commanded movement phase 1..8.
            current: the models of the previous interval (used by the "speed" rule).

        Returns:
            (models, K [rad/s^2 per V], a [1/s]), each a 4-tuple.
        """
        if self.switching == "phase":
            models = self.phase_map[phase - 1]
        elif self.switching == "speed":
            models = tuple(self._speed_rule(w[i], current[i]) for i in range(4))
        else:
            models = tuple(self.nearest_model(w[i]) for i in range(4))
            coefficients = [self._interpolate(w[i]) for i in range(4)]
            return models, tuple(c[0] for c in coefficients), tuple(c[1] for c in coefficients)
        return models, tuple(self.K[m - 1] for m in models), tuple(self.a[m - 1] for m in models)

    def initial_models(self, w, phase: int):
        """Models at the start of a run: by phase, or nearest the initial speeds.

        Parameters:
            w: the initial rotor speeds [rad/s].
            phase: the commanded movement phase 1..8.

        Returns:
            The four rotors' models.
        """
        if self.switching == "phase":
            return self.phase_map[phase - 1]
        return tuple(self.nearest_model(w[i]) for i in range(4))

    def advance(self, w, V, K, a, h: float, V_max: float | None = None, dV=None):
        """Rotor speeds after h seconds with commands V, clamped to [0, V_max].

        The commands are held constant, or ramps V + dV t given their rates dV.

        Parameters:
            w: the rotor speeds [rad/s].
            V: the commands [V].
            K: the input gains [rad/s^2 per V].
            a: the poles [1/s].
            h: the step [s].
            V_max: the supply voltage [V] (default: `self.V_max`).
            dV: the commands' rates [V/s] (default: held constant).

        Returns:
            The four speeds after h [rad/s].
        """
        V_max = self.V_max if V_max is None else V_max
        if dV is None:
            return tuple(motor_step(w[i], clamp_voltage(V[i], V_max), K[i], a[i], h) for i in range(4))
        return tuple(motor_ramp_step(w[i], V[i], dV[i], K[i], a[i], h, V_max) for i in range(4))

    def rates(self, w, V, K, a, V_max: float | None = None):
        """w' = -a w + K clamp(V) of speeds w under commands V.

        Parameters:
            w: the rotor speeds [rad/s].
            V: the commands [V].
            K: the input gains [rad/s^2 per V].
            a: the poles [1/s].
            V_max: the supply voltage [V] (default: `self.V_max`).

        Returns:
            The four w' [rad/s^2].
        """
        V_max = self.V_max if V_max is None else V_max
        return tuple(-a[i] * w[i] + K[i] * clamp_voltage(V[i], V_max) for i in range(4))
