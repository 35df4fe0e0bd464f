"""The `trim` preset of the quadrotor's scenarios, and the trim table of `quadcosim trim`.

`trim = "hover"` (any movement phase of Table 1) sets propulsion.w1_0..w4_0 to the phase's trim
speeds, propulsion.phaseP_model1..4 (P the phase) to the trim's motor models,
controller.U4_trim to the sum of the trim voltages, controller.U1_ff..U3_ff to their U1..U3
(U1 = V1 - V3, U2 = V4 - V2, U3 = V1 - V2 + V3 - V4) and controller.phase_cmd to the phase. The
trim is computed for the paper's parameters with the run's explicit body values of Table 2
(`body.m`, `body.l`, ... from [parameters] or --set), which then override nothing of it.
"""

from __future__ import annotations

import dataclasses

from ..components import phases
from ..components.controller import unmix
from ..components.parameters import BODY_FIELDS, RPM, load_parameters
from ..components.trim import trim, trim_table
from ..orchestrator.errors import UserError
from ..orchestrator.runs.library import Preset

PHASE_BY_NAME = {name: number for number, name in phases.NAMES.items()}


def trim_values(choice: str, explicit: dict[str, object], where: str) -> dict[str, object]:
    """Start values of the trim of movement phase `choice` (a name of components.phases.NAMES)."""
    phase = PHASE_BY_NAME[choice]
    body = {name: float(explicit[f"body.{name}"]) for name in BODY_FIELDS if f"body.{name}" in explicit}
    params = dataclasses.replace(load_parameters(), **body)
    try:
        params.validate("body")
        t = trim(phase, params)
    except (ValueError, ArithmeticError) as error:  # ParameterError, math domain error
        raise UserError(f"{where}: trim {choice!r}: {error}") from None
    values: dict[str, object] = {}
    for i, (w, model) in enumerate(zip(t.w, t.models), start=1):
        values[f"propulsion.w{i}_0"] = w
        values[f"propulsion.phase{phase}_model{i}"] = model
    U1, U2, U3, U4 = unmix(*t.V)
    values.update(
        {
            "controller.U4_trim": U4,
            "controller.U1_ff": U1,
            "controller.U2_ff": U2,
            "controller.U3_ff": U3,
            "controller.phase_cmd": phase,
        }
    )
    return values


TRIM = Preset("trim", tuple(PHASE_BY_NAME), trim_values, "a movement phase")


def trim_text() -> str:
    """Per phase and rotor: trim speed (rad/s, rpm), voltage, model, and that model's Table 4 speed."""
    params = load_parameters()
    lines = [
        f"{'phase':16s} rotor  {'w [rad/s]':>10s} {'w [rpm]':>9s} {'V [V]':>8s}  model  Table 4 [rpm]",
        "-" * 72,
    ]
    for t in trim_table(params):
        for i in range(4):
            model = t.models[i]
            label = f"{t.phase} {phases.NAMES[t.phase]}" if i == 0 else ""
            lines.append(
                f"{label:16s} {i + 1:>5d}  {t.w[i]:10.3f} {t.w[i] / RPM:9.1f} {t.V[i]:8.4f}  "
                f"{model:>5d}  {params.models[model - 1].rpm:13.0f}"
            )
    lines.append("-" * 72)
    lines.append(
        "Table 4 speeds [rpm]: "
        + ", ".join(f"{m.rpm:.0f}" for m in params.models)
        + "; each rotor gets the model whose speed is nearest its trim speed"
    )
    return "\n".join(lines)
