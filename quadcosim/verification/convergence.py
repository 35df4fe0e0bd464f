"""Errors of a co-simulation against the reference, and the observed order of convergence."""

from __future__ import annotations

import math

import numpy as np

#: The states compared: the body's twelve and the rotor speeds.
STATES = tuple(
    f"body.{n}" for n in ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r")
) + tuple(f"propulsion.w{i}" for i in range(1, 5))


def max_errors(result: dict, reference: dict, names=STATES) -> dict[str, float]:
    """Largest absolute difference over time of each named column (same time grid)."""
    return {
        name: float(np.max(np.abs(np.asarray(result[name]) - np.asarray(reference[name])))) for name in names
    }


def observed_orders(steps, errors) -> list[float | None]:
    """Order between successive steps: log(e_i / e_{i+1}) / log(h_i / h_{i+1}); None where undefined."""
    orders: list[float | None] = [None]
    for (h0, e0), (h1, e1) in zip(zip(steps, errors), zip(steps[1:], errors[1:])):
        if e0 > 0.0 and e1 > 0.0 and h0 != h1:
            orders.append(math.log(e0 / e1) / math.log(h0 / h1))
        else:
            orders.append(None)
    return orders


def fitted_order(steps, errors) -> float:
    """Least-squares slope of log(error) against log(step) over all points with an error > 0."""
    pairs = [(math.log(h), math.log(e)) for h, e in zip(steps, errors) if e > 0.0]
    if len(pairs) < 2:
        return float("nan")
    x, y = np.array(pairs).T
    return float(np.polyfit(x, y, 1)[0])
