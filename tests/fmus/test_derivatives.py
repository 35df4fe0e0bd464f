"""Input interpolation and output derivatives of the three pythonfmu FMUs (through their shim,
quadcosim/fmus/shim/), driven by fmpy: every step under ramps and every derivative equals components' value
for value; the derivatives are those of the trajectories the FMUs compute (central differences);
rates persist, move the inputs, belong to the state, are cleared by fmi2Reset; bad calls are
refused with a message and change nothing; rates of 0 step as without derivatives, bit for bit."""

from __future__ import annotations

import math
import random
import zipfile

import fmpy
import pytest
from fmpy.fmi1 import FMICallException

from quadcosim.components.parameters import load_parameters
from quadcosim.components.rigid_body import euler_angles, rotor_ramp
from quadcosim.fmus.build import ensure_built
from quadcosim.fmus.interface.controller import CONTROLLER
from quadcosim.fmus.interface.propulsion import PROPULSION
from quadcosim.fmus.interface.rigid_body import RIGID_BODY
from quadcosim.fmus.native.build import build_native
from quadcosim.fmus.shim.toolchain import compilers
from tests.support.fmus_host import OK, Instance

pytestmark = pytest.mark.skipif(not compilers(), reason="no C compiler: the FMUs carry no shim")

PARAMS = load_parameters()
V_NAMES = ("V1", "V2", "V3", "V4")
W_NAMES = ("w1", "w2", "w3", "w4")
BODY_OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r",
                "phi_dot", "theta_dot", "psi_dot", "gyro_torque")  # fmt: skip
CONTROLLER_INPUTS = (
    "phi",
    "theta",
    "psi",
    "phi_dot",
    "theta_dot",
    "psi_dot",
    "phi_ref",
    "theta_ref",
    "psi_ref",
)
CONTROLLER_OUTPUTS = ("V1", "V2", "V3", "V4", "U1", "U2", "U3", "U4")


@pytest.fixture(scope="module")
def fmus():
    return ensure_built()


def set_rates(fmu: Instance, **rates) -> None:
    fmu.fmu.setRealInputDerivatives([fmu.variables[n].valueReference for n in rates], [1] * len(rates),
                                    list(rates.values()))  # fmt: skip


def derivatives(fmu: Instance, *names) -> tuple[float, ...]:
    return tuple(
        fmu.fmu.getRealOutputDerivatives([fmu.variables[n].valueReference for n in names], [1] * len(names))
    )


def started(path, **values) -> Instance:
    fmu = Instance(path)
    fmu.initialize(**values)
    return fmu


@pytest.mark.parametrize("name", ["Propulsion", "RigidBody", "Controller"])
def test_every_real_input_interpolates_and_every_real_output_has_its_derivative(fmus, name):
    """FMI 2.0 has one flag for all inputs and one order for all outputs: so every Real input and
    output has them; the partners stay out of the modelDescription and its value references."""
    md = fmpy.read_model_description(str(fmus[name]))
    assert md.coSimulation.canInterpolateInputs is True and md.coSimulation.maxOutputDerivativeOrder == 1
    table = {"Propulsion": PROPULSION, "RigidBody": RIGID_BODY, "Controller": CONTROLLER}[name].table(PARAMS)
    assert [(v.valueReference, v.name) for v in md.modelVariables] == list(
        enumerate(v.name for v in table.variables)
    )
    for v in table.variables:
        assert v.derivative_order == (v.type == "Real" and v.causality in ("input", "output")), v.name
    page = zipfile.ZipFile(fmus[name]).read("documentation/index.html").decode()
    assert "<li>canInterpolateInputs: true</li>" in page and "<li>maxOutputDerivativeOrder: 1</li>" in page


# ------------------------------------------------------------------------------------ Propulsion


