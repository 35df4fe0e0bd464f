"""A C program loads our pythonfmu FMUs with dlopen and steps them: with no environment at all (the
shim loads the Python the FMU records), and in the environment `quadcosim env` prints.

The host (quadcosim/interop/c_host/host.c) is compiled here (tests/support/c_hosts.py);
it gets the GUID and the value references from modelDescription.xml.
"""

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from quadcosim.fmus.build import FMUS, ensure_built
from quadcosim.fmus.shim.python import RECORD, find_libpython, package_dirs
from quadcosim.fmus.shim.toolchain import compilers
from quadcosim.interop.container import export_fmu
from tests.support.c_hosts import compile_host, says_the_record_is_broken

pytestmark = pytest.mark.peers  # the C host

STEP = 0.001
N_STEPS = 1000
BODY_OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r")


@pytest.fixture(scope="session")
def host(tmp_path_factory) -> Path:
    return compile_host("host.c", tmp_path_factory.mktemp("c_host") / "host")


@pytest.fixture(scope="session")
def rigid_body(tmp_path_factory):
    """(extracted folder, modelDescription, name -> value reference) of RigidBody.fmu."""
    fmu = ensure_built()["RigidBody"]
    md = read_model_description(str(fmu))
    unzipdir = extract(str(fmu), str(tmp_path_factory.mktemp("RigidBody")))
    return unzipdir, md, {v.name: v.valueReference for v in md.modelVariables}


def run_host(host, unzipdir, md, vrs, settings, outputs, env, steps=N_STEPS, cwd=None, model=None):
    """Run the C host (in `cwd`, on the library of `model`, default the FMU's own);
    (completed process, rows as an array: time then the outputs)."""
    model = model or md.coSimulation.modelIdentifier
    args = [str(host), str(unzipdir), model, md.guid, str(steps), repr(STEP)]
    for name, value in settings.items():
        args += ["-s", f"{vrs[name]}={value!r}"]
    for name in outputs:
        args += ["-o", f"{name}={vrs[name]}"]
    done = subprocess.run(args, env=env, cwd=cwd, capture_output=True, text=True, timeout=120)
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


# ------------------------------------------------------------ no environment: the shim loads Python

shimmed = pytest.mark.skipif("linux64" not in compilers(), reason="no C compiler: the FMUs carry no shim")
#: Per FMU, start values and inputs that make it move, and the outputs compared.
EXPERIMENTS = {
    "Propulsion": ({"V1": 6.0, "V2": 5.5, "V3": 6.5, "V4": 7.0}, ("w1", "w2", "w3", "w4")),
    "RigidBody": ({"w1": 420.0, "w2": 400.0, "w3": 410.0, "w4": 405.0, "z0": 1.0, "phi0": 0.1},
                  BODY_OUTPUTS),
    "Controller": ({"phi": 0.1, "theta": -0.05, "psi": 0.2, "phi_dot": 0.3},
                   ("V1", "V2", "V3", "V4", "U1", "U2", "U3", "U4")),
}  # fmt: skip


@pytest.fixture(scope="session")
def unzipped(tmp_path_factory):
    """name -> (extracted folder, modelDescription, name -> value reference) of each of the three FMUs."""
    found = {}
    for name, fmu in ensure_built().items():
        md = read_model_description(str(fmu))
        unzipdir = extract(str(fmu), str(tmp_path_factory.mktemp(name)))
        found[name] = unzipdir, md, {v.name: v.valueReference for v in md.modelVariables}
    return found


@shimmed
@pytest.mark.parametrize("name", [fmu.name for fmu in FMUS])
def test_each_fmu_runs_in_the_c_host_with_no_environment_at_all(host, unzipped, bare, name):
    """No LD_PRELOAD, PYTHONPATH, PATH or HOME of the build: the same numbers as fmpy in Python."""
    unzipdir, md, vrs = unzipped[name]
    settings, outputs = EXPERIMENTS[name]
    env, cwd = bare
    done, rows = run_host(host, unzipdir, md, vrs, settings, outputs, env, steps=200, cwd=cwd)
    assert done.returncode == 0, done.stderr
    reference = run_fmpy(unzipdir, md, vrs, settings, outputs, steps=200)
    assert np.max(np.abs(rows - reference)) <= 1e-12
    assert np.max(np.abs(rows[:, 1:])) > 1.0  # not all zeros, the start values


