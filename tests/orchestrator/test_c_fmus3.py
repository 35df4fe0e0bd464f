"""The C FMI 3.0 FMUs of tests/support/c_fmus3.py alone: valid FMUs (fmpy), their analytic answers
under fmpy.simulate_fmu, and their FMI 3.0 skeleton driven call by call, so that the master's FMI
3.0 tests (test_fmi3.py) can trust them."""

from __future__ import annotations

import dataclasses

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from tests.support import c_fmus, c_fmus3
from tests.support.fmus_host import unpacked
from tests.support.fmus_host3 import DISCARD, ERROR, OK, Instance3

BUILDERS = {"Terminator3": c_fmus3.build_terminator3, "Types3": c_fmus3.build_types3,
            "Motors3": c_fmus3.build_motors3}  # fmt: skip
MODELS = {model.identifier: model for model in (c_fmus3.TERMINATOR3, c_fmus3.TYPES3, c_fmus3.MOTORS3)}
START = c_fmus3.TYPES3_START
T_END, U = c_fmus3.TERMINATOR_T_END, c_fmus3.TERMINATOR_U


@pytest.fixture(scope="module")
def fmus():
    return {name: build() for name, build in BUILDERS.items()}


def started(fmu, name="instance", early_return=False, **values) -> Instance3:
    host = Instance3(fmu, name, early_return)
    host.initialize(0.0, **values)
    return host


@pytest.mark.parametrize("name", BUILDERS)
def test_fmpy_validation_finds_no_problem(fmus, name):
    assert validate_fmu(str(fmus[name])) == []
    fmpy.read_model_description(str(fmus[name]), validate=True, validate_model_structure=True)


@pytest.mark.parametrize("name", BUILDERS)
def test_model_description_declares_the_tables_types_units_shapes_and_dependencies(fmus, name):
    md, model = fmpy.read_model_description(str(fmus[name])), MODELS[name]
    assert md.fmiVersion == "3.0" and md.coSimulation.maxOutputDerivativeOrder == model.derivative_order
    assert [(v.name, v.valueReference, v.type, v.unit, v.shape) for v in md.modelVariables] == [
        (v.name, k, v.type, v.unit, v.shape) for k, v in enumerate(model.variables)
    ]
    assert [v.name for v in md.modelVariables if v.causality == "independent"] == ["time"]
    for part, attribute in ((md.outputs, "depends"), (md.initialUnknowns, "initial_depends")):
        got = {u.variable.name: sorted(d.name for d in u.dependencies) for u in part}
        outputs = (v for v in model.variables if v.causality == "output")
        assert got == {v.name: sorted(getattr(v, attribute)) for v in outputs}


def test_types3_outputs_follow_their_inputs_under_simulate_fmu(fmus):
    result = fmpy.simulate_fmu(str(fmus["Types3"]))
    t, steps = result["time"], np.arange(len(result))
    assert np.array_equal(result["steps"], steps)
    assert np.array_equal(result["f32_out"], np.float32(START["f32_in"]) + t.astype(np.float32))
    assert np.array_equal(result["f64_out"], START["gain"] * t + START["f64_in"])
    for prefix, kind in (
        ("i8", np.int8),
        ("u8", np.uint8),
        ("i16", np.int16),
        ("u16", np.uint16),
        ("i32", np.int32),
        ("u32", np.uint32),
        ("i64", np.int64),
        ("u64", np.uint64),
    ):
        expected = kind(START[f"{prefix}_in"]) ^ steps.astype(kind)
        assert np.array_equal(result[f"{prefix}_out"], expected), prefix
    assert np.array_equal(result["b_out"], START["b_in"] != (steps % 2 == 1))
    assert np.array_equal(result["e_out"], (START["e_in"] - 1 + steps) % 3 + 1)
    assert np.array_equal(result["a_out"], np.outer(t, [1.0, 2.0, 3.0]))
    assert np.array_equal(result["m_out"], np.multiply.outer(steps, [[1, -1], [2, -2]]))


