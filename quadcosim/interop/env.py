"""The environment a non-Python FMI host needs to load pythonfmu FMUs on Linux that do not start their Python
themselves (ours do, on the machine that built them: quadcosim/fmus/shim/python.py).

A pythonfmu FMU's binary embeds the Python interpreter but does not link libpython: a host that
is not itself Python must preload it (``LD_PRELOAD``). The embedded interpreter must find the
installed packages a slave imports (``PYTHONPATH``: numpy, and pythonfmu, of which an FMU
carries a copy) and, for a relocated installation, its standard library (``PYTHONHOME``).
`quadcosim env` adds where the FMUs are built and unpacked: the per-user cache (``QUADCOSIM_CACHE``),
as one more export line (every line it prints is one).
"""

from __future__ import annotations

import os
import shlex
import sys

from ..cache import ENVIRONMENT_VARIABLE, cache_dir
from ..fmus.shim.python import PythonRuntimeError, find_libpython, package_dirs, python_home

#: This interpreter cannot serve a non-Python host (the message says why and what to do).
EnvError = PythonRuntimeError


def host_environment() -> dict[str, str]:
    """Variables to add to a non-Python FMI host's environment: LD_PRELOAD, PYTHONPATH, [PYTHONHOME]."""
    env = {"LD_PRELOAD": str(find_libpython()), "PYTHONPATH": os.pathsep.join(map(str, package_dirs()))}
    home = python_home()
    if home is not None:
        env["PYTHONHOME"] = home
    return env


def format_exports(env: dict[str, str]) -> str:
    """The variables as POSIX shell `export NAME=value` lines, values quoted for the shell."""
    return "".join(f"export {name}={shlex.quote(value)}\n" for name, value in env.items())


def cache_environment() -> dict[str, str]:
    """QUADCOSIM_CACHE: the folder quadcosim builds FMUs in (build/<Name>-<source hash>/) and unpacks
    FMUs and SSP archives in (quadcosim/fmus/, ssp/); setting it moves them."""
    return {ENVIRONMENT_VARIABLE: str(cache_dir())}


def main_env() -> int:
    """`quadcosim env`: print the export lines, the cache's last; on failure one line on stderr, status 1."""
    try:
        sys.stdout.write(format_exports({**host_environment(), **cache_environment()}))
    except EnvError as error:
        print(f"quadcosim: error: {error}", file=sys.stderr)
        return 1
    return 0
