"""The FMI 3.0 native twins against their FMI 2.0 twins: the same core and physics behind another
API (quadcosim/fmus/native/fmi3.c), so every output and output derivative is the same bit for bit
on random parameters, initial states and inputs, and so is the closed loop of the three over the
hover recovery. Besides: the capabilities and errors of FMI 3.0, fmpy's validation, `fmutool
-check`, each FMU's sources/ compiled alone from its buildDescription.xml, and valgrind over their
whole lives."""

from __future__ import annotations

import math
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadcosim
from quadcosim.components.parameters import load_parameters
from quadcosim.fmus.interface.checks import non_negative, positive
from quadcosim.fmus.native.build import MODELS, build_all, variables
from tests.support.fmus_host import Instance
from tests.support.fmus_host3 import ERROR, OK, Instance3
from tests.support.twins import NativeFmu, differences, valgrind_native_host

PARAMS = load_parameters()
TABLES = {name: variables(PARAMS, model) for name, model in MODELS.items()}
#: The size of each model's inputs (V [V], w [rad/s], angles [rad] and rates [rad/s]).
INPUT_SCALE = {"PropulsionNative": 15.0, "RigidBodyNative": 800.0, "ControllerNative": 3.0}
INSTANCES = {"controller": "ControllerNative", "propulsion": "PropulsionNative", "body": "RigidBodyNative"}


@pytest.fixture(scope="module")
def fmi2(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("fmi2"))


@pytest.fixture(scope="module")
def fmi3(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("fmi3"), fmi=3)


def _value(variable, scale: float):
    """Random values `variable` may take: its check's, around its start for a parameter."""
    check, start = variable.check, variable.start
    if variable.type == "Boolean":
        return st.booleans()
    if variable.type == "String":
        return st.sampled_from(check.choices)
    if variable.type == "Integer":
        return st.integers(max(check.low, -1000), min(check.high, 1000)) if check else st.just(start)
    if variable.causality == "input":
        return st.floats(-0.2 * scale, scale)
    if check is positive:
        return st.floats(0.5 * start, 1.5 * start)
    if check is non_negative:
        return st.floats(0.0, 1.5 * max(start, 1.0))
    return st.floats(start - 0.5 * max(abs(start), 1.0), start + 0.5 * max(abs(start), 1.0))


ANY = ("fixed", "tunable", "continuous", "discrete")
CHANGING = ("tunable", "continuous", "discrete")  # what may be set after initialization


#: Rows whose values must increase along the row (the propulsion's operating speeds).
ORDERED = ("speed{j}",)


def _ordered(name: str, values: dict) -> dict:
    """`values` with those of each ORDERED row sorted (drawn apart, most would not fit together)."""
    for row in ORDERED:
        names = [v.name for v in TABLES[name] if v.row.name == row and v.name in values]
        values.update(zip(names, sorted(values[n] for n in names)))
    return values


def _values(name: str, causalities: tuple[str, ...], variabilities=ANY):
    """Random values of the variables of model `name` of these causalities and variabilities."""
    drawn = st.fixed_dictionaries({
        v.name: _value(v, INPUT_SCALE[name]) for v in TABLES[name]
        if v.causality in causalities and v.variability in variabilities})  # fmt: skip
    return drawn.map(lambda values: _ordered(name, values))


def _outputs(name: str) -> tuple[list[str], list[str]]:
    """The outputs of model `name`, and those with derivatives."""
    outputs = [v for v in TABLES[name] if v.causality == "output"]
    return [v.name for v in outputs], [v.name for v in outputs if v.derivative_order > 0]


def _compare(name: str, two: NativeFmu, three: Instance3, where: str) -> None:
    outputs, differentiated = _outputs(name)
    problems = differences(outputs, two.get(*outputs), three.get(*outputs))
    refs = [three.variables[n].valueReference for n in differentiated]
    problems += differences([f"der({n})" for n in differentiated], two.derivatives(*differentiated),
                            list(three.fmu.getOutputDerivatives(refs, [1] * len(refs))))
    assert not problems, (where, problems)


def two_refusal(fmu: Path, start: dict) -> str:
    """Why the FMI 2.0 twin refuses to initialize with `start` (its message without the function)."""
    two = Instance(fmu)
    try:
        with pytest.raises(FMICallException):
            two.initialize(**start)
        return [m for status, _, m in two.messages if status == ERROR][-1].split(": ", 1)[1]
    finally:
        two.fmu.freeInstance()