@shimmed
def test_the_slave_runs_on_the_recorded_python_whatever_the_hosts_variables(host, rigid_body, bare, tmp_path):
    """The slave (here with checks put in front of its script) finds the recorded standard library
    although PATH leads to another Python (Debian's /usr/bin/python3 here) and the host's PYTHONHOME
    is wrong, numpy in the recorded site-packages, then the host's own PYTHONPATH."""
    unzipdir, md, vrs = rigid_body
    copy = Path(shutil.copytree(unzipdir, tmp_path / "RigidBody"))
    script = copy / "resources" / f"{(copy / 'resources' / 'slavemodule.txt').read_text().strip()}.py"
    site_packages = str(package_dirs(["numpy"])[0])
    checks = (
        "import os, sys\nimport numpy, host_probe\n"
        f"assert sys.prefix == {sys.base_prefix!r}, sys.prefix\n"
        f"assert os.path.dirname(os.path.dirname(numpy.__file__)) == {site_packages!r}, numpy.__file__\n"
    )
    script.write_text(checks + script.read_text())
    (tmp_path / "probe").mkdir()
    (tmp_path / "probe" / "host_probe.py").write_text("")
    env, cwd = bare
    env |= {"PATH": "/usr/bin:/bin", "PYTHONHOME": "/nonexistent", "PYTHONPATH": str(tmp_path / "probe")}
    done, rows = run_host(host, copy, md, vrs, {"z0": 1.0}, ("z",), env, steps=3, cwd=cwd)
    assert done.returncode == 0, done.stderr
    assert rows[0, 1] == 1.0


@shimmed
def test_pythonfmus_own_library_without_the_environment_cannot_load(host, rigid_body, bare):
    """What the shim is for: pythonfmu's library, loaded directly, needs libpython in the process."""
    unzipdir, md, vrs = rigid_body
    env, cwd = bare
    done, _ = run_host(host, unzipdir, md, vrs, {}, ("z",), env, cwd=cwd, model="RigidBody_pythonfmu")
    assert done.returncode == 1
    assert "undefined symbol" in done.stderr and "Py" in done.stderr


def broken_copy(unzipdir, folder: Path, key: str | None, value: str | None) -> Path:
    """A copy of an extracted FMU whose record has `key`'s first line set to `value` (key None:
    the whole record is `value`; value None: the record removed); returns the copy's folder."""
    copy = Path(shutil.copytree(unzipdir, folder))
    record = copy / "resources" / RECORD
    if value is None:
        record.unlink()
    elif key is None:
        record.write_text(value)
    else:
        lines = record.read_text().splitlines()
        first = next(k for k, line in enumerate(lines) if line.startswith(f"{key} "))
        lines[first] = f"{key} {value}"
        record.write_text("\n".join(lines) + "\n")
    return copy


GONE = "/nonexistent/quadcosim-test"


@shimmed
@pytest.mark.parametrize(
    ("key", "value", "named"),
    [
        ("library", f"{GONE}/libpython3.11.so.1.0", f"is gone: {GONE}/libpython3.11.so.1.0: No such file"),
        ("path", f"{GONE}/site-packages", f"is gone: {GONE}/site-packages: No such file"),
        ("stdlib", f"{GONE}/lib/python3.11", f"is gone: {GONE}/lib/python3.11/os.py: No such file"),
        ("home", f"{sys.base_prefix}:{GONE}", f"is gone: {GONE}: No such file"),
        ("version", "2.7", "has changed: "),
        (None, None, f"RigidBody/resources/{RECORD}: No such file"),
    ],
    ids=["libpython gone", "site-packages gone", "stdlib gone", "home gone", "another version", "no record"],
)
def test_a_recorded_python_gone_or_changed_fails_at_instantiate_with_one_message(
    host, rigid_body, bare, tmp_path, key, value, named
):
    unzipdir, md, vrs = rigid_body
    copy = broken_copy(unzipdir, tmp_path / "RigidBody", key, value)
    env, cwd = bare
    done, _ = run_host(host, copy, md, vrs, {}, ("z",), env, cwd=cwd)
    says_the_record_is_broken(done, "fmi2Instantiate", named)