def propulsion_schedule(seed: int, steps: int = 200):
    """(V, dV, phase, h) per step: ramps around the trim, some through 0 or V_max within the step."""
    rng = random.Random(seed)
    rows = []
    for k in range(steps):
        h = rng.choice((1e-3, 2e-3, 5e-4))
        V = [rng.uniform(-1.0, 13.0) for _ in V_NAMES]
        dV = [rng.uniform(-80.0, 80.0) for _ in V_NAMES]
        dV[k % 4] = (rng.choice((-0.5, 12.5)) - V[k % 4]) / (0.6 * h)  # through a bound at 60 % of h
        if k % 11 == 5:
            dV = [0.0] * 4  # a constant step between ramps
        rows.append((tuple(V), tuple(dV), 1 + (k // 25) % 8, h))
    return rows


@pytest.mark.parametrize("switching", ["phase", "speed", "interpolated"])
def test_propulsion_under_ramps_is_components_value_for_value(fmus, switching):
    w0 = (190.0, 199.0, 205.0, 230.0)
    rows = propulsion_schedule(seed=len(switching))
    fmu = started(
        fmus["Propulsion"],
        switching=switching,
        phase=rows[0][2],
        **dict(zip(("w1_0", "w2_0", "w3_0", "w4_0"), w0)),
    )
    motors = PROPULSION.configured({"switching": switching}, PARAMS).propulsion
    w, models = w0, motors.initial_models(w0, rows[0][2])
    for V, dV, phase, h in rows:
        fmu.set(phase=phase, **dict(zip(V_NAMES, V)))
        set_rates(fmu, **dict(zip(V_NAMES, dV)))
        models, K, a = motors.select(w, phase, models)
        assert derivatives(fmu, *W_NAMES) == motors.rates(w, V, K, a)  # with the model of the step to come
        w = motors.advance(w, V, K, a, h, dV=dV)
        assert fmu.step(h) == OK
        assert tuple(fmu.get(*W_NAMES)) == w
        assert tuple(fmu.get("model1", "model2", "model3", "model4")) == tuple(models)
        assert tuple(fmu.get(*V_NAMES)) == tuple(v + r * h if r else v for v, r in zip(V, dV))  # moved on
    fmu.free()


@pytest.mark.slow
def test_propulsion_and_its_native_twin_agree_under_ramps_bit_for_bit(fmus, tmp_path):
    """The same semantics in Python and in C: speeds, moved inputs and derivatives, the same doubles."""
    native_path = build_native(tmp_path)
    rows = propulsion_schedule(seed=7, steps=150)
    start = {"switching": "speed", "w1_0": 195.0, "w2_0": 200.0, "w3_0": 210.0, "w4_0": 188.0}
    twins = [started(path, **start) for path in (fmus["Propulsion"], native_path)]
    for k, (V, dV, phase, h) in enumerate(rows):
        seen = []
        for fmu in twins:
            if k % 3 == 0:  # else the inputs go on along their ramps
                fmu.set(phase=phase, **dict(zip(V_NAMES, V)))
                set_rates(fmu, **dict(zip(V_NAMES, dV)))
            seen.append(derivatives(fmu, *W_NAMES))
            assert fmu.step(h) == OK
            seen.append(tuple(fmu.get(*W_NAMES, *V_NAMES, "model1", "model2", "model3", "model4")))
        assert seen[:2] == seen[2:], k
    for fmu in twins:
        fmu.free()


def test_a_rate_stays_until_another_is_set_and_set_real_keeps_it(fmus):
    fmu = started(fmus["Propulsion"], w1_0=150.0, w2_0=150.0, w3_0=150.0, w4_0=150.0)
    motors = PROPULSION.configured({}, PARAMS).propulsion
    _, K, a = motors.select((150.0,) * 4, 8, None)
    V, dV, h, w = (5.0, 6.0, 11.5, 0.5), (30.0, -20.0, 100.0, -10.0), 0.01, (150.0,) * 4
    fmu.set(**dict(zip(V_NAMES, V)))
    set_rates(fmu, **dict(zip(V_NAMES, dV)))
    for k in range(6):  # V4 ramps through 0, V3 through V_max
        if k == 3:
            V = (7.0, *V[1:])
            fmu.set(V1=7.0)  # a new value, the same rate
        w = motors.advance(w, V, K, a, h, dV=dV)
        V = tuple(v + r * h for v, r in zip(V, dV))
        assert fmu.step(h) == OK
        assert tuple(fmu.get(*W_NAMES)) == w and tuple(fmu.get(*V_NAMES)) == V
    set_rates(fmu, **dict.fromkeys(V_NAMES, 0.0))  # rate 0: held
    assert fmu.step(h) == OK
    assert tuple(fmu.get(*W_NAMES)) == motors.advance(w, V, K, a, h) and tuple(fmu.get(*V_NAMES)) == V
    fmu.free()


# ------------------------------------------------------------------------------------- RigidBody

BODY_START = {
    "z0": 1.0,
    "phi0": 0.3,
    "theta0": -0.2,
    "psi0": 3.0,
    "vx0": 0.4,
    "p0": 0.8,
    "q0": -0.5,
    "r0": 1.5,
}
RATES = (-3000.0, 2500.0, -1800.0, 4000.0)  # rad/s^2: rotors slowing down and speeding up


def test_body_under_speed_ramps_is_components_value_for_value(fmus):
    """The body's state after each step, ramps moving the speeds (and stopping one at 0), the
    reaction impulse only where a new speed jumps off the end of its ramp."""
    fmu = started(fmus["RigidBody"], max_substep=4e-4, **BODY_START)
    setup = RIGID_BODY.configured(BODY_START | {"max_substep": 4e-4}, PARAMS)
    body, s = setup.body, setup.state
    rng = random.Random(5)
    w_prev = w = (0.0,) * 4
    for k in range(60):
        h = rng.choice((1e-3, 2.5e-3))
        if k % 4 == 0:  # new speeds and rates; else the speeds go on along their ramps
            w = (
                (40.0, 250.0, 220.0, 230.0)
                if k == 0
                else (w[0], *(wi + rng.uniform(-5.0, 5.0) for wi in w[1:]))
            )
            w_dot = tuple(r * rng.uniform(0.5, 1.5) for r in RATES)
            fmu.set(**dict(zip(W_NAMES, w)))
            set_rates(fmu, **dict(zip(W_NAMES, w_dot)))
        s = body.advance(s, w, h, w_prev=w_prev, w_dot=w_dot)  # w_prev: at first the speeds of initialization
        w = w_prev = rotor_ramp(w, w_dot, h)[0]
        assert fmu.step(h) == OK
        assert tuple(fmu.get(*W_NAMES)) == w
        assert tuple(fmu.get("x", "y", "z", "vx", "vy", "vz", "p", "q", "r")) == s[:6] + s[10:]
        assert tuple(fmu.get("phi", "theta")) == euler_angles(s)[:2]
    assert w[0] == 0.0  # rotor 1 ran down its ramp to 0 and stopped there
    fmu.free()


def central_differences(fmu: Instance, names, h: float):
    """(derivatives at t = h, (outputs(2h) - outputs(0)) / 2h) of a started instance."""
    before = fmu.get(*names)
    assert fmu.step(h) == OK
    now = derivatives(fmu, *names)
    assert fmu.step(h) == OK
    return now, tuple((b - a) / (2 * h) for a, b in zip(before, fmu.get(*names)))


@pytest.mark.parametrize("ramps", [False, True])
def test_body_derivatives_are_those_of_its_trajectory(fmus, ramps):
    """Each output's derivative against the central difference of the outputs over 2 x 10 us,
    which is off by h^2 y'''/6 (measured: below 1e-7 relative, a quarter of it at half the h); a
    wrong derivative (another output's, a sign, the reaction Jr Omega' left out) is off by far more."""
    fmu = started(fmus["RigidBody"], **BODY_START, Jr=1e-3, w1=380.0, w2=420.0, w3=400.0, w4=395.0)
    if ramps:
        set_rates(fmu, **dict(zip(W_NAMES, RATES)))
    now, difference = central_differences(fmu, BODY_OUTPUTS, 1e-5)
    for name, d, fd in zip(BODY_OUTPUTS, now, difference):
        assert d == pytest.approx(fd, rel=1e-6, abs=1e-6), name
    assert max(abs(d) for d in now) > 10.0  # a state far from rest: every term is in play
    fmu.free()


def test_body_resting_on_the_ground_has_zero_velocity_derivatives(fmus):
    fmu = started(fmus["RigidBody"], ground=True, theta0=0.1, w1=100.0, w2=100.0, w3=100.0, w4=100.0)
    for _ in range(3):
        assert fmu.step(1e-3) == OK  # too little thrust: it stays on the ground
    names = ("z", "vx", "vy", "vz")  # (x and y creep by a_x dt^2 / 2 per RK4 substep: the scheme's)
    assert fmu.get(*names) == [0.0] * 4
    now, difference = central_differences(fmu, names, 1e-3)
    assert now == difference == (0.0,) * 4
    fmu.free()


# ------------------------------------------------------------------------------------ Controller

ATTITUDE = {"phi": 0.05, "theta": -0.03, "psi": 0.2, "phi_dot": 0.4, "theta_dot": -0.1, "psi_dot": 0.3}
ATTITUDE_RATES = {"phi": 0.4, "theta": -0.1, "psi": 0.3, "phi_dot": -2.0, "theta_dot": 1.5, "psi_dot": -0.7,
                  "psi_ref": 0.05}  # fmt: skip


def test_controller_derivatives_are_output_rates_and_its_inputs_move_along_their_ramps(fmus):
    law = CONTROLLER.configured({}, PARAMS).controller
    fmu = started(fmus["Controller"], **ATTITUDE)
    set_rates(fmu, **ATTITUDE_RATES)
    inputs = tuple(fmu.get(*CONTROLLER_INPUTS))
    rates = tuple(ATTITUDE_RATES.get(name, 0.0) for name in CONTROLLER_INPUTS)
    expected = law.output_rates(inputs, rates)
    assert derivatives(fmu, *CONTROLLER_OUTPUTS) == expected
    before, h = fmu.get(*CONTROLLER_OUTPUTS), 1e-3
    assert fmu.step(h) == OK
    moved = tuple(x + r * h if r else x for x, r in zip(inputs, rates))
    assert tuple(fmu.get(*CONTROLLER_INPUTS)) == moved
    after = fmu.get(*CONTROLLER_OUTPUTS)
    assert tuple(after) == law.outputs(*moved)[:8]
    for name, d, a, b in zip(CONTROLLER_OUTPUTS, expected, before, after):  # the law is linear
        assert (b - a) / h == pytest.approx(d, rel=1e-9, abs=1e-9), name
    fmu.free()


def test_a_clamped_voltage_has_rate_zero(fmus):
    fmu = started(fmus["Controller"], phi=-1.0)  # U1 huge: V1 at V_max, V3 at 0
    set_rates(fmu, phi=0.5, phi_dot=3.0)
    assert fmu.get("V1", "V3") == [PARAMS.V_max, 0.0]
    d_V1, d_V3, d_U1 = derivatives(fmu, "V1", "V3", "U1")
    assert d_V1 == d_V3 == 0.0 and d_U1 != 0.0
    fmu.free()


# ------------------------------------------------------------------------------ all three FMUs

# FMU: start values, rates, inputs set at each step
CASES = {
    "Propulsion": ({"w1_0": 200.0, "w2_0": 210.0, "w3_0": 190.0, "w4_0": 205.0},
                   dict(zip(V_NAMES, (40.0, -30.0, 25.0, -60.0))), dict(zip(V_NAMES, (6.0, 6.5, 5.5, 6.2)))),
    "RigidBody": (BODY_START, dict(zip(W_NAMES, RATES)), dict(zip(W_NAMES, (400.0, 402.0, 398.0, 401.0)))),
    "Controller": (ATTITUDE, ATTITUDE_RATES, {}),
}  # fmt: skip


def outputs_over(fmu: Instance, steps: int, inputs: dict, every: int = 4) -> list:
    rows = []
    for k in range(steps):
        if k % every == 0:
            fmu.set(**inputs)
        assert fmu.step(1e-3) == OK
        rows.append(fmu.outputs())
    return rows


@pytest.mark.parametrize("name", list(CASES))
def test_rates_of_zero_step_bit_for_bit_as_without_derivatives(fmus, name):
    start, rates, inputs = CASES[name]
    plain, zero = started(fmus[name], **start), started(fmus[name], **start)
    set_rates(zero, **dict.fromkeys(rates, 0.0))
    assert outputs_over(plain, 40, inputs) == outputs_over(zero, 40, inputs)
    set_rates(zero, **rates)
    assert outputs_over(zero, 1, inputs) != outputs_over(plain, 1, inputs)  # and rates do change them
    plain.free()
    zero.free()


@pytest.mark.parametrize("name", list(CASES))
def test_rates_are_part_of_the_state_and_reset_clears_them(fmus, name):
    start, rates, inputs = CASES[name]
    fmu = started(fmus[name], **start)
    set_rates(fmu, **rates)
    state = fmu.fmu.getFMUstate()
    serialized = fmu.fmu.serializeFMUstate(state)
    reference = outputs_over(fmu, 20, inputs)
    set_rates(fmu, **dict.fromkeys(rates, 0.0))
    fmu.fmu.setFMUstate(state)
    fmu.time = 0.0
    assert outputs_over(fmu, 20, inputs) == reference  # the rates came back with the state
    fmu.fmu.freeFMUstate(state)
    fresh = started(fmus[name], **start)
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(serialized))
    assert outputs_over(fresh, 20, inputs) == reference
    fresh.free()
    plain = started(fmus[name], **start)
    fmu.fmu.reset()
    fmu.initialize(**start)
    assert outputs_over(fmu, 20, inputs) == outputs_over(plain, 20, inputs)  # no rates after the reset
    fmu.free()
    plain.free()


def rate(name: str, order: int = 1):
    return lambda f: f.fmu.setRealInputDerivatives([f.variables[name].valueReference], [order], [1.0])


def derivative(name: str, order: int = 1):
    return lambda f: f.fmu.getRealOutputDerivatives([f.variables[name].valueReference], [order])


# case: FMU, the call, its message (after "fmi2SetRealInputDerivatives: " or "fmi2GetRealOutputDerivatives: ")
REJECTIONS = {
    "rate of an output": ("Propulsion", rate("w1"),
                          "w1 has no derivatives here (only the inputs V1, V2, V3, V4)"),
    "rate of a parameter": ("RigidBody", rate("m"), "m has no derivatives here"),
    "rate of an Integer": ("Propulsion", rate("phase"), "phase has no derivatives here"),
    "rate of order 2": ("Controller", rate("phi", order=2), "order 2 of phi: must be 1..1"),
    "rate nan": ("RigidBody", lambda f: set_rates(f, w1=5.0, w3=math.nan),
                 "the rate of w3 = nan must be finite"),
    "unknown reference": ("Controller", lambda f: f.fmu.setRealInputDerivatives([999], [1], [1.0]),
                          "unknown value reference 999"),
    "derivative of an input": (
        "Controller", derivative("psi_ref"),
        "psi_ref has no derivatives here (only the outputs V1, V2, V3, V4, U1, U2, U3, U4)"),
    "derivative of an Integer": ("Controller", derivative("phase"), "phase has no derivatives here"),
    "derivative of order 0": ("RigidBody", derivative("psi", order=0), "order 0 of psi: must be 1..1"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(REJECTIONS))
def test_a_bad_derivative_call_is_refused_with_a_message_and_changes_nothing(fmus, case):
    name, call, message = REJECTIONS[case]
    start, rates, inputs = CASES[name]
    fmu, reference = started(fmus[name], **start), started(fmus[name], **start)
    for instance in (fmu, reference):
        set_rates(instance, **rates)
    with pytest.raises(FMICallException) as raised:
        call(fmu)
    assert raised.value.status == 3  # fmi2Error
    assert any(message in text for status, _, text in fmu.messages if status == 3), fmu.messages
    assert outputs_over(fmu, 10, inputs) == outputs_over(reference, 10, inputs)
    fmu.free()
    reference.free()
