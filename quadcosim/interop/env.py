"""The environment a non-Python FMI host needs to load our pythonfmu FMUs on Linux.

A pythonfmu FMU's binary embeds the Python interpreter but does not link libpython: a host that
is not itself Python must preload it (``LD_PRELOAD``). The embedded interpreter must find the
installed packages a slave imports (``PYTHONPATH``: numpy, and pythonfmu, of which an FMU
carries a copy) and, for a relocated installation, its standard library (``PYTHONHOME``).
`quadcosim env` adds where the FMUs are built and unpacked: the per-user cache (``QUADCOSIM_CACHE``),
as one more export line (every line it prints is one).
"""

from __future__ import annotations

import importlib.util
import os
import shlex
import sys
import sysconfig
from collections.abc import Callable, Iterable
from pathlib import Path

from ..cache import ENVIRONMENT_VARIABLE, cache_dir

#: Installed packages a pythonfmu slave may import from outside its resources/.
SLAVE_PACKAGES = ("pythonfmu", "numpy")
PROC_MAPS = Path("/proc/self/maps")


class EnvError(RuntimeError):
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
    """Path of the shared libpython of this interpreter's version, for LD_PRELOAD.

    Looks where sysconfig says it is installed, then at what this process has mapped. Raises
    EnvError when there is none (an interpreter built without --enable-shared and no separate
    libpython package).
    """
    for folder in _library_dirs(config_var):
        for name in _shared_names(config_var):
            if (folder / name).is_file():
                return folder / name
    mapped = _mapped_libpython(maps)
    if mapped is not None:
        return mapped
    static = "" if config_var("Py_ENABLE_SHARED") else " (it is statically linked: Py_ENABLE_SHARED=0)"
    raise EnvError(
        f"no shared libpython found for the Python at {sys.executable}{static}; "
        f"looked for {', '.join(_shared_names(config_var))} in "
        f"{', '.join(map(str, _library_dirs(config_var)))}; use a Python built with "
        f"--enable-shared or install the libpython{sys.version_info.major}."
        f"{sys.version_info.minor} package"
    )


def package_dirs(packages: Iterable[str] = SLAVE_PACKAGES) -> list[Path]:
    """The sys.path folders the given packages are imported from, in order, without repeats."""
    dirs: dict[Path, None] = {}
    for name in packages:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            raise EnvError(f"package {name!r}, which the FMUs import, is not installed for {sys.executable}")
        dirs[Path(next(iter(spec.submodule_search_locations))).parent] = None
    return list(dirs)


def python_home(config_var: Callable[[str], object] = sysconfig.get_config_var) -> str | None:
    """PYTHONHOME for an embedded interpreter, or None when the built-in prefix is right.

    An embedded interpreter looks for its standard library under the prefix it was built with;
    a relocated installation (base_prefix or base_exec_prefix not that prefix) must say where it is.
    """
    prefix, exec_prefix = config_var("prefix"), config_var("exec_prefix")
    if (prefix, exec_prefix) == (sys.base_prefix, sys.base_exec_prefix):
        return None
    if sys.base_exec_prefix == sys.base_prefix:
        return sys.base_prefix
    return f"{sys.base_prefix}{os.pathsep}{sys.base_exec_prefix}"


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
