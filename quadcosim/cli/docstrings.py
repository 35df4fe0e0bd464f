"""The docstring format of the public API, read into its parts for docs/api.md.

A docstring is prose (the first line a summary), then any of these sections, each a header line
alone and its entries indented by four spaces:

    Parameters:
        stop: the stop time [s], instead of the scenario's (default: the scenario's).
        set: `instance.variable` -> value; a line that goes on is indented
            further, and joined to the entry.
    Returns:
        The Result, in memory.
    Raises:
        UserError: a mistake in what was given, before any FMU runs.
    Attributes:
        time: the communication points [s].

Units are in brackets after what they measure. `Returns` is prose; the other sections are
`name: text` entries (a name may be written with its `*` or `**`).
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass, field

#: The section headers, in the order they are written.
SECTIONS = ("Parameters", "Returns", "Raises", "Attributes")

_ENTRY = re.compile(r"^\*{0,2}([A-Za-z_][\w.]*): (.+)$")


@dataclass
class Docstring:
    """A docstring in its parts: prose, and name -> text per section (`returns`: prose)."""

    prose: str = ""
    parameters: dict[str, str] = field(default_factory=dict)
    returns: str = ""
    raises: dict[str, str] = field(default_factory=dict)
    attributes: dict[str, str] = field(default_factory=dict)


def parse(doc: str | None, where: str) -> Docstring:
    """The parts of docstring `doc`; ValueError naming `where` (the object) on a malformed section.

    Parameters:
        doc: the docstring (None: the object has none).
        where: what it belongs to, for the message (`quadcosim.run`).

    Returns:
        Its prose and sections; an empty Docstring when `doc` is None.
    """
    lines = inspect.cleandoc(doc or "").splitlines()
    headers = [k for k, line in enumerate(lines) if line.rstrip(":") in SECTIONS and line.endswith(":")]
    end = headers[0] if headers else len(lines)
    parsed = Docstring(prose="\n".join(lines[:end]).strip())
    for k, start in enumerate(headers):
        section = lines[start].rstrip(":")
        body = lines[start + 1 : headers[k + 1] if k + 1 < len(headers) else len(lines)]
        if section == "Returns":
            parsed.returns = " ".join(line.strip() for line in body if line.strip())
        else:
            setattr(parsed, section.lower(), _entries(body, f"{where}, {section}"))
    return parsed


def _entries(body: list[str], where: str) -> dict[str, str]:
    """name -> text of a section's lines (an entry at 4 spaces, its continuation deeper)."""
    entries: dict[str, str] = {}
    name = None
    for line in body:
        if not line.strip():
            continue
        if line.startswith("    ") and not line.startswith("     "):
            match = _ENTRY.match(line.strip())
            if match is None:
                raise ValueError(f"{where}: {line.strip()!r} is not `name: text`")
            name = match.group(1)
            if name in entries:
                raise ValueError(f"{where}: {name} is given twice")
            entries[name] = match.group(2)
        elif line.startswith("     ") and name is not None:
            entries[name] += " " + line.strip()
        else:
            raise ValueError(f"{where}: {line.strip()!r} is not indented as an entry (4 spaces)")
    return entries
