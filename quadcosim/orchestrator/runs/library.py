"""What an application gives the generic master: its default system, scenarios, presets and figure.

The master knows nothing of any model. An application (the quadrotor: `quadcosim.quadrotor`)
describes itself with a `Library`: its FMUs by name (built on first use; a system file names them
`quadcosim:NAME`), the system file a run uses when none is given, the folder of its built-in
scenarios, the presets its scenarios may name (a top-level key whose value expands into start
values, like the quadrotor's `trim = "hover"`), the panels of its figure, and its body for the
3D view and animation.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError, named
from ..results.figures import Panel, Shape
from ..systems.system import System
from ..systems.system_file import Fmus, read_system

#: A preset's expansion: (its chosen value, the run's explicit start values by
#: `instance.variable`, where it is written) -> start values by `instance.variable`.
Expand = Callable[[str, dict[str, object], str], dict[str, object]]

@dataclass(frozen=True)
class Preset:
    """A scenario key that expands into start values: `key = "choice"` in the scenario file.

    The explicit values (the scenario's [parameters] and the user's `set`) come after the
    expansion, so they win; they are also given to `expand`, which may depend on them (a trim
    recomputed for another mass).
    """

    key: str
    choices: tuple[str, ...]
    expand: Expand
    description: str = ""


@dataclass(frozen=True)
class Library:
    """An application's default system, built-in scenarios, presets and figure panels."""

    name: str
    fmus: Fmus | None = None
    system_file: Path | None = None  # the default system, a TOML system file
    scenario_dir: Path | None = None
    presets: Mapping[str, Preset] = field(default_factory=dict)
    panels: tuple[Panel, ...] = ()
    body: Shape | None = None  # how to draw a run in 3D (view3d); None: it cannot be

    def default_system(self) -> System:
        """The system of `system_file`; UserError when the library has none."""
        if self.system_file is None:
            raise UserError(
                f"no system given: name a system file ({named('system', 'FILE.toml', 'FILE.ssp')})", "system"
            )
        return read_system(self.system_file, self.fmus)

    def scenarios(self) -> dict[str, Path]:
        """Name -> file of the built-in scenarios, sorted by name."""
        if self.scenario_dir is None:
            return {}
        return {p.stem: p for p in sorted(self.scenario_dir.glob("*.toml"))}


#: No application: systems and scenarios must be given as files.
NONE = Library("none")
