"""The checks of the interface tables: each a function of a value giving why it is refused, or None.

A check's `rule` is its refusal ("must be > 0"), also shown in docs/fmu-variables.md. Setters call
the checks on every value set, so each is one plain function.
"""

from __future__ import annotations

from collections.abc import Callable

Check = Callable[[object], "str | None"]


def positive(value: float) -> str | None:
    """Reason `value` is refused, or None: it must be > 0."""
    return None if value > 0.0 else "must be > 0"


def non_negative(value: float) -> str | None:
    """Reason `value` is refused, or None: it must be >= 0."""
    return None if value >= 0.0 else "must be >= 0"


positive.rule = "must be > 0"
non_negative.rule = "must be >= 0"


def between(low: int, high: int) -> Check:
    """A check that an Integer lies in low..high."""
    rule = f"must be in {low}..{high}"

    def check(value: int) -> str | None:
        return None if low <= value <= high else rule

    check.rule = rule
    check.low, check.high = low, high
    return check


def one_of(*choices: str) -> Check:
    """A check that a String is one of `choices`."""
    rule = f"must be one of {', '.join(choices)}"

    def check(value: str) -> str | None:
        return None if value in choices else rule

    check.rule = rule
    check.choices = choices
    return check
