"""What is particular to FMI 3.0 descriptions: the scalar types, arrays, and the features refused.

FMI 3.0 has more scalar types than FMI 2.0's Real, Integer, Boolean and String: Float32 and
Float64, eight integer types Int8..UInt64, Boolean, String, Binary (bytes), Enumeration (set and
got as Int64) and Clock. A variable may be an array (its Dimensions): it is exchanged as one value
reference with its elements in row-major order, and named element by element `x[1]`, `x[2, 1]`.
The master connects and sets each scalar type; arrays it records (one column per element) but
neither connects nor sets. Clocks (and so scheduled execution) are refused when the FMU is read.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from fmpy import fmi3

from ..errors import UserError


@dataclass(frozen=True)
class Type:
    """An FMI 3.0 value type: its C type, the `fmi3Get<name>`/`fmi3Set<name>` it uses, its kind
    (what it may connect to: Real, Integer, Boolean, String or Binary) and, for integers, its range."""

    name: str
    ctype: type
    access: str  # the <name> of fmi3Get<name> and fmi3Set<name>
    kind: str
    low: int | None = None
    high: int | None = None

    def holds(self, other: Type) -> bool:
        """Whether every value of `other` is a value of this type (a connection other -> self).

        Parameters:
            other: the type of the connection's source.

        Returns:
            True when it is.
        """
        if self.kind != other.kind:
            return False
        if self.kind == "Real":
            return self.name == "Float64" or other.name == "Float32"
        if self.kind == "Integer":
            return self.low <= other.low and other.high <= self.high
        return True


def _integer(name: str, bits: int, signed: bool) -> Type:
    low, high = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
    return Type(name, getattr(fmi3, f"fmi3{name}"), name, "Integer", low, high)


TYPES: dict[str, Type] = {
    "Float32": Type("Float32", fmi3.fmi3Float32, "Float32", "Real"),
    "Float64": Type("Float64", fmi3.fmi3Float64, "Float64", "Real"),
    **{
        f"{'' if signed else 'U'}Int{bits}": _integer(f"{'' if signed else 'U'}Int{bits}", bits, signed)
        for bits, signed in itertools.product((8, 16, 32, 64), (True, False))
    },
    "Boolean": Type("Boolean", fmi3.fmi3Boolean, "Boolean", "Boolean"),
    "String": Type("String", fmi3.fmi3String, "String", "String"),
    "Binary": Type("Binary", fmi3.fmi3Binary, "Binary", "Binary"),
}
TYPES["Enumeration"] = Type("Enumeration", fmi3.fmi3Int64, "Int64", "Integer", -(2**63), 2**63 - 1)

#: The FMI 3.0 type each FMI 2.0 type is (what a connection between the versions compares).
FMI2_AS_FMI3 = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int32", "Boolean": "Boolean",
                "String": "String"}  # fmt: skip


def value_type(type_name: str) -> Type:
    """The FMI 3.0 Type of an FMI 2.0 or 3.0 type name, for connecting and setting values.

    An Enumeration counts as FMI 2.0's, an Int32; an FMI 3.0 slave exchanges it as Int64 (TYPES).

    Parameters:
        type_name: the type's name (`Real`, `Float64`, `Enumeration`, ...).

    Returns:
        The Type.
    """
    return TYPES[FMI2_AS_FMI3.get(type_name, type_name)]


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The names of an array's elements in row-major order.

    Parameters:
        name: the variable's name.
        shape: its dimensions (`()` for a scalar).

    Returns:
        `x[1]`, ... or `m[1,1]`, `m[1,2]`, ...; `[name]` for a scalar.
    """
    if not shape:
        return [name]
    return [f"{name}[{','.join(map(str, k))}]" for k in itertools.product(*(range(1, n + 1) for n in shape))]


def refuse_unsupported(md, path) -> None:
    """Refuse an FMI 3.0 feature of `md` this master does not run: clocks.

    Parameters:
        md: the FMU's model description (fmpy's).
        path: the FMU file, for the message.

    Raises:
        UserError: naming the first such feature.
    """
    clocks = [v.name for v in md.modelVariables if v.type == "Clock" or v.clocks]
    if clocks:
        raise UserError(
            f"{path}: FMI 3.0 clocks are not supported (variable {clocks[0]!r}); this master runs "
            "co-simulation without clocks or event mode"
        )
