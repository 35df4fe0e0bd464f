"""The Python runtime of this interpreter, as a host that is not Python needs it, and as the shim records it.

A pythonfmu FMU's library embeds the Python interpreter but does not link libpython. A host that is
not itself Python must bring libpython into the process with its symbols global, and the embedded
interpreter must find its standard library (PYTHONHOME) and the installed packages the slave
imports (PYTHONPATH: pythonfmu, numpy). `quadcosim env` prints that for the host to set
(quadcosim/interop/env.py); the shim does it itself from what the build records here:

    resources/shim_python.txt   `record()`: one `key value` per line,
        version  3.11                        the Python's major.minor (its ABI)
        library  /.../libpython3.11.so.1.0   the shared libpython
        home     /...                        PYTHONHOME: base_prefix[:base_exec_prefix]
        stdlib   /.../lib/python3.11         its standard library (the shim checks it is there)
        path     /.../site-packages          one line per folder the slave imports from
    or, when this Python has no shared libpython, one line `unavailable <why>`.
"""

from __future__ import annotations

import functools
import importlib.metadata
import importlib.util
import os
import sys
import sysconfig
from collections.abc import Callable, Iterable
from pathlib import Path

#: Installed packages a pythonfmu slave may import from outside its resources/.
SLAVE_PACKAGES = ("pythonfmu", "numpy")
PROC_MAPS = Path("/proc/self/maps")
#: The record's file in an FMU's resources/ (shim.c reads it under the same name).
RECORD = "shim_python.txt"


class PythonRuntimeError(RuntimeError):
    """This interpreter cannot serve a non-Python host; the message says why and what to do."""


def _shared_names(config_var: Callable[[str], object]) -> list[str]:
    """File names libpython may have: the installed soname first, then the link name."""
    version = f"{sys.version_info.major}.{sys.version_info.minor}{getattr(sys, 'abiflags', '')}"
    names = [
        config_var("INSTSONAME"),
        config_var("LDLIBRARY"),
        f"libpython{version}.so.1.0",
        f"libpython{version}.so",
    ]
    return list(dict.fromkeys(n for n in names if isinstance(n, str) and ".so" in n))


def _library_dirs(config_var: Callable[[str], object]) -> list[Path]:
    """Folders libpython may be in: LIBDIR (and its multiarch subfolder), LIBPL, base_prefix/lib."""
    libdir, multiarch = config_var("LIBDIR"), config_var("MULTIARCH")
    dirs = [
        libdir,
        os.path.join(libdir, multiarch) if libdir and multiarch else None,
        config_var("LIBPL"),
        os.path.join(sys.base_prefix, "lib"),
    ]
    return [Path(d) for d in dict.fromkeys(d for d in dirs if d)]


def _mapped_libpython(maps: Path) -> Path | None:
    """The libpython this very process has mapped, if any (read from /proc/self/maps)."""
    try:
        lines = maps.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        fields = line.split(maxsplit=5)  # address perms offset dev inode [path]
        path = Path(fields[5]) if len(fields) == 6 else None
        if path and path.name.startswith("libpython") and ".so" in path.name and path.is_file():
            return path
    return None


def find_libpython(
    config_var: Callable[[str], object] = sysconfig.get_config_var, maps: Path = PROC_MAPS
) -> Path:
    """Path of the shared libpython of this interpreter's version.

    Looks where sysconfig says it is installed, then at what this process has mapped. Raises
    PythonRuntimeError when there is none (an interpreter built without --enable-shared and no
    separate libpython package).
    """
    for folder in _library_dirs(config_var):
        for name in _shared_names(config_var):
            if (folder / name).is_file():
                return folder / name
    mapped = _mapped_libpython(maps)
    if mapped is not None:
        return mapped
    static = "" if config_var("Py_ENABLE_SHARED") else " (it is statically linked: Py_ENABLE_SHARED=0)"
    raise PythonRuntimeError(
        f"no shared libpython found for the Python at {sys.executable}{static}; "
        f"looked for {', '.join(_shared_names(config_var))} in "
        f"{', '.join(map(str, _library_dirs(config_var)))}; use a Python built with "
        f"--enable-shared or install the libpython{sys.version_info.major}."
        f"{sys.version_info.minor} package"
    )


def package_dirs(packages: Iterable[str] = SLAVE_PACKAGES) -> list[Path]:
    """The site-packages folders the given packages are installed in, in order, without repeats.

    Read from each package's installed distribution, not from sys.path: every pythonfmu FMU a
    process has loaded puts its resources/ first on sys.path, and resources/ holds a copy of
    pythonfmu's Python package (without its binaries), which a lookup by import would find there.
    A child process (a sweep's worker) inherits that sys.path.
    """
    dirs: dict[Path, None] = {}
    for name in packages:
        try:
            distribution = importlib.metadata.distribution(name)
        except importlib.metadata.PackageNotFoundError:
            raise PythonRuntimeError(
                f"package {name!r}, which the FMUs import, is not installed for {sys.executable}"
            ) from None
        dirs[Path(distribution.locate_file("")).resolve()] = None
    return list(dirs)


def home() -> str:
    """PYTHONHOME of this Python: base_prefix, or base_prefix:base_exec_prefix when they differ."""
    if sys.base_exec_prefix == sys.base_prefix:
        return sys.base_prefix
    return f"{sys.base_prefix}{os.pathsep}{sys.base_exec_prefix}"


def python_home(config_var: Callable[[str], object] = sysconfig.get_config_var) -> str | None:
    """PYTHONHOME for an embedded interpreter, or None when the built-in prefix is right.

    An embedded interpreter looks for its standard library under the prefix it was built with;
    a relocated installation (base_prefix or base_exec_prefix not that prefix) must say where it is.
    """
    prefix, exec_prefix = config_var("prefix"), config_var("exec_prefix")
    return None if (prefix, exec_prefix) == (sys.base_prefix, sys.base_exec_prefix) else home()


@functools.cache
def record() -> str:
    """The text of resources/shim_python.txt for this interpreter (computed once per process)."""
    header = "# The Python the FMU's library starts when its host has none (quadcosim/fmus/shim/python.py).\n"
    try:
        paths = list(map(str, package_dirs()))
        entries = {"version": f"{sys.version_info.major}.{sys.version_info.minor}",
                   "library": str(find_libpython()), "home": home(),
                   "stdlib": sysconfig.get_path("stdlib")}  # fmt: skip
    except PythonRuntimeError as error:
        return f"{header}unavailable {error}\n"
    bad = [v for v in (*entries.values(), *paths) if "\n" in v] + [p for p in paths if os.pathsep in p]
    if bad:
        why = f"holds a newline, or {os.pathsep!r} in a PYTHONPATH entry"
        return f"{header}unavailable the path {bad[0]!r} {why}\n"
    lines = [*(f"{key} {value}" for key, value in entries.items()), *(f"path {path}" for path in paths)]
    return header + "".join(f"{line}\n" for line in lines)