def test_types3_strings_and_binaries_by_hand(fmus):
    host = started(fmus["Types3"], s_in="ab", x_in=bytes.fromhex("0102"))
    assert host.get("s_out") == ["ab 0"]
    assert host.fmu.getBinary([host.variables["x_out"].valueReference]) == [bytes.fromhex("010200")]
    host.step(0.1)
    host.step(0.1)
    assert host.get("s_out") == ["ab 2"]
    assert host.fmu.getBinary([host.variables["x_out"].valueReference]) == [bytes.fromhex("010202")]
    host.free()


def test_terminator3_ends_at_t_end_as_its_ending_says(fmus):
    by_spec = started(fmus["Terminator3"])  # 1: terminateSimulation, no early return (not allowed)
    assert [by_spec.step(0.1)[:2] for _ in range(3)] == [(OK, False)] * 3
    assert by_spec.step(0.1) == (OK, True, False, pytest.approx(0.4))
    assert by_spec.get("y", "t_out") == [pytest.approx(U * T_END), pytest.approx(0.4)]  # y' = u up to t_end
    early = started(fmus["Terminator3"], early_return=True)
    for _ in range(3):
        early.step(0.1)
    assert early.step(0.1) == (OK, True, True, pytest.approx(T_END))
    assert early.get("t_out") == [pytest.approx(T_END)]
    discard = started(fmus["Terminator3"], ending=2)
    for _ in range(3):
        discard.step(0.1)
    assert discard.step(0.1) == (DISCARD, True, False, pytest.approx(T_END))
    assert "ended the simulation at t = 0.35" in discard.messages[-1][2]
    unruly = started(fmus["Terminator3"], ending=3)
    for _ in range(3):
        unruly.step(0.1)
    assert unruly.step(0.1) == (OK, False, True, pytest.approx(T_END))  # early, though not allowed
    for host in (by_spec, early, discard):
        assert host.step(0.1)[0] == ERROR and "not allowed in state" in host.errors()[-1]
        host.free()
    unruly.free()


def test_terminator3_alone_under_simulate_fmu_records_the_step_that_ends_it(fmus):
    result = fmpy.simulate_fmu(str(fmus["Terminator3"]))
    assert result["time"][-1] == pytest.approx(0.4) and result["y"][-1] == pytest.approx(U * T_END)


def test_motors3_gives_the_rotor_speeds_derivatives_of_the_voltages_set_last(fmus):
    host = started(fmus["Motors3"], w1_0=100.0, w2_0=50.0)
    host.set(V1=1.0, V2=20.0, V3=-1.0, V4=6.0)  # V2 and V3 clamped to [0, 12] V
    w = ["w1", "w2", "w3", "w4"]
    vr = [host.variables[name].valueReference for name in w]
    k, a = c_fmus.MOTOR_K, c_fmus.MOTOR_A
    assert host.fmu.getOutputDerivatives(vr, [1] * 4) == [-a * 100.0 + k, -a * 50.0 + 12 * k, 0.0, 6 * k]
    host.step(0.001)
    speeds = host.get(*w)
    assert host.fmu.getOutputDerivatives(vr[:1], [1]) == [-a * speeds[0] + k * 1.0]
    host.free()


def test_output_derivatives_are_refused_where_not_declared_or_asked_wrong(fmus):
    motors = started(fmus["Motors3"])
    w1, v1 = motors.variables["w1"].valueReference, motors.variables["V1"].valueReference
    for refs, order, said in (([w1], 2, "order 2 of w1 is not 1 .. 1"), ([v1], 1, "V1 is not an output")):
        with pytest.raises(FMICallException):
            motors.fmu.getOutputDerivatives(refs, [order])
        assert motors.errors()[-1] == f"fmi3GetOutputDerivatives: {said}"
    motors.free()
    types = started(fmus["Types3"])  # maxOutputDerivativeOrder 0
    with pytest.raises(FMICallException):
        types.fmu.getOutputDerivatives([types.variables["f64_out"].valueReference], [1])
    assert types.errors()[-1] == "fmi3GetOutputDerivatives: not supported by Types3"
    types.free()


