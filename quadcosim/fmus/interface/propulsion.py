"""The interface of Propulsion.fmu (and of its native twin PropulsionNative.fmu).

The four motors of components.propulsion; one model row (speed, K, a) per model of the parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ...components import phases
from ...components.parameters import RPM, MotorModel, Parameters
from ...components.propulsion import DEFAULT_HYSTERESIS, SWITCHING_RULES, Propulsion
from ...components.trim import phase_map
from .checks import between, non_negative, one_of, positive
from .table import Interface, Row, Table, parameter_row

ROTORS = range(1, 5)
PHASE_NAMES = ", ".join(f"{p} {name}" for p, name in phases.NAMES.items())
RULES = f"{', '.join(SWITCHING_RULES[:-1])} or {SWITCHING_RULES[-1]}"


def table(params: Parameters) -> Table:
    """The variables of Propulsion.fmu, start values from `params`."""
    models = params.models
    n = len(models)
    model_map = phase_map(params)
    rotor, model = {"i": ROTORS}, {"j": range(1, n + 1)}
    return Table(
        (
            Row("V{i}", "Real", "input", "commanded voltage of motor {i}, clamped to [0, V_max] inside",
                0.0, unit="V", index=rotor, derivative_order=1, maps_to="`V` of `Propulsion.advance`"),
            Row("phase", "Integer", "input",
                f"commanded movement phase 1..{len(phases.PHASES)} (Table 1: {PHASE_NAMES})", phases.HOVER,
                check=between(1, len(phases.PHASES)), minimum=1, maximum=len(phases.PHASES),
                maps_to="`phase` of `Propulsion.select`"),
            Row("w{i}", "Real", "output", "speed of rotor {i}", 0.0, unit="rad/s", index=rotor,
                init_depends=("w{i}_0",), derivative_order=1, maps_to="result of `Propulsion.advance`"),
            Row("model{i}", "Integer", "output",
                f"Table 5 model (1..{n}) rotor {{i}} used over the last step", 1, minimum=1, maximum=n,
                index=rotor,
                init_depends=("phase", "switching", "w{i}_0", "speed{j}", "phase{p}_model{i}"),
                maps_to="result of `Propulsion.select` (at initialization `Propulsion.initial_models`)"),
            Row("w{i}_0", "Real", "parameter", "initial speed of rotor {i}", 0.0, unit="rad/s",
                check=non_negative, index=rotor, maps_to="initial `w` of `Propulsion.initial_models`"),
            parameter_row("V_max", start=params.V_max, tunable=True, check=non_negative, minimum=0.0,
                          maps_to="`Propulsion.V_max`"),
            Row("switching", "String", "parameter",
                f"rule that picks each rotor's model: {RULES}", SWITCHING_RULES[0],
                check=one_of(*SWITCHING_RULES), maps_to="`Propulsion.switching`"),
            Row("hysteresis", "Real", "parameter",
                "band of the speed rule: how far past the midpoint between two operating speeds a rotor "
                "goes before it changes model", DEFAULT_HYSTERESIS, unit="rad/s", check=non_negative,
                minimum=0.0, maps_to="`Propulsion.hysteresis`"),
            parameter_row("speed{j}", "rpm", " of model {j}", unit="rad/s", index=model, check=positive,
                          start=lambda j: models[j - 1].speed,
                          maps_to="`MotorModel.rpm` of `Parameters.models` (speed / RPM)"),
            parameter_row("K{j}", "K", " of model {j}", index=model, check=positive,
                          start=lambda j: models[j - 1].K, maps_to="`MotorModel.K` of `Parameters.models`"),
            parameter_row("a{j}", "a", " of model {j}", index=model, check=positive,
                          start=lambda j: models[j - 1].a, maps_to="`MotorModel.a` of `Parameters.models`"),
            Row("phase{p}_model{i}", "Integer", "parameter", "Table 5 model of rotor {i} in phase {p}",
                lambda p, i: model_map[p - 1][i - 1], check=between(1, n), minimum=1, maximum=n,
                index={"p": phases.PHASES, "i": ROTORS}, source="trim of Table 1",
                maps_to="`Propulsion.phase_map[P-1][I-1]`"),
        )
    )  # fmt: skip


@dataclass(frozen=True)
class Motors:
    """The configured motors and their initial speeds w0 [rad/s]."""

    propulsion: Propulsion
    w0: tuple[float, float, float, float]


def configure(values: Mapping[str, object], base: Parameters) -> Motors:
    """The motors of the values of every parameter (by variable name), models replacing `base`'s."""
    models = tuple(
        MotorModel(values[f"speed{j}"] / RPM, values[f"K{j}"], values[f"a{j}"])
        for j in range(1, len(base.models) + 1)
    )
    model_map = tuple(tuple(values[f"phase{p}_model{i}"] for i in ROTORS) for p in phases.PHASES)
    propulsion = Propulsion(
        base.replace(models=models), model_map, values["switching"], values["hysteresis"], values["V_max"]
    )
    return Motors(propulsion, tuple(values[f"w{i}_0"] for i in ROTORS))


PROPULSION = Interface("Propulsion", table, configure)
