"""The FMI 3.0 C host (quadcosim/interop/c_host/host3.c) loads an FMI 3.0 co-simulation FMU with dlopen,
steps it and prints its Float64 outputs: the same numbers as fmpy's FMU3Slave.

On Motors3 (tests/support/c_fmus3.py), a C FMU that needs no Python, then on our three pythonfmu3
blocks with no environment at all: their shim (quadcosim/fmus/shim/shim3.c) loads the Python they
record, as the FMI 2.0 blocks' shim does (tests/interop/test_c_host.py)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from quadcosim.fmus.build import FMUS3, ensure_built
from quadcosim.fmus.shim.toolchain import compilers
from tests.interop.test_c_host import EXPERIMENTS, broken_copy, host_env
from tests.support import c_fmus3
from tests.support.c_hosts import compile_host, says_the_record_is_broken

pytestmark = pytest.mark.peers  # the C host

STEP = 0.001
MOTORS_SETTINGS = {"V1": 6.0, "V2": 5.5, "V3": 6.5, "V4": 12.5, "w2_0": 100.0}
MOTORS_OUTPUTS = ("w1", "w2", "w3", "w4")


@pytest.fixture(scope="session")
def host3(tmp_path_factory) -> Path:
    return compile_host("host3.c", tmp_path_factory.mktemp("c_host3") / "host3")


def unzip(fmu: Path, folder: Path):
    """(extracted folder, modelDescription, name -> value reference) of an FMU."""
    md = read_model_description(str(fmu))
    return extract(str(fmu), str(folder)), md, {v.name: v.valueReference for v in md.modelVariables}


@pytest.fixture(scope="session")
def motors3(tmp_path_factory):
    return unzip(c_fmus3.build_motors3(), tmp_path_factory.mktemp("Motors3"))


def run_host3(host3, unzipdir, md, vrs, settings, outputs, steps, env=None, cwd=None, model=None):
    """Run the FMI 3.0 C host (in `cwd`, environment `env`, on the library of `model`, default the
    FMU's own); (completed process, rows as an array: time then the outputs, None when it failed)."""
    model = model or md.coSimulation.modelIdentifier
    args = [str(host3), str(unzipdir), model, md.guid, str(steps), repr(STEP)]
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


def run_fmpy3(unzipdir, md, vrs, settings, outputs, steps):
    """The same experiment through fmpy's FMU3Slave: rows of time then the outputs."""
    slave = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="instance")  # fmt: skip
    slave.instantiate(loggingOn=True)
    try:
        for name, value in settings.items():
            slave.setFloat64([vrs[name]], [value])
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        out_vrs = [vrs[n] for n in outputs]
        rows = [[0.0, *slave.getFloat64(out_vrs)]]
        for k in range(steps):
            slave.doStep(k * STEP, STEP)
            rows.append([(k + 1) * STEP, *slave.getFloat64(out_vrs)])
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


def test_host3_matches_fmpy_on_a_c_fmu(host3, motors3, tmp_path):
    unzipdir, md, vrs = motors3
    done, rows = run_host3(host3, unzipdir, md, vrs, MOTORS_SETTINGS, MOTORS_OUTPUTS, 300, {}, tmp_path)
    assert done.returncode == 0, done.stderr
    assert rows.shape == (301, 5)
    assert rows[-1, 0] == pytest.approx(300 * STEP, abs=1e-12)
    reference = run_fmpy3(unzipdir, md, vrs, MOTORS_SETTINGS, MOTORS_OUTPUTS, 300)
    assert np.array_equal(rows, reference)
    assert rows[0, 2] == 100.0 and rows[-1, 1] > 10.0  # the start value set, and it moved


def test_host3_reports_an_error_of_the_fmu_as_a_message(host3, motors3):
    """A refused value: the FMU's message on stderr, the call named, exit 1 (not a signal)."""
    unzipdir, md, vrs = motors3
    done, _ = run_host3(host3, unzipdir, md, vrs, {"w1_0": -1.0}, ("w1",), 3)
    assert done.returncode == 1, done.stderr
    assert "[instance] Error" in done.stderr and "host: fmi3" in done.stderr


