"""Each FMU driven alone through fmpy reproduces its component on the same inputs; instances are
independent and the three FMUs live together in one process."""

import math
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.components.controller import Controller
from quadcosim.components.propulsion import Propulsion
from quadcosim.components.rigid_body import RigidBody, euler_angles, euler_rates, state_from_euler, unwrap
from quadcosim.components.trim import phase_map
from quadcosim.fmus.build import FMUS, ensure_built
from tests.support.fmus_host import OK, Instance

TOLERANCE = 1e-12
STEPS = (1e-3, 2.5e-3, 0.4e-3, 1e-3, 1.7e-3)  # variable communication steps


@pytest.fixture(scope="module")
def fmus():
    return ensure_built()


def close(a, b) -> float:
    """Largest relative difference (absolute below 1) of two sequences."""
    return max(abs(x - y) / max(1.0, abs(y)) for x, y in zip(a, b, strict=True))


def voltages(k: int):
    """Commands that wander around hover and past both clamps."""
    return tuple(5.9 + 7.0 * math.sin(0.013 * k + i) ** 3 for i in range(4))


@pytest.mark.parametrize("switching", ["phase", "speed", "interpolated"])
def test_propulsion_reproduces_the_motors(fmus, params, switching):
    motors = Propulsion(params, phase_map(params), switching)
    w = (201.0, 199.0, 200.5, 198.0)
    models = motors.initial_models(w, 8)
    fmu = Instance(fmus["Propulsion"])
    fmu.initialize(switching=switching, phase=8, **{f"w{i + 1}_0": w[i] for i in range(4)})
    worst = 0.0
    assert fmu.get("model1", "model2", "model3", "model4") == list(models)
    for k in range(1500):
        V, phase, h = voltages(k), 1 + (k // 40) % 8, STEPS[k % len(STEPS)]
        models, K, a = motors.select(w, phase, models)
        w = motors.advance(w, V, K, a, h)
        fmu.set(phase=phase, **{f"V{i + 1}": V[i] for i in range(4)})
        assert fmu.step(h) == OK
        worst = max(worst, close(fmu.get("w1", "w2", "w3", "w4"), w))
        assert fmu.get("model1", "model2", "model3", "model4") == list(models)
    fmu.free()
    assert worst <= TOLERANCE


def rotor_speeds(k: int, hover: float):
    """Speeds around hover with a yaw imbalance and steps that fire the rotor reaction."""
    wobble = 3.0 * math.sin(0.01 * k)
    return (hover + wobble, hover - 4.0, hover - wobble, hover - 4.0 + (k % 100 == 0))


def test_rigid_body_reproduces_the_body(fmus, params):
    start = dict(x0=0.1, y0=-0.2, z0=1.0, phi0=0.1, theta0=-0.05, psi0=3.0)
    start.update(vx0=0.3, vy0=0.0, vz0=-0.1, p0=0.05, q0=-0.02, r0=0.8)
    body = RigidBody(params)
    s = state_from_euler(*start.values())
    w_prev = rotor_speeds(0, params.hover_speed)
    psi = start["psi0"]
    fmu = Instance(fmus["RigidBody"])
    fmu.initialize(**start, **{f"w{i + 1}": w_prev[i] for i in range(4)})
    names = [v.name for v in fmu.md.modelVariables if v.causality == "output"]
    worst, turned = 0.0, False
    for k in range(1, 1500):
        w, h = rotor_speeds(k, params.hover_speed), STEPS[k % len(STEPS)]
        s = body.advance(s, w, h, w_prev=w_prev)
        w_prev = w
        phi, theta, psi_wrapped = euler_angles(s)
        psi = unwrap(psi_wrapped, psi)
        expected = (*s[:3], phi, theta, psi, *s[3:6], *s[10:13], *euler_rates(s), body.gyro_torque(s, w))
        fmu.set(**{f"w{i + 1}": w[i] for i in range(4)})
        assert fmu.step(h) == OK
        worst = max(worst, close(fmu.get(*names), expected))
        turned = turned or psi > math.pi
    fmu.free()
    assert turned, "psi should have gone past pi, unwrapped"
    assert worst <= TOLERANCE


@pytest.mark.parametrize("angle_unit", ["deg", "rad"])
def test_controller_reproduces_the_law_on_get_right_after_set(fmus, params, angle_unit):
    law = Controller.from_parameters(params, angle_unit=angle_unit)
    fmu = Instance(fmus["Controller"])
    fmu.initialize(angle_unit=angle_unit)
    inputs = ["phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot", "phi_ref", "theta_ref", "psi_ref"]
    outputs = ["V1", "V2", "V3", "V4", "U1", "U2", "U3", "U4"]
    rng = random.Random(7)
    tunables = [
        ("Kp1", 0.8),
        ("U4_ff", 0.5),
        ("U2_ff", -0.2),
        ("V_max", 7.0),
        ("Kd3", -1.0),
        ("phase_cmd", 3),
    ]
    worst = 0.0
    for k in range(400):
        if k % 60 == 59:
            name, value = tunables[(k // 60) % len(tunables)]
            setattr(law, name, value)
            fmu.set(**{name: value})
        values = [rng.choice([0.0, rng.uniform(-0.3, 0.3)]) for _ in inputs]
        fmu.set(**dict(zip(inputs, values)))
        expected = law.outputs(*values)
        worst = max(worst, close(fmu.get(*outputs), expected[:8]))
        assert fmu.get("phase") == [expected[8]]
        if k % 3 == 0:
            assert fmu.step(1e-3) == OK
            assert fmu.get("phase") == [expected[8]]  # a step changes nothing: the law is algebraic
    fmu.free()
    assert worst <= TOLERANCE


def run_motors(fmu: Instance, V: float, steps: int) -> list[float]:
    fmu.set(**{f"V{i}": V for i in (1, 2, 3, 4)})
    for _ in range(steps):
        assert fmu.step(1e-3) == OK
    return fmu.get("w1", "w2", "w3", "w4")


def test_two_instances_of_one_fmu_are_independent(fmus):
    first, second = Instance(fmus["Propulsion"], "first"), Instance(fmus["Propulsion"], "second")
    first.initialize(**{f"w{i}_0": 200.0 for i in (1, 2, 3, 4)})
    second.initialize(**{f"w{i}_0": 100.0 for i in (1, 2, 3, 4)}, switching="interpolated", V_max=10.0)
    interleaved = []
    for _ in range(5):
        interleaved.append((run_motors(first, 6.0, 20), run_motors(second, 11.0, 20)))
    first.free(), second.free()
    alone = Instance(fmus["Propulsion"], "alone")
    alone.initialize(**{f"w{i}_0": 100.0 for i in (1, 2, 3, 4)}, switching="interpolated", V_max=10.0)
    assert [run_motors(alone, 11.0, 20) for _ in range(5)] == [pair[1] for pair in interleaved]
    alone.free()
    assert interleaved[-1][0] != interleaved[-1][1]


def test_the_three_fmus_load_together_each_with_its_own_physics(fmus):
    instances = {name: Instance(path, name) for name, path in fmus.items()}
    for fmu in instances.values():
        fmu.initialize()
        assert fmu.step(1e-3) == OK
    for fmu in FMUS:
        # the FMU's own copy of the physics, under its unique package (an extraction of this FMU
        # version: an earlier load of the same version in this process may have provided it)
        package = next(m for m in sys.modules if m.startswith(f"_quadcosim_{fmu.key}_") and "." not in m)
        physics = Path(sys.modules[f"{package}.components.parameters"].__file__).resolve()
        assert physics.parent.parent.name == package and physics.parent.parent.parent.name == "resources"
        assert not physics.is_relative_to(Path("quadcosim/components").resolve())
    ours = Path(sys.modules["quadcosim.components.propulsion"].__file__).resolve().parent
    assert ours == Path("quadcosim/components").resolve()
    for fmu in instances.values():
        fmu.free()


SECOND_LOAD = """
import shutil, sys
from tests.support.fmus_host import OK, Instance, unpacked
for first, second in zip(sys.argv[1::2], sys.argv[2::2]):
    fmu = Instance(first)
    fmu.initialize()
    assert fmu.step(1e-3) == OK
    fmu.free()
    shutil.rmtree(unpacked(first)[1])  # as fmpy.simulate_fmu and libcosim do with their extractions
    fmu = Instance(second)
    fmu.initialize()
    assert fmu.step(1e-3) == OK, fmu.messages
    fmu.free()
print("survived")
"""


def test_an_fmu_loads_again_after_the_extraction_that_first_loaded_it_is_gone(fmus, tmp_path):
    """In a fresh process, so that the first extraction is the one that loads the modules."""
    copies = []
    for name, path in fmus.items():
        for copy in (tmp_path / f"{name}-first.fmu", tmp_path / f"{name}-second.fmu"):
            shutil.copy(path, copy)
            copies.append(str(copy))
    root = Path(__file__).resolve().parents[2]
    result = subprocess.run(
        [sys.executable, "-c", SECOND_LOAD, *copies], cwd=root, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0 and "survived" in result.stdout, result.stderr
