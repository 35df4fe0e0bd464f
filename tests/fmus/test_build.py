"""The built FMUs: valid for two checkers, a complete modelDescription, unique module names,
documentation, and a build that rebuilds only what is stale."""

import os
import re
import subprocess
import sys
import zipfile
from html import escape
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from quadcosim.fmus.build import FMUS, build, ensure_built, expected_guid

NAMES = [fmu.name for fmu in FMUS]


@pytest.fixture(scope="module")
def fmus():
    return ensure_built()


@pytest.fixture(scope="module")
def descriptions(fmus):
    return {name: read_model_description(path) for name, path in fmus.items()}


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_finds_no_problem(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.peers
@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_fmutool_check_passes(fmus, name):
    fmutool = Path(sys.executable).with_name("fmutool")
    command = [str(fmutool) if fmutool.exists() else "fmutool", "-input", str(fmus[name]), "-check"]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "ERROR" not in log
    assert "compliant with FMI-2.0" in log and "No semantic error" in log


@pytest.mark.parametrize("name", NAMES)
def test_every_variable_is_described_and_every_real_has_a_defined_unit(descriptions, name):
    md = descriptions[name]
    units = {unit.name for unit in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in units, v.name
    assert units == {v.unit for v in md.modelVariables if v.unit}  # no unused definitions
    for unit in md.unitDefinitions:
        assert unit.baseUnit is not None, unit.name


def test_si_base_units_of_some_units(descriptions):
    units = {u.name: u.baseUnit for name in NAMES for u in descriptions[name].unitDefinitions}
    volt = units["V"]
    assert (volt.kg, volt.m, volt.s, volt.A) == (1, 2, -3, -1)
    assert (units["rad/s"].rad, units["rad/s"].s) == (1, -1)
    per_degree = units["V/deg"]
    assert per_degree.rad == -1 and per_degree.factor == pytest.approx(57.29577951308232)


@pytest.mark.parametrize("name", NAMES)
def test_integer_inputs_and_outputs_are_discrete(descriptions, name):
    for v in descriptions[name].modelVariables:
        if v.type == "Integer" and v.causality in ("input", "output"):
            assert v.variability == "discrete", v.name


@pytest.mark.parametrize("name", ["Propulsion", "RigidBody"])
def test_state_outputs_declare_no_feedthrough(descriptions, name):
    md = descriptions[name]
    assert md.outputs and all(unknown.dependencies == [] for unknown in md.outputs)


def test_controller_outputs_name_the_inputs_they_depend_on(descriptions):
    md = descriptions["Controller"]
    depends = {u.variable.name: {v.name for v in u.dependencies} for u in md.outputs}
    roll, pitch, yaw = ({f"{a}", f"{a}_dot", f"{a}_ref"} for a in ("phi", "theta", "psi"))
    assert depends == {
        "V1": roll | yaw,
        "V2": pitch | yaw,
        "V3": roll | yaw,
        "V4": pitch | yaw,
        "U1": roll,
        "U2": pitch,
        "U3": yaw,
        "U4": set(),
        "phase": {"phi_ref", "theta_ref", "psi_ref"},
    }


@pytest.mark.parametrize("name", NAMES)
def test_initial_unknowns_are_the_outputs_and_depend_on_inputs_only_where_they_do(descriptions, name):
    md = descriptions[name]
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.initialUnknowns] == outputs
    by_output = {u.variable.name: u for u in md.outputs}
    for unknown in md.initialUnknowns:
        inputs = {v.name for v in unknown.dependencies if v.causality == "input"}
        expected = {v.name for v in by_output[unknown.variable.name].dependencies}
        if name == "Propulsion" and unknown.variable.name.startswith("model"):
            expected = {"phase"}  # the initial model comes from the phase map
        if name == "RigidBody" and unknown.variable.name == "gyro_torque":
            expected = {"w1", "w2", "w3", "w4"}
        assert inputs == expected, unknown.variable.name


@pytest.mark.parametrize("name", NAMES)
def test_capabilities_experiment_and_identity(descriptions, name):
    md = descriptions[name]
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.modelIdentifier == name
    assert md.defaultExperiment.stepSize == "0.001" and md.defaultExperiment.stopTime == "10.0"
    assert md.generationTool.startswith("quadcosim ")
    assert md.version and md.author and md.license
    assert md.guid == expected_guid(next(f for f in FMUS if f.name == name))


def test_guids_differ_between_fmus(descriptions):
    assert len({md.guid for md in descriptions.values()}) == 3


def test_parameters_are_tunable_only_where_a_change_mid_run_means_something(descriptions):
    tunable = {
        name: {v.name for v in md.modelVariables if v.variability == "tunable"}
        for name, md in descriptions.items()
    }
    assert tunable["Propulsion"] == {"V_max"}
    assert tunable["RigidBody"] == set()
    gains = {"Kp1", "Kd1", "Kp2", "Kd2", "Kp3", "Kd3"}
    offsets = {"U1_ff", "U2_ff", "U3_ff", "U4_ff"}
    assert tunable["Controller"] == gains | offsets | {"U4_trim", "V_max", "phase_cmd"}


@pytest.mark.parametrize("name", NAMES)
def test_physics_rides_under_module_names_unique_to_the_fmu_version(fmus, name):
    with zipfile.ZipFile(fmus[name]) as archive:
        files = archive.namelist()
        top = {Path(f).parts[1] for f in files if f.startswith("resources/") and len(Path(f).parts) > 2}
        script = archive.read("resources/slavemodule.txt").decode().strip()
        source = archive.read(f"resources/{script}.py").decode()
    key = next(f.key for f in FMUS if f.name == name)
    (package,) = top - {"pythonfmu"}
    assert re.fullmatch(rf"_quadcosim_{key}_[0-9a-f]{{12}}", package)
    assert script == f"quadcosim_{key}_fmu_{package[-12:]}"
    assert f"resources/{package}/components/propulsion.py" in files
    assert f"resources/{package}/components/data/parameters.toml" in files
    assert f"resources/{package}/fmus/interface/{key}.py" in files
    assert f"resources/{package}/fmus/runtime/base.py" in files
    assert not re.search(r"^\s*(from|import) (components|fmus)\b", source, re.MULTILINE)


@pytest.mark.parametrize("name", NAMES)
def test_documentation_lists_every_variable_with_its_unit(fmus, descriptions, name):
    with zipfile.ZipFile(fmus[name]) as archive:
        page = archive.read("documentation/index.html").decode()
    assert escape(descriptions[name].description) in page
    for v in descriptions[name].modelVariables:
        assert f"<td>{v.name}</td>" in page
        if v.unit:
            assert f"<td>{v.unit}</td>" in page


@pytest.mark.slow
def test_build_writes_the_three_and_rebuilds_only_what_is_stale(tmp_path):
    paths = build(tmp_path)
    assert sorted(paths) == sorted(NAMES) and all(p.is_file() for p in paths.values())
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no work files left
    stamps = {name: p.stat().st_mtime_ns for name, p in paths.items()}

    assert ensure_built(tmp_path) == paths
    assert {name: p.stat().st_mtime_ns for name, p in paths.items()} == stamps  # up to date: untouched

    os.utime(paths["RigidBody"], (0, 0))  # older than every source
    paths["Controller"].unlink()
    ensure_built(tmp_path)
    after = {name: p.stat().st_mtime_ns for name, p in paths.items()}
    assert after["Propulsion"] == stamps["Propulsion"]
    assert after["RigidBody"] > 0 and paths["Controller"].is_file()
    assert validate_fmu(str(paths["RigidBody"])) == []


@pytest.mark.slow
def test_a_forced_build_rewrites_with_the_same_guid(tmp_path):
    first = read_model_description(build(tmp_path)["Propulsion"]).guid
    second = read_model_description(build(tmp_path, force=True)["Propulsion"]).guid
    assert first == second
