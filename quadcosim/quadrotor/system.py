"""The quadrotor's system: controller, propulsion and body, the file system.toml beside this one.

    controller --V1..V4, phase--> propulsion --w1..w4--> body --attitude, rates--> controller

Its instances name our FMUs `quadcosim:Controller`, `quadcosim:Propulsion` and
`quadcosim:RigidBody` (built on first use); the wiring and start values are the file's. The
library also holds their native C twins `quadcosim:ControllerNative`, `quadcosim:PropulsionNative`
and `quadcosim:RigidBodyNative`, built when a system names one.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path

from ..orchestrator.systems.system import System
from ..orchestrator.systems.system_file import read_system

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SYSTEM_FILE = Path(__file__).with_name("system.toml")
#: The attitude outputs: what a sweep reports settling times of by default.
ATTITUDE = ("body.phi", "body.theta", "body.psi")
#: The connections of system.toml as (source, target) pairs.
WIRING = tuple(tuple(pair) for pair in tomllib.loads(SYSTEM_FILE.read_text())["connections"])


def our_fmus() -> Mapping[str, Path]:
    """Our FMUs by name ("Controller", "Propulsion", "RigidBody", and their native twins
    "ControllerNative", "PropulsionNative", "RigidBodyNative" when a C compiler builds them),
    built first where missing or out of date."""
    from ..fmus.build import ensure_built

    return BuiltFmus(ensure_built())


class BuiltFmus(dict):
    """The pythonfmu FMUs, and each native twin built only when a system names it."""

    def __missing__(self, name: str) -> Path:
        from ..fmus.native.build import MODELS, build_native

        if name not in MODELS:
            raise KeyError(name)
        self[name] = build_native(name=name)
        return self[name]

    def __contains__(self, name: object) -> bool:
        from ..fmus.native.build import MODELS

        return name in MODELS or super().__contains__(name)


def default_system(fmus: Mapping[str, Path] | None = None) -> System:
    """The quadrotor on `fmus` ("Controller", "Propulsion", "RigidBody" -> FMU file; default: our
    three FMUs, built first if needed)."""
    return read_system(SYSTEM_FILE, our_fmus if fmus is None else lambda: fmus)
