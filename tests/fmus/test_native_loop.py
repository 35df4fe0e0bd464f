"""The three native twins together: the closed loop of PropulsionNative, RigidBodyNative and
ControllerNative against the pythonfmu loop over every scenario of quadcosim/quadrotor/scenarios/,
and their descriptions against the pythonfmu blocks'."""

from __future__ import annotations

from pathlib import Path

import fmpy
import pytest

import quadcosim
from quadcosim.fmus.build import ensure_built
from quadcosim.fmus.native.build import build_all
from quadcosim.quadrotor.system import SYSTEM_FILE

SCENARIO_FOLDER = Path(quadcosim.__file__).parent / "quadrotor" / "scenarios"
SCENARIOS = sorted(p.stem for p in SCENARIO_FOLDER.glob("*.toml"))
TWINS = {"Controller": "ControllerNative", "Propulsion": "PropulsionNative", "RigidBody": "RigidBodyNative"}
INSTANCES = {"controller": "ControllerNative", "propulsion": "PropulsionNative", "body": "RigidBodyNative"}
#: 1e-10 over a run (the target of issue 25); every column is bit for bit but the gyroscopic
#: torque, computed with hypot (Python's math.hypot is not the C library's).
TOLERANCE = 1e-10


@pytest.fixture(scope="module")
def natives(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("natives"))


@pytest.mark.parametrize("python_name", TWINS)
def test_each_description_declares_the_pythonfmu_blocks_variables_and_capabilities(natives, python_name):
    native = fmpy.read_model_description(str(natives[TWINS[python_name]]))
    python = fmpy.read_model_description(str(ensure_built()[python_name]))
    ours, theirs = ({v.name: v for v in md.modelVariables} for md in (native, python))
    assert sorted(ours) == sorted(theirs)
    for name, v in theirs.items():
        mine = ours[name]
        assert (mine.type, mine.causality, mine.variability, mine.unit) == (
            v.type, v.causality, v.variability, v.unit), name
        if v.causality != "output":
            assert mine.start == v.start or float(mine.start) == float(v.start), name
    for capability in ("canGetAndSetFMUstate", "canSerializeFMUstate", "canInterpolateInputs",
                       "maxOutputDerivativeOrder", "canHandleVariableCommunicationStepSize"):
        assert getattr(native.coSimulation, capability) == getattr(python.coSimulation, capability), (
            capability)
    for unknowns in ("outputs", "initialUnknowns"):
        ours, theirs = ({u.variable.name: sorted(d.name for d in u.dependencies)
                         for u in getattr(md, unknowns)} for md in (native, python))
        if python_name == "Propulsion" and unknowns == "initialUnknowns":
            assert all(set(ours[name]) <= set(theirs[name]) for name in theirs)  # exactly those it reads
        else:
            assert ours == theirs, unknowns


@pytest.mark.slow
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_the_all_native_loop_is_the_pythonfmu_loop(natives, scenario):
    reference = quadcosim.run(scenario)
    native = quadcosim.run(scenario, replace={i: natives[n] for i, n in INSTANCES.items()})
    assert reference.complete and native.complete, native.error
    assert list(native.columns) == list(reference.columns)
    assert native.time.tobytes() == reference.time.tobytes()
    for column, a in reference.columns.items():
        b = native.columns[column]
        assert abs(a - b).max() <= TOLERANCE * max(1.0, abs(a).max()), column
        if not column.endswith("gyro_torque"):
            assert a.tobytes() == b.tobytes(), column


def test_a_system_file_names_the_natives_from_the_library(tmp_path):
    """`quadcosim:ControllerNative`, `quadcosim:PropulsionNative`, `quadcosim:RigidBodyNative` in
    a system file: built on first use, the same run as the pythonfmu blocks'."""
    text = SYSTEM_FILE.read_text()
    for python_name, native_name in TWINS.items():
        text = text.replace(f'fmu = "quadcosim:{python_name}"', f'fmu = "quadcosim:{native_name}"')
    assert text.count("Native") == 3
    system = tmp_path / "natives.toml"
    system.write_text(text)
    reference = quadcosim.run("hover-recovery", stop=1.0)
    native = quadcosim.run("hover-recovery", stop=1.0, system=system)
    assert native.complete, native.error
    for column, a in reference.columns.items():
        if not column.endswith("gyro_torque"):
            assert a.tobytes() == native.columns[column].tobytes(), column