def test_host3_names_a_missing_library(host3, motors3):
    unzipdir, md, vrs = motors3
    args = [str(host3), str(unzipdir), "Nothing", md.guid, "1", "0.001"]
    done = subprocess.run(args, capture_output=True, text=True)
    assert done.returncode == 1 and "x86_64-linux/Nothing.so" in done.stderr


def test_host3_rejects_a_bad_command_line(host3):
    args = [str(host3), "somewhere", "X", "token", "ten", "0.001"]
    done = subprocess.run(args, capture_output=True, text=True)
    assert done.returncode == 2 and "STEPS" in done.stderr


# ------------------------------------------------- our pythonfmu3 blocks: the shim loads Python

shimmed = pytest.mark.skipif("linux64" not in compilers(), reason="no C compiler: the FMUs carry no shim")


@pytest.fixture(scope="session")
def blocks3(tmp_path_factory):
    """name -> (extracted folder, modelDescription, name -> value reference) of each FMI 3.0 block."""
    return {name: unzip(fmu, tmp_path_factory.mktemp(name)) for name, fmu in ensure_built(fmi=3).items()}


@shimmed
@pytest.mark.parametrize("name", [fmu.name for fmu in FMUS3])
def test_each_fmi3_block_runs_in_the_c_host_with_no_environment_at_all(host3, blocks3, bare, name):
    """No LD_PRELOAD, PYTHONPATH, PATH or HOME of the build: the same numbers as fmpy in Python
    (where the shim finds Python in the process and only forwards)."""
    unzipdir, md, vrs = blocks3[name]
    settings, outputs = EXPERIMENTS[name]
    env, cwd = bare
    done, rows = run_host3(host3, unzipdir, md, vrs, settings, outputs, 200, env, cwd)
    assert done.returncode == 0, done.stderr
    reference = run_fmpy3(unzipdir, md, vrs, settings, outputs, 200)
    assert np.max(np.abs(rows - reference)) <= 1e-12
    assert np.max(np.abs(rows[:, 1:])) > 1.0  # not all zeros, the start values


@shimmed
def test_pythonfmu3s_own_library_without_the_environment_cannot_load(host3, blocks3, bare):
    """What the shim is for: pythonfmu3's library, loaded directly, needs libpython in the process."""
    unzipdir, md, vrs = blocks3["RigidBody"]
    env, cwd = bare
    done, _ = run_host3(host3, unzipdir, md, vrs, {}, ("z",), 1, env, cwd, model="RigidBody_pythonfmu")
    assert done.returncode == 1
    assert "undefined symbol" in done.stderr and "Py" in done.stderr


GONE = "/nonexistent/quadcosim-test"


@shimmed
@pytest.mark.parametrize(
    ("key", "value", "named"),
    [
        ("library", f"{GONE}/libpython3.11.so.1.0", f"is gone: {GONE}/libpython3.11.so.1.0: No such file"),
        ("path", f"{GONE}/site-packages", f"is gone: {GONE}/site-packages: No such file"),
        (None, None, "RigidBody/resources/shim_python.txt: No such file"),
    ],
    ids=["libpython gone", "site-packages gone", "no record"],
)
def test_a_broken_record_fails_fmi3_instantiate_with_one_message(
    host3, blocks3, bare, tmp_path, key, value, named
):
    unzipdir, md, vrs = blocks3["RigidBody"]
    copy = broken_copy(unzipdir, tmp_path / "RigidBody", key, value)
    env, cwd = bare
    done, _ = run_host3(host3, copy, md, vrs, {}, ("z",), 1, env, cwd)
    says_the_record_is_broken(done, "fmi3InstantiateCoSimulation", named)


@shimmed
def test_under_quadcosim_env_the_shim_reads_no_record(host3, blocks3, printed_env, tmp_path):
    """Python already in the process (LD_PRELOAD): the shim only forwards, and a missing record
    does not matter."""
    unzipdir, md, vrs = blocks3["RigidBody"]
    copy = broken_copy(unzipdir, tmp_path / "RigidBody", None, None)
    settings, outputs = EXPERIMENTS["RigidBody"]
    done, rows = run_host3(host3, copy, md, vrs, settings, outputs, 50, host_env(printed_env))
    assert done.returncode == 0, done.stderr
    assert np.max(np.abs(rows - run_fmpy3(unzipdir, md, vrs, settings, outputs, 50))) <= 1e-12
