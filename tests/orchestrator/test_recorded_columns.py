"""The recorded columns against the FMUs' own modelDescriptions, read by fmpy (not by our reader):
each instance's outputs in the order it declares them, each with its own unit."""

from __future__ import annotations

import fmpy
import pytest

import quadcosim


@pytest.fixture(scope="module")
def hover():
    return quadcosim.run("hover-recovery", stop=0.01)


@pytest.fixture(scope="module")
def declared():
    """instance -> [(output, unit)] in declaration order, from each FMU's modelDescription."""
    system = quadcosim.load_system()
    found = {}
    for instance, path in system.system.instances.items():
        description = fmpy.read_model_description(str(path))
        found[instance] = [
            (v.name, v.unit or (v.declaredType.unit if v.declaredType is not None else None))
            for v in description.modelVariables
            if v.causality == "output"
        ]
    return found


def test_each_instance_records_its_outputs_in_declaration_order(hover, declared):
    for instance, outputs in declared.items():
        recorded = [name.partition(".")[2] for name in hover.columns if name.partition(".")[0] == instance]
        assert recorded == [name for name, _ in outputs], instance


def test_each_column_has_its_own_variables_unit(hover, declared):
    units = {f"{instance}.{name}": unit for instance, outputs in declared.items() for name, unit in outputs}
    assert {name: hover.units[name] for name in hover.columns} == units
    # the body's outputs mix m, rad, m/s and rad/s within one batch of Reals
    assert len({units[f"body.{name}"] for name in ("x", "phi", "vx", "p")}) == 4
