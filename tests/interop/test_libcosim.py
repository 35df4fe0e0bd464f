"""The three FMUs as a closed loop in libcosim (an FMI host that is not ours) at 1 ms for the 10 s of
the hover recovery equal a plain fmpy Jacobi loop on the same step to 1e-9.

libcosim's fixed-step algorithm is Jacobi: every slave steps from the values of the last
communication point, then outputs go to inputs. At initialization it exchanges values once per
slave, in initialization mode, and once more after exitInitializationMode. The fmpy loop below does
the same, so the two differ only by rounding (libcosim counts time in integer nanoseconds).
"""

import math

import numpy as np
import pytest

from quadcosim.fmus.build import ensure_built
from tests.support.fmus_host import OK, Instance, unpacked

libcosimpy = pytest.importorskip("libcosimpy")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.peers]  # libcosim

STEP_NS = 1_000_000  # 1 ms
STEPS = 10_000  # 10 s
FMUS = {"controller": "Controller", "propulsion": "Propulsion", "body": "RigidBody"}
ANGLES = ("phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot")
# default wiring (quadcosim/quadrotor/system.py, docs/orchestrator.md): (source, output, target, input)
CONNECTIONS = (
    *((("controller", f"V{i}", "propulsion", f"V{i}")) for i in (1, 2, 3, 4)),
    ("controller", "phase", "propulsion", "phase"),
    *((("propulsion", f"w{i}", "body", f"w{i}")) for i in (1, 2, 3, 4)),
    *((("body", name, "controller", name)) for name in ANGLES),
)
BODY = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r", *ANGLES[3:], "gyro_torque")
RECORDED = (
    *(("body", name) for name in BODY),
    *(("propulsion", f"w{i}") for i in (1, 2, 3, 4)),
    *(("controller", f"V{i}") for i in (1, 2, 3, 4)),
)


@pytest.fixture(scope="module")
def fmus():
    return ensure_built()


@pytest.fixture(scope="module")
def start(params):
    """Hover recovery: released at z = 1 m tilted 10 deg on all three axes, rotors at hover speed."""
    tilt = math.radians(10.0)
    return {
        "body": {"z0": 1.0, "phi0": tilt, "theta0": tilt, "psi0": tilt},
        "propulsion": {f"w{i}_0": params.hover_speed for i in (1, 2, 3, 4)},
        "controller": {},
    }


def run_libcosim(fmus, start) -> dict:
    """Recorded variable -> its values after each step, from libcosim's time-series observer."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(STEP_NS)
    index, refs, types = {}, {}, {}
    for instance, name in FMUS.items():
        variables = unpacked(fmus[name])[0].modelVariables
        refs[instance] = {v.name: v.valueReference for v in variables}
        types[instance] = {v.name: v.type for v in variables}
        index[instance] = execution.add_local_slave(CosimLocalSlave(str(fmus[name]), instance))
        for variable, value in start[instance].items():
            assert execution.real_initial_value(index[instance], refs[instance][variable], value)
    for source, output, target, input_ in CONNECTIONS:
        args = (index[source], refs[source][output], index[target], refs[target][input_])
        if types[source][output] == "Integer":
            # libcosimpy 0.0.6's connect_integer_variables calls a misspelt attribute
            execution._CosimExecution__connect_int_variables(execution._CosimExecution__ptr, *args)
        else:
            execution.connect_real_variables(*args)
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for instance, variable in RECORDED:
        observer.start_time_series(index[instance], refs[instance][variable], CosimVariableType.REAL)
    assert execution.simulate_until(STEPS * STEP_NS)
    series = {}
    for instance, variable in RECORDED:
        times, steps, values = observer.time_series_real_samples(
            index[instance], refs[instance][variable], 1, STEPS + 1
        )
        assert steps == list(range(1, STEPS + 1)) and times[-1] == STEPS * STEP_NS
        series[instance, variable] = values
    return series


class Link:
    """The values one FMU sends another, read and written in one FMI call per type."""

    def __init__(self, instances, source, target, pairs):
        self.source, self.target = instances[source], instances[target]
        self.by_type = {}
        for output, input_ in pairs:
            kind = self.source.variables[output].type
            refs = self.by_type.setdefault(kind, ([], []))
            refs[0].append(self.source.variables[output].valueReference)
            refs[1].append(self.target.variables[input_].valueReference)

    def read(self):
        get = {"Real": self.source.fmu.getReal, "Integer": self.source.fmu.getInteger}
        return {kind: get[kind](outputs) for kind, (outputs, _) in self.by_type.items()}

    def write(self, values):
        put = {"Real": self.target.fmu.setReal, "Integer": self.target.fmu.setInteger}
        for kind, (_, inputs) in self.by_type.items():
            put[kind](inputs, values[kind])


def run_jacobi(fmus, start) -> dict:
    """The same loop in fmpy: Jacobi, with libcosim's order of calls at initialization."""
    instances = {instance: Instance(fmus[name], instance) for instance, name in FMUS.items()}
    pairs = {}
    for source, output, target, input_ in CONNECTIONS:
        pairs.setdefault((source, target), []).append((output, input_))
    links = [Link(instances, source, target, p) for (source, target), p in pairs.items()]

    def exchange():
        values = [link.read() for link in links]
        for link, value in zip(links, values):
            link.write(value)

    for instance, fmu in instances.items():
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.set(**start[instance])
        fmu.fmu.enterInitializationMode()
    for _ in instances:
        exchange()
    for fmu in instances.values():
        fmu.fmu.exitInitializationMode()
    exchange()
    recorded = {(instance, variable): [] for instance, variable in RECORDED}
    refs = {key: instances[key[0]].variables[key[1]].valueReference for key in recorded}
    h = STEP_NS * 1e-9
    for k in range(STEPS):
        for fmu in instances.values():
            assert fmu.step(h, t=k * h) == OK
        for key, series in recorded.items():
            series.append(instances[key[0]].fmu.getReal([refs[key]])[0])
        exchange()
    for fmu in instances.values():
        fmu.free()
    return recorded


@pytest.fixture(scope="module")
def libcosim(fmus, start):
    return run_libcosim(fmus, start)


def test_libcosim_closed_loop_equals_an_fmpy_jacobi_loop(fmus, start, libcosim):
    jacobi = run_jacobi(fmus, start)
    worst = max(abs(a - b) for key in RECORDED for a, b in zip(libcosim[key], jacobi[key], strict=True))
    assert worst <= 1e-9
    # the loop is closed: the controller has brought the tilted body back level
    tilt = math.radians(10.0)
    assert abs(jacobi["body", "phi"][0] - tilt) < 1e-4 and abs(jacobi["body", "phi"][-1]) < 1e-3
    assert abs(jacobi["body", "theta"][-1]) < 1e-3 and abs(jacobi["body", "psi"][-1]) < 1e-3


def test_libcosim_equals_the_orchestrators_jacobi_master(libcosim):
    """`quadcosim run hover-recovery --master jacobi` steps like libcosim's fixed-step algorithm."""
    import quadcosim

    columns = quadcosim.run("hover-recovery", master="jacobi", step=1e-3)
    assert len(columns["time"]) == STEPS + 1
    ours = {key: columns[f"{key[0]}.{key[1]}"][1:] for key in RECORDED}
    worst = max(float(np.max(np.abs(np.asarray(libcosim[key]) - ours[key]))) for key in RECORDED)
    assert worst <= 1e-9