@shimmed
def test_a_record_without_a_python_is_one_message(host, rigid_body, bare, tmp_path):
    """The build's Python had no shared libpython: the record says why, and so does the message."""
    unzipdir, md, vrs = rigid_body
    record = "unavailable no shared libpython found for X\n"
    copy = broken_copy(unzipdir, tmp_path / "RigidBody", None, record)
    env, cwd = bare
    done, _ = run_host(host, copy, md, vrs, {}, ("z",), env, cwd=cwd)
    assert done.returncode == 1
    why = "fmi2Instantiate: no Python in this process, and the FMU's build recorded none: no shared libpython"
    assert why in done.stderr


PRELOAD = """
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
/* What a host that embeds Python privately does: libpython loaded without global symbols. */
__attribute__((constructor)) static void load_locally(void)
{
    if (dlopen(getenv("LOCAL_LIBPYTHON"), RTLD_NOW | RTLD_LOCAL) == NULL) fprintf(stderr, "%s\\n", dlerror());
}
"""


@shimmed
@pytest.mark.parametrize("same", [True, False], ids=["the recorded libpython", "another libpython"])
def test_a_libpython_the_host_loaded_privately_is_used_or_refused_never_doubled(
    host, rigid_body, bare, tmp_path, same
):
    """A libpython mapped without global symbols: the recorded file is made global and runs the FMU;
    another one (here a copy of it, another file) is refused, where loading ours would make two."""
    unzipdir, md, vrs = rigid_body
    source, preload = tmp_path / "preload.c", tmp_path / "preload.so"
    source.write_text(PRELOAD)
    command = [compilers()["linux64"], "-shared", "-fPIC", "-o", str(preload), str(source), "-ldl"]
    subprocess.run(command, check=True)
    library = find_libpython()
    if not same:
        library = Path(shutil.copy(library, tmp_path / library.name))
    env, cwd = bare
    env = {**env, "LD_PRELOAD": str(preload), "LOCAL_LIBPYTHON": str(library)}
    done, rows = run_host(host, unzipdir, md, vrs, {"z0": 1.0}, ("z",), env, steps=3, cwd=cwd)
    if same:
        assert done.returncode == 0, done.stderr
        assert rows[0, 1] == 1.0
    else:
        assert done.returncode == 1
        assert f"this process has loaded another libpython, {library}, not the FMU's" in done.stderr


# ----------------------------------------------------------------- in `quadcosim env`'s environment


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


@pytest.mark.slow
@pytest.mark.parametrize("setup", ["none", "quadcosim env"])
def test_host_runs_the_whole_quadrotor_as_one_container_fmu(host, printed_env, bare, params, tmp_path, setup):
    """`export-fmu`'s single FMU, hover recovery from 10 deg, in C and in fmpy: the same numbers, with
    no environment (fmpy's container loads our three FMUs, whose shims load Python) or `quadcosim env`'s."""
    if setup == "none" and "linux64" not in compilers():
        pytest.skip("no C compiler: the FMUs carry no shim")
    env, cwd = bare if setup == "none" else (host_env(printed_env), None)
    container = export_fmu(tmp_path / "quadrotor.fmu")
    md = read_model_description(str(container))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(container), str(tmp_path / "unzipped"))
    tilt = math.radians(10.0)
    settings = {f"propulsion.w{i}_0": params.hover_speed for i in range(1, 5)}
    settings |= {"body.z0": 1.0, "body.phi0": tilt, "body.theta0": tilt, "body.psi0": tilt}
    outputs = ("body.z", "body.phi", "body.theta", "body.psi", "propulsion.w1", "controller.V1")
    done, rows = run_host(host, unzipdir, md, vrs, settings, outputs, env, steps=500, cwd=cwd)
    assert done.returncode == 0, done.stderr
    reference = run_fmpy(unzipdir, md, vrs, settings, outputs, steps=500)
    assert np.max(np.abs(rows - reference)) <= 1e-12
    assert abs(rows[-1, 2]) < 0.5 * tilt  # phi recovering