def test_a_changed_table_is_another_build(fmus):
    model = c_fmus3.TERMINATOR3
    t_end = dataclasses.replace(model.variables[5], start=0.25)
    changed = (*model.variables[:5], t_end, model.variables[6])
    fmu = c_fmus3.c_fmus.build(dataclasses.replace(model, variables=changed), None,
                               c_fmus3.FMI3)  # fmt: skip
    assert fmu != fmus["Terminator3"] and fmpy.simulate_fmu(str(fmu))["y"][-1] == pytest.approx(0.5)


# ----------------------------------------------------------------- the skeleton refuses, call by call
def test_wrong_types_counts_and_references_are_refused_with_a_message(fmus):
    host = started(fmus["Types3"])
    vr = {name: v.valueReference for name, v in host.variables.items()}
    dll, c = host.fmu.dll, host.fmu.component
    values = (fmpy.fmi3.fmi3Int32 * 1)()
    refs = (fmpy.fmi3.fmi3ValueReference * 1)(vr["f64_out"])
    assert dll.fmi3GetInt32(c, refs, 1, values, 1) == ERROR
    said = f"fmi3GetInt32: value reference {vr['f64_out']} is not a Int32 variable of Types3"
    assert host.errors()[-1] == said
    floats = (fmpy.fmi3.fmi3Float64 * 2)()
    arrays = (fmpy.fmi3.fmi3ValueReference * 1)(vr["a_out"])
    assert dll.fmi3GetFloat64(c, arrays, 1, floats, 2) == ERROR
    assert host.errors()[-1] == "fmi3GetFloat64: nValues is 2, the variables have 3 values"
    missing = (fmpy.fmi3.fmi3ValueReference * 1)(999)
    assert dll.fmi3GetFloat64(c, missing, 1, floats, 1) == ERROR
    host.free()


def test_bad_values_are_refused_atomically(fmus):
    host = started(fmus["Types3"])
    e, f = host.variables["e_in"].valueReference, host.variables["f64_in"].valueReference
    with pytest.raises(FMICallException):
        host.fmu.setInt64([e], [4])  # Mode has 3 items
    assert host.errors()[-1] == "fmi3SetInt64: e_in = 4 is outside [1, 3]"
    with pytest.raises(FMICallException):
        host.fmu.setFloat64([f, f], [1.0, float("nan")])
    assert host.get("f64_in") == [START["f64_in"]]  # the good value before the bad one was not stored
    with pytest.raises(FMICallException):
        host.fmu.setString([host.variables["s_in"].valueReference], ["x" * 200])
    with pytest.raises(FMICallException):
        host.fmu.setFloat64([host.variables["time"].valueReference], [1.0])
    assert "time is not an input or a parameter" in host.errors()[-1]
    host.free()


def test_calls_out_of_order_bad_steps_and_tokens_are_refused(fmus):
    host = Instance3(fmus["Types3"])
    assert host.step(0.1)[0] == ERROR and "not allowed in state Instantiated" in host.errors()[-1]
    host.initialize(0.0)
    assert host.step(0.1, t=0.5)[0] == ERROR and "is not the FMU's time 0" in host.errors()[-1]
    assert host.step(-0.1)[0] == ERROR and "not a finite number > 0" in host.errors()[-1]
    host.fmu.setFloat64([host.variables["gain"].valueReference], [2.0])  # tunable: allowed in step mode
    host.fmu.setInt32([host.variables["i32_in"].valueReference], [1])
    with pytest.raises(FMICallException):
        host.fmu.enterEventMode()
    assert host.errors()[-1] == "fmi3EnterEventMode: not supported by Types3"
    host.free()
    folder = unpacked(fmus["Types3"])[1]
    wrong = fmpy.fmi3.FMU3Slave(guid="{x}", unzipDirectory=folder, modelIdentifier="Types3", instanceName="w")
    with pytest.raises(Exception, match="Failed to instantiate"):
        wrong.instantiate()


def test_a_restored_state_steps_on_as_before(fmus):
    host = started(fmus["Types3"])
    host.step(0.1)
    state = host.fmu.getFMUState()
    host.step(0.1)
    after = host.get("steps", "a_out", "s_out")
    host.step(0.1)
    host.fmu.setFMUState(state)
    host.time = 0.1
    host.step(0.1)
    assert host.get("steps", "a_out", "s_out") == after
    host.fmu.freeFMUState(state)
    host.free()
