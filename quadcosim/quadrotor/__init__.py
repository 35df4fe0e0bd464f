"""The quadrotor as an application of the generic master: everything the master must not know.

`QUADROTOR` is its `Library` (quadcosim/orchestrator/runs/library.py): our FMUs by name and the default system
of the three (system.py, system.toml), the built-in scenarios of the paper (scenarios/*.toml),
the `trim` preset (trim.py), the figure's panels (panels.py) and its shape in 3D (shape.py).
"""

from pathlib import Path

from ..orchestrator.runs.library import Library
from .panels import PANELS
from .shape import body_of
from .system import SYSTEM_FILE, our_fmus
from .trim import TRIM

QUADROTOR = Library(
    name="quadrotor",
    fmus=our_fmus,
    system_file=SYSTEM_FILE,
    scenario_dir=Path(__file__).with_name("scenarios"),
    presets={TRIM.key: TRIM},
    panels=PANELS,
    body=body_of,
)
