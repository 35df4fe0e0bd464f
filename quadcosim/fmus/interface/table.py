"""Interface tables: an FMU's variables, one row per variable or indexed family of variables.

A row's name, description and dependencies are patterns in its indices: the row
`Row("V{i}", "Real", "input", "commanded voltage of motor {i}", 0.0, index={"i": range(1, 5)})`
is the variables V1..V4. A dependency pattern takes the row's own indices; an index it leaves open
stands for every value, so `phase{p}_model{i}` in the row of `model{i}` is phase1_model{i} ..
phase8_model{i}. The table gives the variables in declaration order, which is the order of their
value references.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field

from ...components.parameters import Parameters, field_info
from .checks import Check
from .units import UNITS

#: How a value given by name becomes a value of each type.
CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


class UnknownVariable(ValueError):
    """A value given for a name the configure step does not read; `name` is that name."""

    def __init__(self, name: str):
        super().__init__(f"{name}: not a variable that configures the model")
        self.name = name


@dataclass(frozen=True, eq=False)
class Row:
    """One variable, or a family of variables over `index`, of an FMU."""

    name: str  # pattern in the indices, e.g. "phase{p}_model{i}"
    type: str  # "Real", "Integer", "Boolean" or "String"
    causality: str  # "input", "output" or "parameter"
    description: str  # pattern in the indices
    start: object = None  # a value, or a function of the indices; outputs: held until evaluated
    unit: str | None = None
    maps_to: str = ""  # what it is in quadcosim/components/: the field or argument it feeds, the result it is
    tunable: bool = False  # parameters: may change after initialization
    check: Check | None = None  # refuses a value set (see checks.py)
    minimum: float | None = None  # modelDescription min
    maximum: float | None = None  # modelDescription max
    depends: tuple[str, ...] = ()  # outputs: the inputs they depend on directly, while stepping
    # outputs: the inputs and parameters they depend on at initialization (default: `depends`); the
    # pythonfmu FMUs and the native rigid body and controller declare every parameter besides, the
    # native propulsion exactly these
    init_depends: tuple[str, ...] | None = None
    index: Mapping[str, Sequence[int]] = field(default_factory=dict)  # index name -> its values
    source: str = ""  # where the start values come from, e.g. "Table 4"
    # Real inputs: the order of input derivatives quadcosim/components/ step exactly with (a ramp: 1); Real
    # outputs: the order of time derivatives quadcosim/components/ give exactly. An FMU declares them only
    # where its library implements the calls: the native twins, and the pythonfmu FMUs built
    # with the library of quadcosim/fmus/shim/ in front of pythonfmu 0.7.0's (which answers both with
    # fmi2Error)
    derivative_order: int = 0

    @property
    def variability(self) -> str:
        """FMI variability: parameters fixed or tunable, Reals continuous, the others discrete."""
        if self.causality == "parameter":
            return "tunable" if self.tunable else "fixed"
        return "continuous" if self.type == "Real" else "discrete"

    def indices(self) -> list[dict[str, int]]:
        """The index values of each of the row's variables, in declaration order."""
        return [dict(zip(self.index, values)) for values in itertools.product(*self.index.values())]


@dataclass(frozen=True)
class Variable:
    """One variable of a table; `depends` and `init_depends` are names of the table's variables."""

    name: str
    type: str
    causality: str
    variability: str
    description: str
    start: object
    unit: str | None
    tunable: bool
    check: Check | None
    minimum: float | None
    maximum: float | None
    depends: tuple[str, ...]
    init_depends: tuple[str, ...]
    derivative_order: int
    row: Row


class _Open(dict):
    """Format values that leave an index the mapping lacks as it is: '{p}'."""

    def __missing__(self, key: str) -> str:
        return f"{{{key}}}"


