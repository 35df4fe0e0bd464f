"""The FMI 3.0 C host (quadcosim/interop/c_host/host3.c) loads an FMI 3.0 co-simulation FMU with dlopen,
steps it and prints its Float64 outputs: the same numbers as fmpy's FMU3Slave.

Here on Motors3 (tests/support/c_fmus3.py), a C FMU that needs no Python."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from tests.support import c_fmus3
from tests.support.c_hosts import compile_host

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


def run_host3(host3, unzipdir, md, vrs, settings, outputs, steps, env=None, cwd=None):
    """Run the FMI 3.0 C host (in `cwd`, environment `env`); (completed process, rows as an array:
    time then the outputs, None when it failed)."""
    args = [str(host3), str(unzipdir), md.coSimulation.modelIdentifier, md.guid, str(steps), repr(STEP)]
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
