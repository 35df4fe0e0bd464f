"""The releases of pythonfmu and pythonfmu3 that our FMUs are built with, and the check of the
installed ones.

Our FMUs depend on those packages' internals, not only on their documented interfaces:
pythonfmu 0.7.0's Python sources are copied into every FMU (quadcosim/fmus/build.py), its
library's answers to the derivative calls are replaced by quadcosim/fmus/shim/, its FMU state
calls and its re-execution of the slave script are worked around (quadcosim/fmus/runtime/,
quadcosim/fmus/slaves/); pythonfmu3 0.3.4's dropped start time, stub of
fmi3GetOutputDerivatives and log format are too (quadcosim/fmus/fmi3/). Another release may
break any of them without an error, so the build code refuses it at import, in one line.
pyproject.toml's bounds say the same (tests/fmus/test_supported.py holds them together).
"""

from __future__ import annotations

import importlib
import re

#: package -> (the release it is tested with, the first release it is not), as `>=low,<high`.
SUPPORTED = {"pythonfmu": ("0.7.0", "0.7.1"), "pythonfmu3": ("0.3.4", "0.3.5")}


class UnsupportedRelease(ImportError):
    """An installed pythonfmu or pythonfmu3 outside SUPPORTED."""


def installed(package: str) -> str:
    """The installed release of `package` (its `__version__`), importing it."""
    return importlib.import_module(package).__version__


def requirement(package: str) -> str:
    """`package>=low,<high`, as pip takes it."""
    low, high = SUPPORTED[package]
    return f"{package}>={low},<{high}"


def require(package: str) -> None:
    """Refuse, by UnsupportedRelease naming both, an installed release of `package` (pythonfmu or
    pythonfmu3) outside SUPPORTED."""
    version = installed(package)
    low, high = SUPPORTED[package]
    if not _release(low) <= _release(version) < _release(high):
        needed = requirement(package)
        raise UnsupportedRelease(
            f"{package} {version} is installed; quadcosim's FMUs are built on its internals and need "
            f"{needed}: pip install '{needed}'"
        )


def _release(version: str) -> tuple[int, ...]:
    """The first three release numbers of a version: `0.7.1rc1` -> (0, 7, 1) (a pre-release counts
    as its release, and is refused with it), `0.7.0.post1` -> (0, 7, 0)."""
    found = re.match(r"\d+(\.\d+)*", version)
    numbers = tuple(int(n) for n in found.group().split(".")) if found else ()
    return (numbers + (0, 0, 0))[:3] if numbers else ()
