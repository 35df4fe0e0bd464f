"""The C hosts of quadcosim/interop/c_host/ (host.c FMI 2.0, host3.c FMI 3.0), compiled for the tests by
the system C compiler against the FMI headers that fmpy ships."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import fmpy
import pytest

SOURCES = Path(__file__).resolve().parents[2] / "quadcosim" / "interop" / "c_host"


def compile_host(source: str, executable: Path) -> Path:
    """Compile a C host with -Wall -Wextra -Werror; skips the test when there is no C compiler.

    Parameters:
        source: host.c or host3.c, in SOURCES.
        executable: the program to write.

    Returns:
        `executable`.
    """
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler on PATH")
    headers = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    command = [compiler, "-std=c99", "-D_DEFAULT_SOURCE", "-Wall", "-Wextra", "-Werror", "-I", headers,
               str(SOURCES / source), "-ldl", "-o", str(executable)]  # fmt: skip
    subprocess.run(command, check=True)
    return executable


def says_the_record_is_broken(done: subprocess.CompletedProcess, instantiate: str, named: str) -> None:
    """A host run whose FMU's Python record is broken: exit 1 (not a signal), one message from the
    FMU, at `instantiate` (fmi2Instantiate, fmi3InstantiateCoSimulation), naming `named` and the
    command that fixes it, and the host saying the instantiation failed.

    Parameters:
        done: the host's finished process.
        instantiate: the FMI function that refused.
        named: what the message must name (the missing path, or why there is none).
    """
    assert done.returncode == 1, done.stderr  # not a signal
    messages = [line for line in done.stderr.splitlines() if line.startswith("[instance]")]
    assert len(messages) == 1, done.stderr
    assert messages[0].startswith(f"[instance] Error logStatusError: {instantiate}: ")
    assert named in messages[0] and "`quadcosim build`" in messages[0]
    assert f"host: {instantiate} failed" in done.stderr
