"""The layers one can see: every import of every module of ours, read from the source, goes down.

    components            the physics (imports nothing of ours)
    fmus                  -> components              (the FMUs carry both)
    orchestrator          nothing of ours            (the generic master), in floors:
                          base < results < fmi < systems < engine < runs
    quadrotor             -> orchestrator, fmus, components
    verification, interop -> quadrotor and below;  sweep -> orchestrator
    quadcosim (api)       -> everything but the command line
    quadcosim.cli         -> everything; nothing imports it

`quadcosim.cache` (the per-user cache folder) is below every layer.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import quadcosim

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "quadcosim"
BELOW = {
    "cache": set(),
    "components": set(),
    "fmus": {"components"},
    "orchestrator": set(),
    "quadrotor": {"orchestrator", "fmus", "components"},
    "verification": {"quadrotor", "orchestrator", "fmus", "components"},
    "interop": {"quadrotor", "orchestrator", "fmus", "components"},
    "sweep": {"orchestrator"},
    "api": {"verification", "interop", "sweep", "quadrotor", "orchestrator", "fmus", "components"},
    "cli": {"api", "verification", "interop", "sweep", "quadrotor", "orchestrator", "fmus", "components"},
}
GENERIC = ("components", "fmus", "orchestrator", "quadrotor", "verification", "sweep", "interop", "cli")
#: The orchestrator's own floors, bottom up: each imports only the floors before it.
FLOORS = ("base", "results", "fmi", "systems", "engine", "runs")


def modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the package, read from the repository's folder."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        found[".".join(("quadcosim", *path.relative_to(PACKAGE).with_suffix("").parts))] = path
    return {name.removesuffix(".__init__"): path for name, path in found.items()}


def floor_of(module: str) -> str:
    """The orchestrator floor of a dotted module name of quadcosim.orchestrator."""
    parts = module.split(".")
    return parts[2] if len(parts) > 3 and parts[2] in FLOORS else "base"


def layer_of(module: str) -> str:
    """The layer a dotted module name belongs to."""
    parts = module.split(".")
    if parts[1:2] == ["cache"]:
        return "cache"
    if len(parts) > 1 and parts[1] in BELOW and parts[1] != "api":
        return parts[1]
    return "api"  # quadcosim itself, quadcosim.api, quadcosim.__main__


def imports(module: str, path: Path) -> list[tuple[str, int]]:
    """(dotted name, line) of every module `module` imports (at any depth of its code)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            found.append((name, node.lineno))
    return found


OURS = modules()


def test_every_folder_of_the_layout_is_read():
    layers = {layer_of(name) for name in OURS}
    assert layers == set(BELOW), layers
    assert len(OURS) > 60


@pytest.mark.parametrize("module", sorted(OURS))
def test_imports_go_down_the_layers(module):
    layer = layer_of(module)
    for name, line in imports(module, OURS[module]):
        where = f"{OURS[module].relative_to(ROOT)}:{line} imports {name}"
        assert name.split(".")[0] not in GENERIC, f"{where}: a generic top-level name"
        if not name.startswith("quadcosim.") or layer_of(name) == layer:
            continue
        target = layer_of(name)
        if module == "quadcosim.__main__" and target == "cli":
            continue  # `python -m quadcosim` is the command line
        assert target in BELOW[layer] | {"cache"}, f"{where}: {layer} may not import {target}"


@pytest.mark.parametrize("module", sorted(name for name in OURS if layer_of(name) == "orchestrator"))
def test_the_orchestrator_imports_go_down_its_floors(module):
    floor = floor_of(module)
    for name, line in imports(module, OURS[module]):
        if layer_of(name) != "orchestrator" or name == "quadcosim.orchestrator":
            continue
        target = floor_of(name)
        where = f"{OURS[module].relative_to(ROOT)}:{line} imports {name}"
        assert FLOORS.index(target) <= FLOORS.index(floor), f"{where}: {floor} may not import {target}"


def test_the_result_imports_no_fmi_code():
    """Importing the data class Result loads neither fmpy nor our FMI, systems or engine floors."""
    code = (
        "import sys; import quadcosim.orchestrator.results.result; "
        "print(' '.join(m for m in sys.modules if m.split('.')[0] == 'fmpy' or "
        "m.split('.')[:3] in (['quadcosim', 'orchestrator', f] "
        "for f in ('fmi', 'systems', 'engine', 'runs'))))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.split() == []


def test_the_layers_have_no_cycle():
    edges = {(a, b) for a, below in BELOW.items() for b in below}
    for a, b in edges:
        assert (b, a) not in edges
    order = []  # each layer after everything below it
    pending = set(BELOW)
    while pending:
        ready = {layer for layer in pending if BELOW[layer] <= set(order)}
        assert ready, f"a cycle among {pending}"
        order += sorted(ready)
        pending -= ready


def test_the_package_exposes_the_api_lazily():
    api = {"run", "Simulation", "Result", "load_scenario", "load_system", "scenarios"}
    assert api <= set(quadcosim.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        quadcosim.nothing  # noqa: B018