@pytest.mark.parametrize("name", MODELS)
def test_every_output_and_derivative_is_the_fmi2_twins_bit_for_bit(fmi2, fmi3, name):
    @settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(start=_values(name, ("parameter", "input")),
           steps=st.lists(st.tuples(_values(name, ("input", "parameter"), CHANGING),
                                    st.sampled_from((1e-4, 1e-3, 0.01))), min_size=1, max_size=5))
    def run(start, steps):
        three = Instance3(fmi3[name])
        try:
            two = NativeFmu(fmi2[name], **start)
        except FMICallException:  # values that do not fit together: refused alike
            with pytest.raises(FMICallException):
                three.initialize(**start)
            assert three.errors()[-1].split(": ", 1)[1] == two_refusal(fmi2[name], start)
            three.fmu.freeInstance()
            return
        try:
            three.initialize(**start)
            _compare(name, two, three, "after initialization")
            for k, (values, h) in enumerate(steps):
                two.set(**values)
                three.set(**values)
                _compare(name, two, three, f"before step {k}")
                two.step(h)
                assert three.step(h)[0] == OK, three.errors()
                _compare(name, two, three, f"after step {k}")
        finally:
            two.free()
            three.free()

    run()


@pytest.mark.parametrize("name", MODELS)
def test_the_description_has_the_fmi2_twins_variables_units_starts_and_capabilities(fmi2, fmi3, name):
    two, three = (fmpy.read_model_description(str(paths[name])) for paths in (fmi2, fmi3))
    assert three.fmiVersion == "3.0" and three.guid != two.guid
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    ours = {v.name: v for v in three.modelVariables}
    assert ours.pop("time").causality == "independent"
    assert sorted(ours) == sorted(v.name for v in two.modelVariables)
    for v in two.modelVariables:
        mine = ours[v.name]
        assert (mine.type, mine.causality, mine.variability, mine.unit, mine.valueReference) == (
            types[v.type], v.causality, v.variability, v.unit, v.valueReference), v.name
        assert mine.start == v.start or float(mine.start) == float(v.start), v.name
    cs2, cs3 = two.coSimulation, three.coSimulation
    capabilities = ("canGetAndSetFMUstate", "canSerializeFMUstate", "maxOutputDerivativeOrder",
                    "canHandleVariableCommunicationStepSize")  # fmpy's names for both versions
    assert [getattr(cs3, c) for c in capabilities] == [getattr(cs2, c) for c in capabilities]
    assert [getattr(cs3, c) for c in capabilities] == [True, True, 1, True]
    for unknowns in ("outputs", "initialUnknowns"):
        assert ({u.variable.name: sorted(d.name for d in u.dependencies) for u in getattr(three, unknowns)}
                == {u.variable.name: sorted(d.name for d in u.dependencies) for u in getattr(two, unknowns)})


@pytest.mark.slow
def test_the_fmi3_native_loop_is_the_fmi2_native_loop_over_the_hover_recovery(fmi2, fmi3):
    two = quadcosim.run("hover-recovery", replace={i: fmi2[n] for i, n in INSTANCES.items()})
    three = quadcosim.run("hover-recovery", replace={i: fmi3[n] for i, n in INSTANCES.items()})
    assert two.complete and three.complete, three.error
    assert list(three.columns) == list(two.columns) and three.time.tobytes() == two.time.tobytes()
    for column, a in two.columns.items():
        assert a.tobytes() == three.columns[column].tobytes(), column


def test_the_state_round_trips_through_get_set_and_serialization(fmi3):
    fmu = Instance3(fmi3["RigidBodyNative"])
    try:
        fmu.initialize(w1=420.0, w2=380.0, w3=410.0, w4=395.0, phi0=0.3)
        fmu.step(0.01)
        state = fmu.fmu.getFMUState()
        saved = fmu.fmu.serializeFMUState(state)
        fmu.fmu.freeFMUState(state)
        fmu.step(0.01)
        expected = fmu.get("x", "phi", "vz")
        restored = fmu.fmu.deserializeFMUState(saved)
        fmu.fmu.setFMUState(restored)
        fmu.fmu.freeFMUState(restored)
        fmu.time = 0.01
        fmu.step(0.01)
        assert fmu.get("x", "phi", "vz") == expected
        assert fmu.get("time", "x") == [0.02, expected[0]]  # the independent variable reads the clock
        other = bytes([saved[0] ^ 0xFF]) + bytes(saved[1:])  # the tag of another build: refused
        with pytest.raises(FMICallException):
            fmu.fmu.deserializeFMUState(other)
        assert any("fmi3DeserializeFMUState: not a state of this FMU" in m for m in fmu.errors())
    finally:
        fmu.free()


