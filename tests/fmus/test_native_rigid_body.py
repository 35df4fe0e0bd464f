"""RigidBodyNative, the C twin of RigidBody.fmu (quadcosim/fmus/native/rigid_body.c): every
output and output derivative against the Python slave (components.rigid_body) per step on random
states, inputs, rates and parameters, its refusals, its state, and the hover recovery with it in
place of the pythonfmu body (its description against the pythonfmu block's: test_native_loop.py)."""

from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadcosim
from quadcosim.components.parameters import load_parameters
from quadcosim.fmus.native.build import build_native
from quadcosim.fmus.slaves.rigid_body import RigidBody
from tests.support.twins import NativeFmu, PythonSlave, differences, refuses_as_python

PARAMS = load_parameters()
W = ("w1", "w2", "w3", "w4")
OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r",
           "phi_dot", "theta_dot", "psi_dot", "gyro_torque")  # fmt: skip


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_native(tmp_path_factory.mktemp("native"), "RigidBodyNative")


def _scaled(name: str, low: float = 0.5, high: float = 2.0):
    base = getattr(PARAMS, name)
    return st.floats(low * base, high * base)


PARAMETERS = st.fixed_dictionaries({
    **{name: _scaled(name) for name in ("m", "l", "b", "d", "Ix", "Iy", "Iz")},
    **{name: st.one_of(st.just(0.0), _scaled(name)) for name in ("Jr", "t_ad", "r_ad")},
    "g": st.floats(0.1, 20.0),
    "max_substep": st.sampled_from((1e-4, 3e-4, 1e-3, 2.5e-3)),
    "rotor_reaction": st.booleans(),
    "ground": st.booleans(),
    **{name: st.floats(-5.0, 5.0) for name in ("x0", "y0", "vx0", "vy0", "vz0", "p0", "q0", "r0")},
    "z0": st.floats(-0.5, 5.0),
    "phi0": st.floats(-math.pi, math.pi),
    "theta0": st.one_of(st.floats(-1.6, 1.6), st.sampled_from((math.pi / 2, -math.pi / 2))),
    "psi0": st.floats(-20.0, 20.0),  # psi unwraps near it
})  # fmt: skip
SPEED = st.one_of(st.floats(0.0, 800.0), st.just(0.0), st.floats(-50.0, 0.0))
STEP = st.tuples(
    st.tuples(SPEED, SPEED, SPEED, SPEED),
    st.one_of(st.none(), st.tuples(*[st.floats(-3000.0, 3000.0)] * 4)),  # rates: ramps, some to 0
    st.sampled_from((1e-4, 1e-3, 2.3e-3, 0.01, 0.05)),
)


#: The values computed with hypot (Python's differs from the C library's in the last bit): 1e-12
#: relative; every other value bit for bit.
HYPOT = ("gyro_torque", "der(gyro_torque)")


def compare(python, native, where: str) -> None:
    problems = differences(OUTPUTS, python.get(*OUTPUTS), native.get(*OUTPUTS), HYPOT)
    problems += differences([f"der({n})" for n in OUTPUTS], python.derivatives(*OUTPUTS),
                            native.derivatives(*OUTPUTS), HYPOT)
    assert not problems, (where, problems)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=PARAMETERS, w0=st.tuples(SPEED, SPEED, SPEED, SPEED),
       steps=st.lists(STEP, min_size=1, max_size=6))
def test_every_output_and_derivative_is_the_python_slaves_bit_for_bit(fmu, values, w0, steps):
    start = {**values, **dict(zip(W, w0))}
    python, native = PythonSlave(RigidBody, **start), NativeFmu(fmu, **start)
    try:
        compare(python, native, "after initialization")
        for k, (w, rates, h) in enumerate(steps):
            for twin in (python, native):
                twin.set(**dict(zip(W, w)))
                if rates is not None:
                    twin.set_rates(**dict(zip(W, rates)))
            compare(python, native, f"before step {k}")
            python.step(h)
            native.step(h)
            compare(python, native, f"after step {k}")
    finally:
        native.free()


REFUSALS = {  # values set at initialization, and the rule each breaks
    "m": (0.0, "must be > 0"),
    "Ix": (-1.0, "must be > 0"),
    "Jr": (-1e-6, "must be >= 0"),
    "r_ad": (-1.0, "must be >= 0"),
    "max_substep": (0.0, "must be > 0"),
    "w1": (math.nan, "must be finite"),
    "z0": (math.inf, "must be finite"),
}


@pytest.mark.parametrize("name", REFUSALS)
def test_a_refused_value_names_the_variable_and_the_python_rule_and_changes_nothing(fmu, name):
    refuses_as_python(RigidBody, fmu, name, *REFUSALS[name], OUTPUTS, w1=400.0)


def test_fixed_parameters_and_outputs_cannot_be_set_while_stepping(fmu):
    native = NativeFmu(fmu)
    try:
        native.step(0.001)
        for values, fragment in ((dict(m=1.2), "m is a fixed parameter"),
                                 (dict(ground=True), "ground is a fixed"), (dict(x=1.0), "x is an output")):
            with pytest.raises(FMICallException):
                native.set(**values)
            assert any(fragment in m for _, _, m in native.messages), (fragment, native.messages)
    finally:
        native.free()


def test_state_round_trip_and_serialization_repeat_the_steps_bit_for_bit(fmu):
    native = NativeFmu(fmu, z0=1.0, phi0=0.3, theta0=-0.2, psi0=3.0, r0=2.0)
    try:
        native.set(w1=420.0, w2=380.0, w3=410.0, w4=395.0)
        native.set_rates(w1=100.0, w3=-50.0)
        native.step(0.01)
        state = native.fmu.getFMUstate()
        serialized = native.fmu.serializeFMUstate(state)
        time = native.time

        def run():
            out = []
            for _ in range(20):
                native.step(0.01)
                out.append(native.get(*OUTPUTS) + native.derivatives(*OUTPUTS))
            return out

        first = run()
        native.fmu.setFMUstate(state)
        native.time = time
        assert run() == first
        native.fmu.setFMUstate(native.fmu.deSerializeFMUstate(serialized))
        native.time = time
        assert run() == first
        native.fmu.freeFMUstate(state)
    finally:
        native.free()


def test_hover_recovery_with_the_native_body_is_the_pythonfmu_loop(fmu):
    """Test 6 over its 10 s with RigidBodyNative in place of the body: within 1e-10 (bit for bit
    where the arithmetic is the same, which it is)."""
    reference = quadcosim.run("hover-recovery")
    native = quadcosim.run("hover-recovery", replace={"body": fmu})
    assert native.complete and reference.complete
    assert list(native.columns) == list(reference.columns) and len(reference.time) == 10001
    for column in reference.columns:
        a, b = reference[column], native[column]
        assert abs(a - b).max() <= 1e-10 * max(1.0, abs(a).max()), column
        if not column.endswith("gyro_torque"):  # hypot: see HYPOT
            assert a.tobytes() == b.tobytes(), column
