"""C sources of the master compiled into the per-user cache on first use (the kernel, the CSV writer)."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..cache import cache_dir


def build_library(source: Path) -> Path:
    """The C file `source` compiled into a shared library in the cache, once.

    The library is `<cache>/kernel/<hash of the source>/lib<name>.so`, built atomically: parallel
    processes may build it at once.

    Parameters:
        source: the C file.

    Returns:
        The path of the shared library.

    Raises:
        OSError: there is no compiler, or it fails.
    """
    folder = cache_dir() / "kernel" / hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    target = folder / f"lib{source.stem}.so"
    if target.is_file():
        return target
    compiler = os.environ.get("CC") or "cc"
    if shutil.which(compiler) is None:
        raise OSError(f"no C compiler {compiler!r} on PATH")
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        built = Path(tmp) / target.name
        command = [compiler, "-O2", "-fPIC", "-shared", "-ffp-contract=off", str(source), "-o", str(built)]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise OSError(f"{' '.join(command)}: {done.stderr.strip()}")
        os.replace(built, target)
    return target