@pytest.mark.parametrize(("name", "values", "message"), [
    ("RigidBodyNative", {"m": 0.0}, "fmi3SetFloat64: m = 0: must be > 0"),
    ("RigidBodyNative", {"phi0": math.nan}, "fmi3SetFloat64: phi0 = nan: must be finite"),
    ("ControllerNative", {"angle_unit": "grad"},
     'fmi3SetString: angle_unit = "grad": must be one of deg, rad'),
    ("ControllerNative", {"phase_cmd": 9}, "fmi3SetInt32: phase_cmd = 9: must be in 0..8"),
])  # fmt: skip
def test_a_refused_value_is_an_fmi3_error_naming_variable_value_and_rule_and_changes_nothing(
        fmi3, name, values, message):
    fmu = Instance3(fmi3[name])
    try:
        fmu.fmu.enterInitializationMode(startTime=0.0)
        (variable,) = values
        before = fmu.get(variable)
        with pytest.raises(FMICallException):
            fmu.set(**values)
        assert message in fmu.errors(), fmu.errors()
        assert fmu.get(variable) == before
        fmu.fmu.exitInitializationMode()
        assert fmu.step(0.01)[0] == OK
    finally:
        fmu.free()


def test_what_fmi3_offers_and_the_fmu_does_not_is_refused_with_a_message(fmi3):
    fmu = Instance3(fmi3["PropulsionNative"])
    try:
        fmu.initialize()
        assert fmu.fmu.dll.fmi3EnterEventMode(fmu.fmu.component) == ERROR
        assert "fmi3EnterEventMode: not provided (hasEventMode = false)" in fmu.errors()
        assert fmu.step(-0.01)[0] == ERROR
        assert "fmi3DoStep: communicationStepSize = -0.01 s must be > 0" in fmu.errors()
        refs = [fmu.variables["V1"].valueReference]
        with pytest.raises(FMICallException):
            fmu.fmu.getOutputDerivatives(refs, [1])
        assert any("V1 has no derivatives here" in m for m in fmu.errors())
    finally:
        fmu.free()


@pytest.mark.parametrize("name", MODELS)
def test_fmu_validates(fmi3, name):
    assert validate_fmu(str(fmi3[name])) == []


@pytest.mark.peers
@pytest.mark.skipif(shutil.which("fmutool") is None, reason="fmutool not installed")
@pytest.mark.parametrize("name", MODELS)
def test_fmutool_check_passes(fmi3, name):
    result = subprocess.run(["fmutool", "-input", str(fmi3[name]), "-check"], capture_output=True, text=True)
    log = result.stdout + result.stderr
    assert result.returncode == 0 and "No semantic error against the FMI-3" in log and "ERROR" not in log, log


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
@pytest.mark.parametrize("name", MODELS)
def test_the_sources_alone_compile_from_their_build_description_and_run_as_the_binary(fmi3, name, tmp_path):
    unzipped = Path(fmpy.extract(str(fmi3[name]), unzipdir=str(tmp_path / "from-sources")))
    sources = unzipped / "sources"
    configuration = ET.parse(sources / "buildDescription.xml").getroot().find("BuildConfiguration")
    assert configuration.get("modelIdentifier") == name
    files = configuration.find("SourceFileSet")
    assert files.get("language") == "C99"
    listed = [f.get("name") for f in files.iterfind("SourceFile")]
    assert listed == ["core.c", "fmi3.c", MODELS[name].c_source.name]
    library = unzipped / "binaries" / fmpy.platform_tuple / f"{name}{fmpy.sharedLibraryExtension}"
    library.unlink()
    libraries = [f"-l{library.get('name')}" for library in configuration.iterfind("Library")]
    command = ["gcc", "-Wall", "-Werror", "-std=c99", *files.get("compilerOptions").split(), "-shared",
               "-fPIC", "-o", str(library), *listed, *libraries]
    done = subprocess.run(command, capture_output=True, text=True, cwd=sources)
    assert done.returncode == 0 and not done.stderr, done.stderr
    shipped = fmpy.simulate_fmu(str(fmi3[name]), stop_time=0.5, output_interval=0.01)
    compiled = fmpy.simulate_fmu(str(unzipped), stop_time=0.5, output_interval=0.01)
    assert shipped.dtype.names == compiled.dtype.names and len(shipped) == 51
    for column in shipped.dtype.names:
        assert shipped[column].tobytes() == compiled[column].tobytes(), column


@pytest.mark.slow
@pytest.mark.peers
@pytest.mark.skipif(not (shutil.which("valgrind") and shutil.which("gcc")), reason="needs valgrind, gcc")
def test_valgrind_finds_no_error_over_whole_lives_several_times_in_one_process(fmi3, tmp_path):
    """tests/support/native_host3.c: instantiate, a refused value, steps, a state saved, restored,
    serialized, deserialized and freed, free, dlclose; three rounds of the three FMUs."""
    valgrind_native_host("native_host3.c", fmi3, fmpy.platform_tuple, tmp_path)
