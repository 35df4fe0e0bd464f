"""The reference solution: the closed loop as one ODE solved by scipy, with no FMI in between.

Settings are the flat `instance.variable -> value` start values that a scenario applies to the
default system (the names of docs/fmu-variables.md); events are (time [s], {name: value}) pairs.
Between events the ODE is solved by `solve_ivp` (DOP853, rtol 1e-10 by default); at an event the
new values take effect and integration restarts from the state reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from quadcosim.components.closed_loop import ClosedLoop
from quadcosim.components.parameters import Parameters, load_parameters
from quadcosim.components.rigid_body import euler_angles, euler_rates, unwrap
from quadcosim.fmus.interface.controller import CONTROLLER, FIELDS, REFERENCES
from quadcosim.fmus.interface.propulsion import PROPULSION
from quadcosim.fmus.interface.rigid_body import RIGID_BODY
from quadcosim.fmus.interface.table import UnknownVariable

#: The instances of the default system and the interface of each one's FMU.
INTERFACES = {"body": RIGID_BODY, "propulsion": PROPULSION, "controller": CONTROLLER}
#: The outputs the reference computes, named as the co-simulation's CSV columns.
OUTPUTS = (
    tuple(
        f"body.{n}"
        for n in (
            "x",
            "y",
            "z",
            "phi",
            "theta",
            "psi",
            "vx",
            "vy",
            "vz",
            "p",
            "q",
            "r",
            "phi_dot",
            "theta_dot",
            "psi_dot",
        )
    )
    + tuple(f"propulsion.w{i}" for i in range(1, 5))
    + tuple(f"controller.V{i}" for i in range(1, 5))
)


class SettingError(ValueError):
    """A setting the reference does not know; the message names it."""


def _split(settings: dict) -> dict[str, dict]:
    groups: dict[str, dict] = {instance: {} for instance in INTERFACES}
    for name, value in settings.items():
        instance, _, variable = name.partition(".")
        if instance not in groups or not variable:
            raise SettingError(f"{name}: the reference knows instances {', '.join(INTERFACES)}")
        groups[instance][variable] = value
    return groups


@dataclass
class Setup:
    """The monolithic model configured from settings, with its initial state."""

    loop: ClosedLoop
    y0: list


def configure(settings: dict, base: Parameters | None = None) -> Setup:
    """Build the closed loop and its initial state from flat start values.

    Each instance is configured as its FMU's build does (quadcosim/fmus/interface): a value not given is the
    FMU's start value for the parameters `base` (default: the paper's).
    """
    base = base or load_parameters()
    setups = {}
    for instance, given in _split(settings).items():
        try:
            setups[instance] = INTERFACES[instance].configured(given, base)
        except UnknownVariable as error:
            raise SettingError(f"{instance}.{error.name}: not a variable the reference models") from None
    body, motors, control = setups["body"], setups["propulsion"], setups["controller"]
    loop = ClosedLoop(body.body, motors.propulsion, control.controller, control.references)
    return Setup(loop, [*body.state, *motors.w0])


def apply_event(setup: Setup, values: dict) -> None:
    """Change controller inputs or parameters mid-run (the only kind of event the reference takes)."""
    ctl = setup.loop.controller
    refs = list(setup.loop.references)
    for name, value in values.items():
        instance, _, variable = name.partition(".")
        if instance == "controller" and variable in REFERENCES:
            refs[REFERENCES.index(variable)] = float(value)
        elif instance == "controller" and variable in FIELDS:
            setattr(ctl, variable, value)
        else:
            raise SettingError(f"{name}: the reference takes events on controller inputs and parameters only")
    setup.loop.references = tuple(refs)


def outputs(setup: Setup, y) -> list[float]:
    """The values of OUTPUTS at state y (psi wrapped; see `solve_reference` for unwrapping)."""
    phi, theta, psi = euler_angles(y)
    V, _ = setup.loop.voltages(y)
    return [*y[0:3], phi, theta, psi, *y[3:6], *y[10:13], *euler_rates(y), *y[13:17], *V]


def solve_reference(
    settings: dict,
    times,
    events=(),
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    base: Parameters | None = None,
    variant=None,
) -> dict[str, np.ndarray]:
    """OUTPUTS at `times` [s] (increasing, from the start time), as columns named like the CSV's.

    `variant`, when given, is called with the configured Setup before solving and may change its
    model (verification.paper_letter restores the paper's printed equations this way).
    """
    times = np.asarray(times, dtype=float)
    setup = configure(settings, base)
    if variant is not None:
        variant(setup)
    rows = np.empty((len(times), len(OUTPUTS)))
    y = np.array(setup.y0)
    t = times[0]
    pending = sorted(events, key=lambda e: e[0])
    segments = [e[0] for e in pending if times[0] < e[0] < times[-1]] + [times[-1]]
    k = 0
    while k < len(times) and times[k] <= t:
        rows[k] = outputs(setup, y)
        k += 1
    for t_end in segments:
        for when, values in pending:
            if when == t:
                apply_event(setup, values)
        inside = times[(times > t) & (times <= t_end)]
        if t_end > t:
            sol = solve_ivp(
                setup.loop.derivatives,
                (t, t_end),
                y,
                method=method,
                rtol=rtol,
                atol=atol,
                t_eval=inside if len(inside) else None,
            )
            if not sol.success:
                raise RuntimeError(f"reference solver failed at t = {sol.t[-1]:.6g} s: {sol.message}")
            for j in range(len(inside)):
                rows[k] = outputs(setup, sol.y[:, j])
                k += 1
            y = sol.y[:, -1]
            t = t_end
    psi = OUTPUTS.index("body.psi")
    for j in range(1, len(rows)):
        rows[j, psi] = unwrap(rows[j, psi], rows[j - 1, psi])
    return {name: rows[:, i] for i, name in enumerate(OUTPUTS)}
