"""An FMU's variables as a table for people (`quadcosim info`)."""

from __future__ import annotations

from ..text import columns
from .fmu import FmuInfo


def variables_table(info: FmuInfo) -> str:
    """The variables of an FMU with type, causality, variability, unit, start and description.

    Parameters:
        info: the FMU's description.

    Returns:
        The table, as aligned text.
    """
    rows = [["name", "type", "causality", "variability", "unit", "start", "description"]]
    for v in info.variables.values():
        start = "" if v.start is None else str(v.start)
        rows.append([v.name, v.type, v.causality, v.variability, v.unit or "-", start, v.description or ""])
    lines = [
        f"{info.path}: {info.model_name} ({info.generation_tool or 'unknown tool'}), FMI {info.fmi_version} "
        "co-simulation",
        f"  canGetAndSetFMUstate: {str(info.can_get_and_set_state).lower()}, "
        f"direct feedthrough: {'yes' if info.has_feedthrough else 'no'}",
    ]
    lines += [f"  {line}" for line in columns(rows, right={5})]
    feed = {name: sorted(deps) for name, deps in info.dependencies.items() if deps}
    if feed:
        lines.append(
            "  outputs that depend directly on inputs: "
            + "; ".join(f"{k} <- {', '.join(v)}" for k, v in feed.items())
        )
    return "\n".join(lines)
