"""ControllerNative, the C twin of Controller.fmu (quadcosim/fmus/native/controller.c): every
output and output derivative against the Python slave (components.controller) per step on random
inputs, rates and parameters (the tunable ones changed while stepping too), and its refusals."""

from __future__ import annotations

import itertools
import math

import pytest
from fmpy.fmi1 import FMICallException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadcosim.components.parameters import GAIN_FIELDS, load_parameters
from quadcosim.fmus.interface.controller import INPUTS
from quadcosim.fmus.native.build import build_native
from quadcosim.fmus.slaves.controller import Controller
from tests.support.twins import NativeFmu, PythonSlave, differences, refuses_as_python

PARAMS = load_parameters()
INPUT_NAMES = tuple(name for name, *_ in INPUTS)
OUTPUTS = ("V1", "V2", "V3", "V4", "U1", "U2", "U3", "U4")


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_native(tmp_path_factory.mktemp("native"), "ControllerNative")


OFFSET = st.one_of(st.just(0.0), st.floats(-3.0, 3.0))
TUNABLE = st.fixed_dictionaries({
    **{name: st.floats(-3.0 * abs(getattr(PARAMS, name)), 3.0 * abs(getattr(PARAMS, name)))
       for name in GAIN_FIELDS},
    "U4_trim": st.floats(0.0, 40.0),
    **{f"U{i}_ff": OFFSET for i in range(1, 5)},
    "V_max": st.floats(0.0, 15.0),
    "phase_cmd": st.one_of(st.just(0), st.integers(1, 8)),
})  # fmt: skip
PARAMETERS = st.builds(lambda tunable, unit: {**tunable, "angle_unit": unit}, TUNABLE,
                       st.sampled_from(("deg", "rad")))
INPUT_VALUES = st.tuples(*[st.floats(-1.5, 1.5)] * 3, *[st.floats(-6.0, 6.0)] * 3, *[OFFSET] * 3)
RATES = st.one_of(st.none(), st.tuples(*[st.one_of(st.just(0.0), st.floats(-20.0, 20.0))] * 9))
STEP = st.tuples(INPUT_VALUES, RATES, st.sampled_from((1e-4, 1e-3, 0.01)),
                 st.one_of(st.just({}), TUNABLE))  # fmt: skip


def compare(python, native, where: str) -> None:
    problems = differences([*OUTPUTS, "phase"], python.get(*OUTPUTS, "phase"), native.get(*OUTPUTS, "phase"))
    problems += differences([f"der({n})" for n in OUTPUTS], python.derivatives(*OUTPUTS),
                            native.derivatives(*OUTPUTS))
    assert not problems, (where, problems)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=PARAMETERS, inputs=INPUT_VALUES, steps=st.lists(STEP, min_size=1, max_size=6))
def test_every_output_and_derivative_is_the_python_slaves_bit_for_bit(fmu, values, inputs, steps):
    start = {**values, **dict(zip(INPUT_NAMES, inputs))}
    python, native = PythonSlave(Controller, **start), NativeFmu(fmu, **start)
    try:
        compare(python, native, "after initialization")
        for k, (inputs, rates, h, tuned) in enumerate(steps):
            for twin in (python, native):
                twin.set(**dict(zip(INPUT_NAMES, inputs)), **tuned)
                if rates is not None:
                    twin.set_rates(**dict(zip(INPUT_NAMES, rates)))
            compare(python, native, f"before step {k}")
            python.step(h)
            native.step(h)
            compare(python, native, f"after step {k}")
    finally:
        native.free()


REFUSALS = {  # values set, and the rule each breaks (the interface table's, as the pythonfmu block's)
    "V_max": (-1.0, "must be >= 0"),
    "phase_cmd": (9, "must be in 0..8"),
    "angle_unit": ("grad", "must be one of deg, rad"),
    "Kp1": (math.inf, "must be finite"),
    "phi": (math.nan, "must be finite"),
}


@pytest.mark.parametrize("name", REFUSALS)
def test_a_refused_value_names_the_variable_and_the_python_rule_and_changes_nothing(fmu, name):
    refuses_as_python(Controller, fmu, name, *REFUSALS[name], (*OUTPUTS, "phase"))


def test_tunable_parameters_change_the_outputs_at_once_and_fixed_ones_are_refused(fmu):
    native = NativeFmu(fmu, phi=0.1)
    try:
        native.step(0.001)
        U1 = native.get("U1")[0]
        native.set(Kp1=2.0 * PARAMS.Kp1)
        assert native.get("U1")[0] == pytest.approx(2.0 * U1)  # feedthrough: no step needed
        with pytest.raises(FMICallException):
            native.set(angle_unit="rad")
        assert any("angle_unit is a fixed parameter" in m for _, _, m in native.messages)
    finally:
        native.free()


def test_the_phase_follows_the_python_precedence_for_every_combination_of_references_and_offsets(fmu):
    names = ("theta_ref", "phi_ref", "U4_ff", "U2_ff", "U1_ff", "U3_ff", "psi_ref")
    python, native = PythonSlave(Controller), NativeFmu(fmu)
    try:
        for combination in itertools.product((0.0, 0.25, -0.5), repeat=len(names)):
            values = dict(zip(names, combination))
            python.set(**values)
            native.set(**values)
            assert native.get("phase") == python.get("phase"), values
    finally:
        native.free()
