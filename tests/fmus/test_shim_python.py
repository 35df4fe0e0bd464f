"""The Python the shim loads in a host without one (quadcosim/fmus/shim/python.py): what the build records
in resources/shim_python.txt, that the record is part of the FMU's version, and that a host with
Python never reads it. The C host runs it: tests/interop/test_c_host.py."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from quadcosim.fmus import build
from quadcosim.fmus.build import FMUS, ensure_built, source_hash
from quadcosim.fmus.shim import python
from quadcosim.fmus.shim.python import RECORD, PythonRuntimeError, find_libpython, package_dirs, record
from quadcosim.fmus.shim.toolchain import compilers

shimmed = pytest.mark.skipif("linux64" not in compilers(), reason="no C compiler: the FMUs carry no shim")


def entries(text: str) -> list[tuple[str, str]]:
    """(key, value) of each line of a record that is not a comment."""
    return [tuple(line.split(" ", 1)) for line in text.splitlines() if not line.startswith("#")]


def test_the_record_names_this_interpreters_libpython_home_stdlib_and_site_packages():
    found = entries(record())
    assert found[:4] == [
        ("version", f"{sys.version_info.major}.{sys.version_info.minor}"),
        ("library", str(find_libpython())),
        ("home", sys.base_prefix),  # not relocated here: base_exec_prefix is the same
        ("stdlib", sysconfig.get_path("stdlib")),
    ]
    assert found[4:] == [("path", str(folder)) for folder in package_dirs()]
    assert (Path(found[3][1]) / "os.py").is_file() and Path(found[1][1]).is_file()


def test_the_record_is_the_same_after_an_fmu_put_its_resources_first_on_sys_path(tmp_path):
    """A loaded pythonfmu FMU puts its resources/ (with a copy of pythonfmu's Python package)
    first on sys.path, and a sweep's worker inherits that sys.path: the record, part of the FMUs'
    version, must not change with it (it did: the workers rebuilt every FMU, and failed)."""
    resources = Path(extract(str(ensure_built()["Propulsion"]), str(tmp_path / "fmu"))) / "resources"
    assert (resources / "pythonfmu" / "__init__.py").is_file()
    code = "import sys; sys.path.insert(0, sys.argv[1]); import quadcosim.fmus.shim.python as p; "
    code += "print(p.record())"
    command = [sys.executable, "-c", code, str(resources)]
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    assert done.stdout == record() + "\n"


def test_a_python_without_a_shared_libpython_records_why_in_one_line(monkeypatch):
    def missing(*args):
        raise PythonRuntimeError("no shared libpython found for the Python at X")

    monkeypatch.setattr(python, "find_libpython", missing)
    record.cache_clear()
    try:
        assert entries(record()) == [("unavailable", "no shared libpython found for the Python at X")]
    finally:
        monkeypatch.undo()
        record.cache_clear()


@shimmed
@pytest.mark.parametrize("fmu", FMUS, ids=lambda fmu: fmu.name)
def test_each_fmu_carries_the_record(fmu):
    with zipfile.ZipFile(ensure_built()[fmu.name]) as archive:
        assert archive.read(f"resources/{RECORD}").decode() == record()


@shimmed
def test_another_python_is_another_version_of_the_fmu(monkeypatch):
    """So that `quadcosim build` makes a new FMU when the Python moves (the GUID follows the hash)."""
    before = source_hash(FMUS[0])
    monkeypatch.setattr(build, "python_record", lambda: record().replace("\nhome ", "\nhome /moved"))
    assert source_hash(FMUS[0]) != before


@shimmed
def test_a_host_with_python_never_reads_the_record(tmp_path):
    """fmpy in this process: the FMU runs as it did before the shim loaded Python, record or none."""
    fmu = ensure_built()["RigidBody"]
    md = read_model_description(str(fmu))
    unzipdir = extract(str(fmu), str(tmp_path / "RigidBody"))
    (Path(unzipdir) / "resources" / RECORD).unlink()
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="RigidBody", instanceName="body")
    slave.instantiate(loggingOn=True)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 1e-3)  # raises unless fmi2OK
    finally:
        slave.terminate()
        slave.freeInstance()
