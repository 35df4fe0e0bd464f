"""The units the interface tables name, in SI base units."""

from __future__ import annotations

import math

#: Units of the variables, in SI base units (FMI 2.0 BaseUnit exponents; `factor` scales to SI).
UNITS: dict[str, dict[str, float]] = {
    "1/s": {"s": -1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/s": {"kg": 1, "s": -1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "N.m.s2": {"kg": 1, "m": 2},
    "N.s2": {"kg": 1, "m": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/(s2.V)": {"kg": -1, "m": -2, "s": 1, "A": 1, "rad": 1},
    "s": {"s": 1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "V/deg": {"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1, "factor": 180.0 / math.pi},
    "V.s/deg": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1, "factor": 180.0 / math.pi},
}
