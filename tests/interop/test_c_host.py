"""A C program loads our pythonfmu FMUs with dlopen and steps them, in the environment `env` prints.

The host (quadcosim/interop/c_host/host.c) is compiled here by the system C compiler against the FMI 2.0
headers that fmpy ships; it gets the GUID and the value references from modelDescription.xml.
"""

import math
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from quadcosim.fmus.build import ensure_built
from quadcosim.interop.container import export_fmu

HOST_SOURCE = Path(__file__).resolve().parents[2] / "quadcosim" / "interop" / "c_host" / "host.c"
STEP = 0.001
N_STEPS = 1000
BODY_OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r")


@pytest.fixture(scope="session")
def host(tmp_path_factory) -> Path:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler on PATH")
    executable = tmp_path_factory.mktemp("c_host") / "host"
    headers = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    subprocess.run(
        [
            compiler,
            "-std=c99",
            "-D_DEFAULT_SOURCE",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-I",
            headers,
            str(HOST_SOURCE),
            "-ldl",
            "-o",
            str(executable),
        ],
        check=True,
    )
    return executable


@pytest.fixture(scope="session")
def printed_env() -> dict[str, str]:
    """The variables `quadcosim env` prints, parsed from its export lines."""
    command = [sys.executable, "-m", "quadcosim", "env"]  # = quadcosim env
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    env = {}
    for line in out.splitlines():
        export, assignment = shlex.split(line)
        assert export == "export"
        name, _, value = assignment.partition("=")
        env[name] = value
    assert {"LD_PRELOAD", "PYTHONPATH"} <= env.keys()
    return env


@pytest.fixture(scope="session")
def rigid_body(tmp_path_factory):
    """(extracted folder, modelDescription, name -> value reference) of RigidBody.fmu."""
    fmu = ensure_built()["RigidBody"]
    md = read_model_description(str(fmu))
    unzipdir = extract(str(fmu), str(tmp_path_factory.mktemp("RigidBody")))
    return unzipdir, md, {v.name: v.valueReference for v in md.modelVariables}


def run_host(host, unzipdir, md, vrs, settings, outputs, env, steps=N_STEPS):
    """Run the C host; (completed process, rows as an array: time then the outputs)."""
    args = [str(host), unzipdir, md.coSimulation.modelIdentifier, md.guid, str(steps), repr(STEP)]
    for name, value in settings.items():
        args += ["-s", f"{vrs[name]}={value!r}"]
    for name in outputs:
        args += ["-o", f"{name}={vrs[name]}"]
    done = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)
    if done.returncode != 0:
        return done, None
    lines = done.stdout.splitlines()
    assert lines[0] == ",".join(("time", *outputs))
    return done, np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


def run_fmpy(unzipdir, md, vrs, settings, outputs, steps=N_STEPS):
    """The same experiment through fmpy: rows of time then the outputs."""
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="instance",
    )
    slave.instantiate(loggingOn=True)
    try:
        for name, value in settings.items():
            slave.setReal([vrs[name]], [value])
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        out_vrs = [vrs[n] for n in outputs]
        rows = [[0.0, *slave.getReal(out_vrs)]]
        for k in range(steps):
            slave.doStep(k * STEP, STEP)
            rows.append([(k + 1) * STEP, *slave.getReal(out_vrs)])
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


def host_env(printed_env):
    return {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), **printed_env}


def test_host_hovers_rigid_body(host, rigid_body, printed_env, params):
    unzipdir, md, vrs = rigid_body
    settings = {f"w{i}": params.hover_speed for i in range(1, 5)} | {"z0": 1.0}
    done, rows = run_host(host, unzipdir, md, vrs, settings, BODY_OUTPUTS, host_env(printed_env))
    assert done.returncode == 0, done.stderr
    assert rows.shape == (N_STEPS + 1, 1 + len(BODY_OUTPUTS))
    assert rows[-1, 0] == pytest.approx(N_STEPS * STEP, abs=1e-12)
    z = rows[:, 1 + BODY_OUTPUTS.index("z")]
    assert np.max(np.abs(z - 1.0)) < 1e-9
    others = np.delete(rows[:, 1:], BODY_OUTPUTS.index("z"), axis=1)
    assert np.max(np.abs(others)) < 1e-9


def test_host_matches_fmpy_on_a_tilted_unbalanced_body(host, rigid_body, printed_env, params):
    unzipdir, md, vrs = rigid_body
    w = params.hover_speed
    settings = {
        "w1": 1.02 * w,
        "w2": 0.99 * w,
        "w3": 1.0 * w,
        "w4": 0.97 * w,
        "z0": 1.0,
        "phi0": 0.1,
        "theta0": -0.05,
        "psi0": 0.3,
        "vx0": 0.2,
        "q0": 0.5,
    }
    done, rows = run_host(host, unzipdir, md, vrs, settings, BODY_OUTPUTS, host_env(printed_env))
    assert done.returncode == 0, done.stderr
    reference = run_fmpy(unzipdir, md, vrs, settings, BODY_OUTPUTS)
    assert np.max(np.abs(rows - reference)) <= 1e-12
    assert np.max(np.abs(rows[-1, 1:] - rows[0, 1:])) > 0.1  # it moved


def test_host_without_the_environment_cannot_load_a_pythonfmu_fmu(host, rigid_body):
    unzipdir, md, vrs = rigid_body
    done, _ = run_host(host, unzipdir, md, vrs, {}, ("z",), {"PATH": os.environ.get("PATH", "")})
    assert done.returncode == 1
    assert "undefined symbol" in done.stderr and "Py" in done.stderr


def test_a_refused_value_reaches_the_c_host_as_a_message_not_a_crash(host, rigid_body, printed_env):
    unzipdir, md, vrs = rigid_body
    done, _ = run_host(host, unzipdir, md, vrs, {"m": -1.0}, ("z",), host_env(printed_env), steps=3)
    assert done.returncode == 1  # not a signal
    assert "m = -1.0 refused" in done.stderr and "fmi2DoStep returned fmi2Discard" in done.stderr


def test_host_rejects_a_bad_command_line(host):
    done = subprocess.run(
        [str(host), "somewhere", "X", "guid", "ten", "0.001"], capture_output=True, text=True
    )
    assert done.returncode == 2 and "STEPS" in done.stderr


def test_host_runs_the_whole_quadrotor_as_one_container_fmu(host, printed_env, params, tmp_path):
    """`export-fmu`'s single FMU, hover recovery from 10 deg, in C and in fmpy: the same numbers."""
    container = export_fmu(tmp_path / "quadrotor.fmu")
    md = read_model_description(str(container))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(container), str(tmp_path / "unzipped"))
    tilt = math.radians(10.0)
    settings = {f"propulsion.w{i}_0": params.hover_speed for i in range(1, 5)}
    settings |= {"body.z0": 1.0, "body.phi0": tilt, "body.theta0": tilt, "body.psi0": tilt}
    outputs = ("body.z", "body.phi", "body.theta", "body.psi", "propulsion.w1", "controller.V1")
    done, rows = run_host(host, unzipdir, md, vrs, settings, outputs, host_env(printed_env), steps=500)
    assert done.returncode == 0, done.stderr
    reference = run_fmpy(unzipdir, md, vrs, settings, outputs, steps=500)
    assert np.max(np.abs(rows - reference)) <= 1e-12
    assert abs(rows[-1, 2]) < 0.5 * tilt  # phi recovering
