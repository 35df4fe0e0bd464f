"""The two kinds of failure the orchestrator reports, each as one line that names what is wrong."""

import math


class UserError(ValueError):
    """A mistake in what the user gave (file, name, value, wiring): the CLI exits 2 with the message."""


class RunError(RuntimeError):
    """A run that failed after it started (an FMU answered Discard, Error or Fatal): exit 1."""


def finite_number(text: str, label: str) -> float:
    """The finite number `text` means; a UserError "<label> '<text>' is not a number/finite" otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"{label} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise UserError(f"{label} {text!r} is not finite")
    return value
