"""Eigenvalues of the monolithic closed loop linearised at its initial state (a trim, for instance).

The Jacobian of `ClosedLoop.derivatives` is taken by central differences at the start state of
the settings (flat `instance.variable -> value`, as for the reference solution). The state has
17 components, the quaternion's 4 among them, so one eigenvalue is the zero of the quaternion's
norm; the position and yaw give zeros of their own. Meaningful only where the loop is smooth
(no voltage at its clamp, a fixed commanded phase).
"""

from __future__ import annotations

import numpy as np

from .reference import configure


def linear_modes(settings: dict, variant=None, eps: float = 1e-7) -> np.ndarray:
    """Eigenvalues [1/s], sorted by real part (fastest decay first)."""
    setup = configure(settings)
    if variant is not None:
        variant(setup)
    y0 = np.array(setup.y0, dtype=float)

    def f(y):
        return np.array(setup.loop.derivatives(0.0, list(y)))

    J = np.empty((len(y0), len(y0)))
    for j in range(len(y0)):
        d = np.zeros(len(y0))
        d[j] = eps * max(1.0, abs(y0[j]))
        J[:, j] = (f(y0 + d) - f(y0 - d)) / (2.0 * d[j])
    modes = np.linalg.eigvals(J)
    return modes[np.argsort(modes.real)]