def _names_of(pattern: str, known: Sequence[str]) -> list[str]:
    """The variables among `known` that a dependency pattern (open indices left as '{x}') names."""
    parts = re.split(r"\{\w+\}", pattern)
    regex = re.compile(r"\d+".join(map(re.escape, parts)))
    names = [name for name in known if regex.fullmatch(name)]
    if not names:
        raise ValueError(f"dependency {pattern!r} names no variable of the table")
    return names


class Table:
    """The variables of an FMU in declaration (value-reference) order, expanded from its rows."""

    def __init__(self, rows: Sequence[Row]):
        self.rows = tuple(rows)
        expanded = [(row, index) for row in self.rows for index in row.indices()]
        names = [row.name.format(**index) for row, index in expanded]
        if len(set(names)) != len(names):
            raise ValueError(f"variables declared twice: {sorted({n for n in names if names.count(n) > 1})}")
        for row in self.rows:
            if row.unit is not None and row.unit not in UNITS:
                raise ValueError(f"{row.name}: unit {row.unit!r} is missing from UNITS")

        def resolved(patterns, index) -> tuple[str, ...]:
            found = (_names_of(p.format_map(_Open(index)), names) for p in patterns)
            return tuple(dict.fromkeys(itertools.chain.from_iterable(found)))

        self.variables = tuple(
            Variable(
                name,
                row.type,
                row.causality,
                row.variability,
                row.description.format(**index),
                row.start(**index) if callable(row.start) else row.start,
                row.unit,
                row.tunable,
                row.check,
                row.minimum,
                row.maximum,
                resolved(row.depends, index),
                resolved(row.depends if row.init_depends is None else row.init_depends, index),
                row.derivative_order,
                row,
            )
            for name, (row, index) in zip(names, expanded)
        )
        self.by_name = {variable.name: variable for variable in self.variables}

    def names(self, causality: str) -> tuple[str, ...]:
        """The names of the variables of one causality, in declaration order."""
        return tuple(v.name for v in self.variables if v.causality == causality)

    def completed(self, given: Mapping[str, object], names: Collection[str]) -> dict[str, object]:
        """The values of `names`: those `given`, as values of each variable's type, else the start
        values. UnknownVariable for a name given that is not among `names`."""
        for name in given:
            if name not in names:
                raise UnknownVariable(name)
        return {
            name: CONVERT[self.by_name[name].type](given[name]) if name in given else self.by_name[name].start
            for name in names
        }


def parameter_row(name: str, key: str | None = None, of: str = "", then: str = "", **row) -> Row:
    """A Real parameter described by the parameter file's metadata of field `key` (default: `name`).

    Its description is the file's, then `of`, the table it comes from in parentheses, then `then`;
    its unit the file's unless `row` gives one; `row` gives the rest (start, check, maps_to, ...).
    """
    info = field_info()[key or name]
    source = f" ({info.source})" if info.source else ""
    row.setdefault("unit", info.unit)
    return Row(name, "Real", "parameter", f"{info.description}{of}{source}{then}", source=info.source, **row)


@dataclass(frozen=True)
class Interface:
    """An FMU's interface: its table and its configure step (values by name -> quadcosim/components/ objects).

    `configure(values, base)` reads the values of every parameter and of `configured_inputs`, by
    variable name, and changes the parameters `base` with them.
    """

    model: str  # the FMU's model name
    table: Callable[[Parameters], Table]  # the table, start values from the parameters
    configure: Callable[[Mapping[str, object], Parameters], object]
    configured_inputs: tuple[str, ...] = ()  # inputs configure reads besides the parameters

    def configured(self, given: Mapping[str, object], base: Parameters) -> object:
        """`configure` of the values `given` by name, the others the start values of `base`'s table."""
        return self.configure(self.settings(given, base), base)

    def settings(self, given: Mapping[str, object], base: Parameters) -> dict[str, object]:
        """Every value configure reads: those `given` by name, else the start values of `base`'s
        table. UnknownVariable for a name configure does not read."""
        table = self.table(base)
        return table.completed(given, (*table.names("parameter"), *self.configured_inputs))
