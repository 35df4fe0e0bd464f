"""Checks: expectations evaluated on a run's recorded columns, each PASS or FAIL with its value.

Kinds (every check names a recorded `variable`; `after` and `before` [s] restrict it to a window;
`note` is printed beside it, e.g. the paper's value):
  final       |x(end) - target| <= tolerance
  max_abs     max |x| <= below
  drift       max |x - x(window start)| <= below
  min, max, mean   of x, within [above, below] (either bound may be left out)
  increases, decreases   x(end) > x(start) (or <), and monotone to within `tolerance` (default 0)
  settling    the time after which |x - x(end)| stays within band * |x(start) - x(end)|
              (band default 0.02, the 2 % settling time), counted from the window start, <= below
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import UserError

#: kind -> (required keys, optional keys with defaults)
KINDS = {
    "final": (("target", "tolerance"), {}),
    "max_abs": (("below",), {}),
    "drift": (("below",), {}),
    "min": ((), {"above": None, "below": None}),
    "max": ((), {"above": None, "below": None}),
    "mean": ((), {"above": None, "below": None}),
    "increases": ((), {"tolerance": 0.0}),
    "decreases": ((), {"tolerance": 0.0}),
    "settling": (("below",), {"band": 0.02}),
}
COMMON = {"kind", "variable", "after", "before", "note"}


@dataclass(frozen=True)
class Check:
    kind: str
    variable: str
    limits: dict = field(default_factory=dict)
    after: float | None = None
    before: float | None = None
    note: str = ""

    @classmethod
    def parse(cls, table: dict, where: str) -> Check:
        """A check from its TOML table; UserError naming `where` (file, line) and the key."""
        kind = table.get("kind")
        if not isinstance(kind, str) or kind not in KINDS:
            raise UserError(f"{where}: check kind {kind!r}: expected one of {', '.join(KINDS)}")
        required, optional = KINDS[kind]
        if not isinstance(table.get("variable"), str):
            raise UserError(f'{where}: check {kind} needs variable = "instance.variable"')
        for key in table:
            if key not in COMMON and key not in required and key not in optional:
                raise UserError(
                    f"{where}: check {kind} has no key {key!r} "
                    f"(it takes {', '.join(sorted(COMMON | set(required) | set(optional)))})"
                )
        limits = dict(optional)
        for key in required + tuple(optional):
            if key in table:
                limits[key] = _number(table[key], f"{where}: {key}")
            elif key in required:
                raise UserError(f"{where}: check {kind} needs {key}")
        if kind in ("min", "max", "mean") and limits["above"] is None and limits["below"] is None:
            raise UserError(f"{where}: check {kind} needs above or below")
        window = {k: _number(table[k], f"{where}: {k}") if k in table else None for k in ("after", "before")}
        note = table.get("note", "")
        if not isinstance(note, str):
            raise UserError(f"{where}: note must be a string")
        return cls(kind, table["variable"], limits, window["after"], window["before"], note)

    def evaluate(self, time: np.ndarray, x: np.ndarray) -> CheckResult:
        """PASS or FAIL on the samples x at `time` (inside the window)."""
        keep = np.ones(len(time), dtype=bool)
        if self.after is not None:
            keep &= time >= self.after - 1e-12
        if self.before is not None:
            keep &= time <= self.before + 1e-12
        t, x = time[keep], x[keep]
        if len(x) == 0:
            return CheckResult(self, False, math.nan, "no samples in the window")
        L = self.limits
        if self.kind == "final":
            value = float(x[-1])
            ok = abs(value - L["target"]) <= L["tolerance"]
            expect = f"target {L['target']:.10g} +- {L['tolerance']:.3g}"
        elif self.kind == "max_abs":
            value = float(np.max(np.abs(x)))
            ok, expect = value <= L["below"], f"<= {L['below']:.3g}"
        elif self.kind == "drift":
            value = float(np.max(np.abs(x - x[0])))
            ok, expect = value <= L["below"], f"<= {L['below']:.3g}"
        elif self.kind in ("min", "max", "mean"):
            value = float({"min": np.min, "max": np.max, "mean": np.mean}[self.kind](x))
            ok = (L["above"] is None or value >= L["above"]) and (L["below"] is None or value <= L["below"])
            expect = " and ".join(
                s
                for s in (
                    f">= {L['above']:.6g}" if L["above"] is not None else "",
                    f"<= {L['below']:.6g}" if L["below"] is not None else "",
                )
                if s
            )
        elif self.kind in ("increases", "decreases"):
            sign = 1.0 if self.kind == "increases" else -1.0
            value = float(x[-1] - x[0])
            worst = float(np.min(sign * np.diff(x))) if len(x) > 1 else 0.0
            ok = sign * value > 0 and worst >= -L["tolerance"]
            relation = ">" if sign > 0 else "<"
            expect = f"change {relation} 0, monotone to {L['tolerance']:.3g} (least progress {worst:.3g})"
        else:  # settling
            value = settling_time(t, x, L["band"])
            ok, expect = value <= L["below"], f"<= {L['below']:.3g} s"
        if not math.isfinite(value):
            ok = False
        return CheckResult(self, bool(ok), value, expect)

    def label(self) -> str:
        if self.after is None and self.before is None:
            return f"{self.kind} {self.variable}"
        start = "" if self.after is None else f"{self.after:g}"
        end = "" if self.before is None else f"{self.before:g}"
        return f"{self.kind} {self.variable} [{start}..{end} s]"


@dataclass(frozen=True)
class CheckResult:
    check: Check
    passed: bool
    value: float
    expectation: str

    def line(self) -> str:
        note = f"  ({self.check.note})" if self.check.note else ""
        verdict = "PASS" if self.passed else "FAIL"
        return f"{verdict}  {self.check.label()} = {self.value:.6g}  ({self.expectation}){note}"

    def as_dict(self) -> dict:
        return {
            "kind": self.check.kind,
            "variable": self.check.variable,
            "value": self.value,
            "passed": self.passed,
            "expectation": self.expectation,
            "note": self.check.note,
        }


def settling_time(t: np.ndarray, x: np.ndarray, band: float) -> float:
    """Time from t[0] after which |x - x[-1]| stays within band * |x[0] - x[-1]| [s]."""
    final = x[-1]
    width = band * abs(x[0] - final)
    outside = np.nonzero(np.abs(x - final) > width)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last + 1 >= len(t):
        return math.inf
    return float(t[last + 1] - t[0])


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserError(f"{where} = {value!r} is not a number")
    return float(value)
