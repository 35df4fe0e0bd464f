"""The three native FMUs as FMUs: fmpy's validation and fmutool's check pass; each is a source
FMU: the files its modelDescription lists under SourceFiles, compiled alone from the extracted
sources/ with `gcc -Wall -Werror -std=c99`, run as the binary it ships, bit for bit; and valgrind
finds no error in their whole lives, several in one process."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from quadcosim.fmus.native.build import MODELS, build_all
from tests.support.twins import valgrind_native_host

pytestmark = [pytest.mark.slow, pytest.mark.peers]  # compiles sources, runs fmutool and valgrind

#: Start values that make each FMU do something over its default experiment.
START = {
    "PropulsionNative": {"V1": 6.5, "V2": 5.8, "V3": 6.1, "V4": 14.0, "switching": "speed"},
    "RigidBodyNative": {"w1": 420.0, "w2": 380.0, "w3": 410.0, "w4": 395.0, "phi0": 0.3, "ground": True},
    "ControllerNative": {"phi": 0.1, "theta": -0.2, "psi_dot": 0.5, "psi_ref": 0.3, "angle_unit": "rad"},
}


@pytest.fixture(scope="module")
def natives(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("natives"))


@pytest.mark.parametrize("name", MODELS)
def test_fmu_validates(natives, name):
    assert validate_fmu(str(natives[name])) == []


@pytest.mark.skipif(shutil.which("fmutool") is None, reason="fmutool not installed")
@pytest.mark.parametrize("name", MODELS)
def test_fmutool_check_passes(natives, name):
    command = ["fmutool", "-input", str(natives[name]), "-check"]
    result = subprocess.run(command, capture_output=True, text=True)
    log = result.stdout + result.stderr
    assert result.returncode == 0 and "No semantic error" in log and "ERROR" not in log, log


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
@pytest.mark.parametrize("name", MODELS)
def test_the_extracted_sources_alone_compile_and_run_as_the_shipped_binary(natives, name, tmp_path):
    fmu = natives[name]
    md = fmpy.read_model_description(str(fmu))
    listed = [f for c in md.buildConfigurations for s in c.sourceFileSets for f in s.sourceFiles]
    assert sorted(listed) == sorted(["core.c", "fmi2.c", MODELS[name].c_source.name])
    unzipped = Path(fmpy.extract(str(fmu), unzipdir=str(tmp_path / "from-sources")))
    library = unzipped / "binaries" / fmpy.platform / f"{name}{fmpy.sharedLibraryExtension}"
    library.unlink()
    sources = unzipped / "sources"
    command = ["gcc", "-Wall", "-Werror", "-std=c99", "-shared", "-fPIC", "-o", str(library),
               *(str(sources / file) for file in listed), "-lm"]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, cwd=sources)
    assert done.returncode == 0 and not done.stderr, done.stderr
    shipped = fmpy.simulate_fmu(str(fmu), start_values=START[name], stop_time=0.5, output_interval=0.01)
    compiled = fmpy.simulate_fmu(str(unzipped), start_values=START[name], stop_time=0.5, output_interval=0.01)
    assert shipped.dtype.names == compiled.dtype.names and len(shipped) == 51
    for column in shipped.dtype.names:
        assert np.asarray(shipped[column]).tobytes() == np.asarray(compiled[column]).tobytes(), column


@pytest.mark.skipif(not (shutil.which("valgrind") and shutil.which("gcc")), reason="needs valgrind, gcc")
def test_valgrind_finds_no_error_over_whole_lives_several_times_in_one_process(natives, tmp_path):
    """tests/support/native_host.c: instantiate, a refused value, steps under a rate, a state saved,
    restored, serialized, deserialized and freed, free, dlclose; three rounds of the three FMUs."""
    valgrind_native_host("native_host.c", natives, fmpy.platform, tmp_path)
