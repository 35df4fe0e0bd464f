"""The tables of docs/fmu-variables.md, written from the interface tables (quadcosim/fmus/interface).

`python -m quadcosim.fmus.variables_doc` rewrites each FMU's table between its markers in the
page (the prose around them is left as it is); tests/fmus/test_interface.py fails while the page
differs from what this writes. Start values are those of the paper's parameter file.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..components.parameters import Parameters, load_parameters
from .interface.controller import CONTROLLER
from .interface.propulsion import PROPULSION
from .interface.rigid_body import RIGID_BODY
from .interface.table import Interface, Row, Table

PAGE = Path(__file__).resolve().parents[2] / "docs" / "fmu-variables.md"
INTERFACES = (PROPULSION, RIGID_BODY, CONTROLLER)
COLUMNS = (
    "name",
    "type",
    "causality, variability",
    "start",
    "unit",
    "valid values",
    "depends on",
    "meaning",
    "in quadcosim/components/",
)


def markers(interface: Interface) -> tuple[str, str]:
    """The lines the generated table of an FMU stands between."""
    return (
        f"<!-- {interface.model}: table written by `python -m quadcosim.fmus.variables_doc`; do not edit -->",
        f"<!-- end of the {interface.model} table -->",
    )


def _span(values) -> str:
    return f"{values[0]}..{values[-1]}"


def _name(row: Row) -> str:
    """`V1`..`V4` for one index; the pattern in capitals with the ranges for more."""
    if not row.index:
        return f"`{row.name}`"
    if len(row.index) == 1:
        first, *_, last = row.indices()
        return f"`{row.name.format(**first)}`..`{row.name.format(**last)}`"
    pattern = row.name.format(**{index: index.upper() for index in row.index})
    return f"`{pattern}` ({', '.join(f'{index.upper()} {_span(v)}' for index, v in row.index.items())})"


def _meaning(row: Row) -> str:
    """The description, an index shown as its range (one index) or its capital (more)."""
    one = len(row.index) == 1
    return row.description.format(**{i: _span(v) if one else i.upper() for i, v in row.index.items()})


def _value(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f"`{value}`"
    return f"{value:g}"


def _start(row: Row, table: Table) -> str:
    """The start value, or where they come from when the row's variables start differently."""
    if row.causality == "output":
        return ""
    starts = {repr(v.start) for v in table.variables if v.row is row}
    if len(starts) == 1:
        return _value(next(v.start for v in table.variables if v.row is row))
    if not row.source:
        raise ValueError(f"{row.name}: the start values differ, and the row gives no source")
    return row.source


def _valid(row: Row) -> str:
    if row.check is not None:
        return row.check.rule.removeprefix("must be ")
    if row.minimum is not None or row.maximum is not None:
        low = "" if row.minimum is None else _value(row.minimum)
        return f"{low}..{'' if row.maximum is None else _value(row.maximum)}"
    return ""


def _depends(row: Row) -> str:
    if row.causality != "output":
        return ""
    return ", ".join(f"`{name}`" for name in row.depends) or "none"


def markdown(table: Table) -> str:
    """The table as Markdown, one line a row."""
    lines = [f"| {' | '.join(COLUMNS)} |", f"|{'---|' * len(COLUMNS)}"]
    for row in table.rows:
        cells = (
            _name(row),
            row.type,
            f"{row.causality}, {row.variability}",
            _start(row, table),
            row.unit or "-",
            _valid(row),
            _depends(row),
            _meaning(row),
            row.maps_to,
        )
        lines.append(f"| {' | '.join(cells)} |")
    return "\n".join(lines)


def page(text: str, params: Parameters) -> str:
    """`text` (the page) with every FMU's table written anew between its markers."""
    for interface in INTERFACES:
        begin, end = markers(interface)
        if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
            raise ValueError(f"{PAGE.name}: needs the lines {begin!r} and {end!r}, in that order, once")
        head, rest = text.split(begin)
        _, tail = rest.split(end)
        text = f"{head}{begin}\n{markdown(interface.table(params))}\n{end}{tail}"
    return text


def main() -> int:
    """Rewrite the tables of docs/fmu-variables.md; print the page's path."""
    PAGE.write_text(page(PAGE.read_text(), load_parameters()))
    print(PAGE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
