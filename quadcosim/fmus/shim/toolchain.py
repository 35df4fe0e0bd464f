"""The C compilers the shim is built with: gcc for linux64, mingw-w64's gcc for win64.

linux64: `$CC` (default gcc), as for the native FMU. win64, a cross-compiler: `$QUADCOSIM_MINGW_CC`
when set (empty: none), else `x86_64-w64-mingw32-gcc` on PATH, else the one `fetch_mingw` unpacked
into the per-user cache. `fetch_mingw` installs nothing: `apt-get download` fetches Debian's
packages (about 45 MB) and `dpkg -x` unpacks them into `<cache>/mingw-w64`, where gcc finds its
own assembler, linker and Windows headers. Only a linux64 host builds the shim: elsewhere, and
without a linux64 compiler, `compilers()` is empty and the FMUs are pythonfmu's as they are.

`python -m quadcosim.fmus.shim.toolchain [--fetch-mingw]` prints the compilers (after fetching).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import fmpy

from ...cache import cache_dir

#: Debian's packages of a C cross-compiler for win64 (gcc and its cc1, binutils, headers and CRT).
MINGW_PACKAGES = (
    "gcc-mingw-w64-x86-64-win32",
    "binutils-mingw-w64-x86-64",
    "mingw-w64-x86-64-dev",
    "mingw-w64-common",
)
MINGW_ON_PATH = "x86_64-w64-mingw32-gcc"


class ToolchainError(RuntimeError):
    """A compiler that cannot be found or fetched (a one-line reason)."""


def mingw_dir() -> Path:
    """Where `fetch_mingw` unpacks mingw-w64: `<cache>/mingw-w64`."""
    return cache_dir() / "mingw-w64"


def _unpacked_mingw(root: Path) -> str | None:
    """The gcc driver under an unpacked `root` (Debian names it x86_64-w64-mingw32-gcc-<N>-win32)."""
    drivers = sorted((root / "usr" / "bin").glob("x86_64-w64-mingw32-gcc-[0-9]*-win32"))
    return str(drivers[-1]) if drivers else None


def mingw_compiler() -> str | None:
    """The win64 C compiler, or None."""
    if "QUADCOSIM_MINGW_CC" in os.environ:
        return shutil.which(os.environ["QUADCOSIM_MINGW_CC"]) if os.environ["QUADCOSIM_MINGW_CC"] else None
    return shutil.which(MINGW_ON_PATH) or _unpacked_mingw(mingw_dir())


def compilers() -> dict[str, str]:
    """{platform: C compiler} of the platforms the shim can be built for here; {} for none."""
    native = shutil.which(os.environ.get("CC", "gcc"))
    if fmpy.platform != "linux64" or native is None:
        return {}
    win64 = mingw_compiler()
    return {"linux64": native} if win64 is None else {"linux64": native, "win64": win64}


def fetch_mingw(folder: Path | None = None) -> str:
    """Unpack Debian's mingw-w64 C compiler into `folder` (default `mingw_dir()`) unless it is
    there already; returns its gcc. Needs apt-get and dpkg, and apt's package lists."""
    folder = mingw_dir() if folder is None else Path(folder)
    if (driver := _unpacked_mingw(folder)) is not None:
        return driver
    for tool in ("apt-get", "dpkg"):
        if shutil.which(tool) is None:
            raise ToolchainError(
                f"fetching mingw-w64 needs {tool} (Debian, Ubuntu), or put {MINGW_ON_PATH} on PATH"
            )
    folder.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".mingw-w64-", dir=folder.parent) as work:
        command = ["apt-get", "download", *MINGW_PACKAGES]
        downloaded = subprocess.run(command, cwd=work, capture_output=True, text=True)
        if downloaded.returncode != 0:
            reason = (downloaded.stderr.strip().splitlines() or [f"exit status {downloaded.returncode}"])[-1]
            raise ToolchainError(f"{' '.join(command)}: {reason} (apt-get update first?)")
        root = Path(work) / "root"
        for deb in sorted(Path(work).glob("*.deb")):
            subprocess.run(["dpkg", "-x", str(deb), str(root)], check=True, capture_output=True)
        if _unpacked_mingw(root) is None:
            raise ToolchainError(f"the packages {', '.join(MINGW_PACKAGES)} hold no x86_64-w64-mingw32-gcc")
        try:
            os.replace(root, folder)
        except OSError:  # another process unpacked it first
            if _unpacked_mingw(folder) is None:
                raise
    return _unpacked_mingw(folder)


def main(argv: list[str] | None = None) -> int:
    """Print the compiler of each platform the shim is built for (after --fetch-mingw, with win64)."""
    parser = argparse.ArgumentParser(
        prog="python -m quadcosim.fmus.shim.toolchain", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--fetch-mingw", action="store_true", help=f"unpack mingw-w64 into {mingw_dir()}")
    args = parser.parse_args(argv)
    try:
        if args.fetch_mingw:
            fetch_mingw()
    except (ToolchainError, subprocess.CalledProcessError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    found = compilers()
    for platform in ("linux64", "win64"):
        print(f"{platform}: {found.get(platform, 'none')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
