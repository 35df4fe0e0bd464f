"""The paper's parameters (Tables 2, 3, 5 and 7) as a typed object, read from a TOML file."""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DEFAULT_FILE = Path(__file__).with_name("data") / "parameters.toml"

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm

BODY_FIELDS = ("m", "l", "b", "d", "Ix", "Iy", "Iz", "Jr", "t_ad", "r_ad", "g")
GAIN_FIELDS = ("Kp1", "Kd1", "Kp2", "Kd2", "Kp3", "Kd3")


@dataclass(frozen=True)
class FieldInfo:
    """What the default parameter file says of a field besides its value."""

    unit: str
    description: str
    table: str  # the paper's table it comes from, "none" when not from the paper

    @property
    def source(self) -> str:
        """'Table N', or '' for a field the paper does not give."""
        return "" if self.table == "none" else f"Table {self.table}"


class ParameterError(ValueError):
    """A parameter file or value that cannot be used; the message names it."""


@dataclass(frozen=True)
class MotorModel:
    """One identified motor model: w' = -a w + K V around the operating speed `rpm`."""

    rpm: float  # operating speed of Table 4 [rpm]
    K: float  # input gain [rad/s^2 per V]
    a: float  # pole [1/s]

    @property
    def speed(self) -> float:
        """Operating speed [rad/s]."""
        return self.rpm * RPM


@dataclass(frozen=True)
class Parameters:
    """Body (Table 2), motor (Tables 3-5) and controller (Table 7) parameters, SI units."""

    m: float  # mass [kg]
    l: float  # arm length [m]  # noqa: E741 (the paper's name)
    b: float  # thrust coefficient [N s^2]
    d: float  # drag-torque coefficient [N m s^2]
    Ix: float  # [kg m^2]
    Iy: float  # [kg m^2]
    Iz: float  # [kg m^2]
    Jr: float  # rotor inertia [kg m^2]
    t_ad: float  # translational drag [kg/s]
    r_ad: float  # rotational drag [N m s]
    g: float  # gravity [m/s^2]
    V_max: float  # supply voltage [V]
    models: tuple[MotorModel, ...]  # Table 4 speeds with Table 5 models, in order
    Kp1: float
    Kd1: float
    Kp2: float
    Kd2: float
    Kp3: float
    Kd3: float

    def replace(self, **changes) -> Parameters:
        """A copy with some values changed (validated like a file).

        Parameters:
            **changes: field -> its new value.

        Returns:
            The new Parameters.

        Raises:
            ParameterError: a value is unusable.
        """
        new = dataclasses.replace(self, **changes)
        new.validate("replace()")
        return new

    @property
    def hover_speed(self) -> float:
        """Rotor speed at which four rotors carry the weight [rad/s]."""
        return math.sqrt(self.m * self.g / (4.0 * self.b))

    def validate(self, origin: str) -> None:
        """Check every value.

        Parameters:
            origin: where the values come from, for the message.

        Raises:
            ParameterError: naming `origin` and the field, when a value is unusable.
        """
        for name in BODY_FIELDS + ("V_max",) + GAIN_FIELDS:
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ParameterError(f"{origin}: {name} = {value} is not finite")
        for name in ("m", "l", "b", "d", "Ix", "Iy", "Iz", "g", "V_max"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"{origin}: {name} = {getattr(self, name)} must be > 0")
        for name in ("Jr", "t_ad", "r_ad"):
            if getattr(self, name) < 0.0:
                raise ParameterError(f"{origin}: {name} = {getattr(self, name)} must be >= 0")
        if not self.models:
            raise ParameterError(f"{origin}: motor.models is empty")
        for i, model in enumerate(self.models, start=1):
            for field in ("rpm", "K", "a"):
                value = getattr(model, field)
                if not math.isfinite(value) or value <= 0.0:
                    raise ParameterError(f"{origin}: motor.models[{i}].{field} = {value} must be > 0")
        speeds = [model.rpm for model in self.models]
        if speeds != sorted(speeds) or len(set(speeds)) != len(speeds):
            raise ParameterError(f"{origin}: motor.models must be in increasing rpm")


def _value(table: dict, section: str, name: str, origin: str) -> float:
    try:
        entry = table[section][name]
    except KeyError:
        raise ParameterError(f"{origin}: missing {section}.{name}") from None
    value = entry["value"] if isinstance(entry, dict) else entry
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{origin}: {section}.{name} = {value!r} is not a number")
    return float(value)


def load_parameters(path: str | Path | None = None) -> Parameters:
    """Read a parameter file.

    Parameters:
        path: the file (default: the paper's, quadcosim/components/data/parameters.toml).

    Returns:
        The Parameters.

    Raises:
        ParameterError: naming the file, when it is missing, malformed or holds an unusable value.
    """
    path = Path(path) if path is not None else DEFAULT_FILE
    origin = str(path)
    try:
        with open(path, "rb") as f:
            table = tomllib.load(f)
    except FileNotFoundError:
        raise ParameterError(f"{origin}: no such parameter file") from None
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{origin}: {error}") from None
    try:
        rows = table["motor"]["models"]
        models = tuple(MotorModel(float(row["rpm"]), float(row["K"]), float(row["a"])) for row in rows)
    except (KeyError, TypeError, ValueError) as error:
        raise ParameterError(f"{origin}: motor.models needs rows of rpm, K, a ({error})") from None
    params = Parameters(
        **{name: _value(table, "body", name, origin) for name in BODY_FIELDS},
        V_max=_value(table, "motor", "V_max", origin),
        models=models,
        **{name: _value(table, "controller", name, origin) for name in GAIN_FIELDS},
    )
    params.validate(origin)
    return params


@functools.cache
def field_info() -> dict[str, FieldInfo]:
    """Unit, description and table of every field, from the default file (read once a process).

    Keys: the fields of Parameters (m, ..., V_max, Kp1, ...) and of MotorModel (rpm, K, a). Only the
    default file is read: the FMUs' units and descriptions do not depend on a user's file.
    """
    with open(DEFAULT_FILE, "rb") as f:
        table = tomllib.load(f)
    motor = table["motor"]
    entries = {**table["body"], "V_max": motor["V_max"], **motor["model_fields"], **table["controller"]}
    return {name: FieldInfo(e["unit"], e["description"], e["table"]) for name, e in entries.items()}
