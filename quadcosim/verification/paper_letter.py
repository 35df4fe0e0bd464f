"""The paper's printed rotational equations, to measure what each correction of docs/model.md changes.

`PaperLetter` wraps a `components.rigid_body.RigidBody` and adds to its angular accelerations
the difference between the paper's letter and the corrected equations (docs/model.md,
"Rigid body"), one correction at a time:
  - "gyro_sign": Eq. 19's y-row gyroscopic term, I_y q' = ... - Jr Omega p (corrected: + Jr Omega p);
  - "z_inertia": Eq. 19's z-row inertia difference (Iy - Iz) p q (corrected: (Iy - Ix) p q);
  - "drag_sign": Eq. 27's rotational drag +r_ad w (corrected: -r_ad w).
It is used only by the monolithic reference (`solve_reference(..., variant=...)`).
"""

from __future__ import annotations

from quadcosim.components.rigid_body import RigidBody, rotor_momentum_speed

CORRECTIONS = ("gyro_sign", "z_inertia", "drag_sign")


class PaperLetter:
    """A rigid body whose derivatives follow the paper's letter for the `undone` corrections."""

    def __init__(self, body: RigidBody, undone: tuple[str, ...]):
        for name in undone:
            if name not in CORRECTIONS:
                raise ValueError(f"{name!r}: not a correction (corrections: {', '.join(CORRECTIONS)})")
        self.body = body
        self.undone = frozenset(undone)

    def __getattr__(self, name):
        return getattr(self.body, name)

    def derivatives(self, s, w, Omega_dot: float = 0.0):
        """The corrected derivatives plus (paper's letter - corrected) for each undone correction."""
        d = list(self.body.derivatives(s, w, Omega_dot))
        P = self.body.params
        p, q, r = s[10], s[11], s[12]
        if "gyro_sign" in self.undone:
            d[11] -= 2.0 * P.Jr * rotor_momentum_speed(w) * p / P.Iy
        if "z_inertia" in self.undone:
            d[12] -= ((P.Iy - P.Iz) - (P.Iy - P.Ix)) * p * q / P.Iz
        if "drag_sign" in self.undone:
            d[10] += 2.0 * P.r_ad * p / P.Ix
            d[11] += 2.0 * P.r_ad * q / P.Iy
            d[12] += 2.0 * P.r_ad * r / P.Iz
        return tuple(d)


def undo(*corrections: str):
    """A `variant` for solve_reference that restores the paper's letter for `corrections`."""

    def apply(setup) -> None:
        setup.loop.body = PaperLetter(setup.loop.body, corrections)

    return apply
