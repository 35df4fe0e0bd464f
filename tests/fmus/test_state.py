"""FMU state: saving, stepping, restoring and stepping again reproduces the trajectory bit for bit,
in the same instance, from the serialized bytes, and in a fresh instance; a saved state shares
nothing the instance changes afterwards; reset returns to the start values."""

import json
import math

import pytest

from quadcosim.fmus.build import ensure_built
from quadcosim.fmus.slaves.controller import Controller
from quadcosim.fmus.slaves.propulsion import Propulsion
from quadcosim.fmus.slaves.rigid_body import RigidBody
from tests.support.fmus_host import DISCARD, OK, Instance
from tests.support.twins import PythonSlave


@pytest.fixture(scope="module")
def fmus():
    return ensure_built()


def propulsion_inputs(k: int) -> dict:
    return {"phase": 1 + (k // 7) % 8, **{f"V{i}": 6.0 + 3.0 * math.sin(0.1 * k + i) for i in (1, 2, 3, 4)}}


def body_inputs(k: int) -> dict:
    return {f"w{i}": 202.0 + 2.0 * math.sin(0.05 * k * i) for i in (1, 2, 3, 4)}


def controller_inputs(k: int) -> dict:
    values = {name: 0.01 * math.sin(0.3 * k + j) for j, name in enumerate(("phi", "theta", "psi", "phi_dot"))}
    return {**values, "psi_ref": 0.1 if k > 60 else 0.0, **({"Kp1": 0.9} if k == 70 else {})}


# FMU, values that differ from the start values, inputs at step k
CASES = {
    "Propulsion": (
        {"switching": "speed", "hysteresis": 0.3, "w1_0": 190.0, "w2_0": 205.0, "w3_0": 200.0, "w4_0": 199.0},
        propulsion_inputs,
    ),
    "RigidBody": ({"z0": 1.0, "phi0": 0.2, "psi0": 3.1, "r0": 1.0, "max_substep": 4e-4}, body_inputs),
    "Controller": ({"angle_unit": "rad", "U3_ff": 0.05}, controller_inputs),
}
SAVED_AT, STOP, H = 50, 100, 2e-3


def trajectory(fmu: Instance, inputs, first: int, last: int) -> list:
    """Outputs after each step k in first..last-1 (exact floats)."""
    rows = []
    for k in range(first, last):
        fmu.set(**inputs(k))
        assert fmu.step(H, t=k * H) == OK
        rows.append(fmu.outputs())
    return rows


@pytest.mark.parametrize("name", list(CASES))
def test_restoring_a_state_reproduces_the_trajectory_bit_for_bit(fmus, name):
    values, inputs = CASES[name]
    fmu = Instance(fmus[name])
    fmu.initialize(**values)
    trajectory(fmu, inputs, 0, SAVED_AT)
    state = fmu.fmu.getFMUstate()
    serialized = fmu.fmu.serializeFMUstate(state)
    reference = trajectory(fmu, inputs, SAVED_AT, STOP)

    fmu.fmu.setFMUstate(state)
    assert trajectory(fmu, inputs, SAVED_AT, STOP) == reference
    fmu.fmu.setFMUstate(fmu.fmu.deSerializeFMUstate(serialized))
    assert trajectory(fmu, inputs, SAVED_AT, STOP) == reference
    fmu.fmu.freeFMUstate(state)
    fmu.free()

    fresh = Instance(fmus[name], "fresh")  # start values only: all it runs on comes from the state
    fresh.initialize()
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(serialized))
    assert fresh.get(*values) == list(values.values())
    assert trajectory(fresh, inputs, SAVED_AT, STOP) == reference
    fresh.free()


@pytest.mark.parametrize("name", list(CASES))
def test_states_of_other_parameters_restored_in_turn_rebuild_the_physics(fmus, name):
    values, inputs = CASES[name]
    configured = Instance(fmus[name])
    configured.initialize(**values)
    trajectory(configured, inputs, 0, SAVED_AT)
    state = configured.fmu.getFMUstate()
    other = configured.fmu.serializeFMUstate(state)
    configured.fmu.freeFMUstate(state)
    expected_other = trajectory(configured, inputs, SAVED_AT, STOP)
    configured.free()

    fmu = Instance(fmus[name], "fresh")
    fmu.initialize()
    trajectory(fmu, inputs, 0, SAVED_AT)
    own = fmu.fmu.getFMUstate()
    expected_own = trajectory(fmu, inputs, SAVED_AT, STOP)
    other = fmu.fmu.deSerializeFMUstate(other)
    for _ in range(2):  # each restore changes the parameters: the physics objects must follow
        fmu.fmu.setFMUstate(other)
        assert trajectory(fmu, inputs, SAVED_AT, STOP) == expected_other
        fmu.fmu.setFMUstate(own)
        assert trajectory(fmu, inputs, SAVED_AT, STOP) == expected_own
    fmu.fmu.freeFMUstate(other)
    fmu.fmu.freeFMUstate(own)
    fmu.free()


def test_a_build_at_initialization_after_a_restore_is_known_to_the_next_restore(fmus):
    """The physics objects are those of the parameters a restore compares with, whichever call
    built them last: here exitInitializationMode, after a restore of a state from before it."""
    values, inputs = CASES["RigidBody"]
    fmu = Instance(fmus["RigidBody"])
    fmu.fmu.setupExperiment(startTime=0.0)
    before_start = fmu.fmu.getFMUstate()
    fmu.set(**values, m=0.7)
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    trajectory(fmu, inputs, 0, SAVED_AT)
    state = fmu.fmu.getFMUstate()
    expected = trajectory(fmu, inputs, SAVED_AT, STOP)
    fmu.fmu.setFMUstate(state)
    assert trajectory(fmu, inputs, SAVED_AT, STOP) == expected
    fmu.fmu.setFMUstate(before_start)
    fmu.set(m=0.8)  # another body, built at initialization
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    fmu.fmu.setFMUstate(state)  # m = 0.7 again: the body must be rebuilt
    assert trajectory(fmu, inputs, SAVED_AT, STOP) == expected
    fmu.fmu.freeFMUstate(state)
    fmu.fmu.freeFMUstate(before_start)
    fmu.free()


#: A Real input of each FMU, which a non-finite value makes a pending error (in `errors`, changed in place)
BAD_INPUT = {"Propulsion": "V1", "RigidBody": "w1", "Controller": "phi"}


@pytest.mark.parametrize("name", list(CASES))
def test_an_error_made_after_a_save_or_a_restore_is_not_in_the_state(fmus, name):
    values, inputs = CASES[name]
    fmu = Instance(fmus[name])
    fmu.initialize(**values)
    trajectory(fmu, inputs, 0, SAVED_AT)
    state = fmu.fmu.getFMUstate()
    t = fmu.time
    assert fmu.step(H) == OK
    expected = fmu.outputs()
    for _ in range(3):  # an error after the save, then after each restore of the same state
        fmu.set(**{BAD_INPUT[name]: math.nan})
        assert fmu.step(H, t=t) == DISCARD  # pending in the instance
        fmu.fmu.setFMUstate(state)
        assert fmu.step(H, t=t) == OK  # not in the state
        assert fmu.outputs() == expected
    fmu.fmu.freeFMUstate(state)
    fmu.free()


@pytest.mark.parametrize("cls", [Propulsion, RigidBody, Controller])
def test_a_saved_state_holds_immutable_values_and_serializes_its_names_alone(cls):
    """A state is a shallow copy of the instance's attributes: a snapshot only while every saved
    value is immutable, but the pending errors, which it copies."""
    slave = PythonSlave(cls).slave
    slave.do_step(0.0, H)
    slave.errors["something"] = "pending"
    state = slave._get_fmu_state()
    assert state["errors"] == slave.errors and state["errors"] is not slave.errors
    for name in slave._saved_names:
        if name != "errors":
            hash(state[name])  # TypeError for a list, a dict, a set: shared with the live instance
    serialized = cls._fmu_state_to_bytes(state)
    assert list(json.loads(serialized)) == list(slave._saved_names)
    restored = cls._fmu_state_from_bytes(serialized)
    assert [restored[name] for name in slave._saved_names] == [state[name] for name in slave._saved_names]
    assert cls._fmu_state_to_bytes(restored) == serialized


@pytest.mark.parametrize("name", list(CASES))
def test_reset_returns_to_the_start_values(fmus, name):
    values, inputs = CASES[name]
    fresh = Instance(fmus[name], "fresh")
    fresh.initialize()
    start_outputs = fresh.outputs()
    expected = trajectory(fresh, inputs, 0, 20)
    fresh.free()

    fmu = Instance(fmus[name])
    fmu.initialize(**values)
    trajectory(fmu, inputs, 0, 30)
    fmu.fmu.reset()
    settable = [v.name for v in fmu.md.modelVariables if v.causality in ("parameter", "input")]
    assert fmu.get(*settable) == [fmu.start(name) for name in settable]
    fmu.initialize()
    assert fmu.outputs() == start_outputs
    assert trajectory(fmu, inputs, 0, 20) == expected
    fmu.free()
