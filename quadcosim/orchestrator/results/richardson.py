"""A run's own error estimate (`--estimate-error`): Richardson's, from a second run at half the step.

A fixed-step co-simulation of order p has an error E(h) ~ C h^p at every point of its grid, so
x_h - x_{h/2} ~ C h^p (1 - 2^-p) and E(h) ~ (x_h - x_{h/2}) 2^p / (2^p - 1). The estimate of
each recorded Real output is the largest |x_h - x_{h/2}| over the run's own points, times that
factor. The order is the coupling's as measured against the reference (docs/orchestrator.md,
couplings): 2 for Gauss-Seidel with ramps, 1 otherwise (Jacobi with ramps falls to about 1
between 1 and 0.5 ms, and 1 overestimates a true order 2 by at most 1.5x).

The run at h/2 steps every instance at half the step, its multiples kept, and applies the same
start values and events; it costs about twice the run itself.
"""

from __future__ import annotations

import numpy as np

from .result import Result


def coupling_order(master: str, coupling: str, ramps: list[str]) -> int:
    """The order p of a fixed-step run's error in its step.

    Parameters:
        master: the master algorithm.
        coupling: the coupling.
        ramps: the connections passed as ramps.

    Returns:
        The order p.
    """
    return 2 if master == "gauss-seidel" and coupling == "derivatives" and ramps else 1


def estimate(result: Result, finer: Result, order: int) -> dict[str, float]:
    """The estimated largest error of `result` over its points, per Real column.

    Parameters:
        result: the run.
        finer: the same run at half the step.
        order: the order p of the run's error in its step.

    Returns:
        `instance.variable` -> the estimated largest error [the variable's unit]; Real columns only.
    """
    t, t2 = result.time, finer.time
    k = np.clip(np.searchsorted(t2, t), 0, len(t2) - 1)
    if len(t) == 0 or np.any(np.abs(t2[k] - t) > 1e-9 * np.maximum(1.0, np.abs(t))):
        raise ValueError("the run at half the step does not pass through every point of the run")
    factor = 2.0**order / (2.0**order - 1.0)
    return {
        name: float(factor * np.max(np.abs(values - finer.columns[name][k])))
        for name, values in result.columns.items()
        if values.dtype.kind == "f" and name in finer.columns
    }


def summary(estimates: dict[str, float], units: dict[str, str | None]) -> list[str]:
    """One line per unit: the variable with the largest estimate, and how many share the unit.

    Parameters:
        estimates: `instance.variable` -> its estimated error [its unit].
        units: `instance.variable` -> its unit (None: no unit).

    Returns:
        The lines.
    """
    by_unit: dict[str, list[tuple[float, str]]] = {}
    for name, value in estimates.items():
        by_unit.setdefault(units.get(name) or "(no unit)", []).append((value, name))
    lines = []
    for unit, entries in sorted(by_unit.items()):
        value, name = max(entries)
        others = f" (largest of {len(entries)})" if len(entries) > 1 else ""
        lines.append(f"{unit}: {value:.2e} in {name}{others}")
    return lines
