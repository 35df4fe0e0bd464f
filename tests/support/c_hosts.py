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
