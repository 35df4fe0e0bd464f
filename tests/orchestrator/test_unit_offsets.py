"""A unit with an offset (degC into K) under a declared transformation: the unit conversion comes
first, then the declared one, so the unit's offset is scaled by the declared factor.

a.y [degC] -> b.u [K] with factor 2 and offset 1 (SSP's order: convert, then transform):
b.u = 2 (a.y + 273.15) + 1. Dropping the factor from the unit's offset would give 2 a.y + 274.15.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

import quadcosim
from quadcosim.orchestrator.systems.system import check_system
from quadcosim.orchestrator.systems.system_file import read_system
from tests.support import c_fmus

STEP = 0.1
FACTOR, OFFSET = 2.0, 1.0
KELVIN = 273.15


def _with_unit(source: Path, target: Path, variable: str, unit: str) -> Path:
    """A copy of a C FMU whose `variable` is declared in `unit` (degC or K, both defined)."""
    shutil.copy(source, target)
    with zipfile.ZipFile(target) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    definitions = root.find("UnitDefinitions")
    for name, offset in (("degC", str(KELVIN)), ("K", "0")):
        ET.SubElement(ET.SubElement(definitions, "Unit", name=name), "BaseUnit", K="1", offset=offset)
    for v in root.find("ModelVariables"):
        if v.get("name") == variable:
            v.find("Real").set("unit", unit)
    members["modelDescription.xml"] = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return target


@pytest.fixture
def system(tmp_path):
    fmu = c_fmus.build(c_fmus.TERMINATOR)
    a = _with_unit(fmu, tmp_path / "a.fmu", "y", "degC")
    b = _with_unit(fmu, tmp_path / "b.fmu", "u", "K")
    path = tmp_path / "heat.toml"
    path.write_text(
        f'[instances.a]\nfmu = "{a}"\n[instances.a.start]\nu = 2.0\nt_end = 5.0\n'
        f'[instances.b]\nfmu = "{b}"\n[instances.b.start]\nt_end = 5.0\n'
        f'[[connections]]\nfrom = "a.y"\nto = "b.u"\nfactor = {FACTOR}\noffset = {OFFSET}\n'
    )
    return path


def test_the_units_offset_is_scaled_by_the_declared_factor(system):
    (link,) = check_system(read_system(system)).links
    assert (link.factor, link.offset) == pytest.approx((FACTOR, FACTOR * KELVIN + OFFSET), rel=1e-15)


def test_a_run_converts_then_transforms(system, tmp_path):
    scenario = tmp_path / "heat-run.toml"
    scenario.write_text(f'description = "x"\nstop_time = 1.0\nstep = {STEP}\nsystem = "{system.name}"\n')
    result = quadcosim.run(scenario)
    # b integrates u_k = 2 (2 t_(k+1) + 273.15) + 1 held over each step (a steps first)
    n = (result.time / STEP).round()
    expected = STEP * (FACTOR * 2 * STEP * n * (n + 1) / 2 + n * (FACTOR * KELVIN + OFFSET))
    assert result["b.y"] == pytest.approx(expected, rel=1e-12)
