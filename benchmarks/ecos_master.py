"""(f) Ecos (ecospy, a C++ co-simulation engine) on the same FMU files, from our exported SSP.

The hover recovery is written by `quadcosim export-ssp --scenario hover-recovery` (its start values
as the one parameter set `initialValues`, which Ecos applies at init); Ecos's fixed-step algorithm
is Jacobi, so its end state is compared with our Jacobi master's. It records nothing. ecospy's
wheel needs libtbb.so.12: where the machine lacks it, Debian's libtbb12 package is unpacked into
the cache (`apt-get download`, `dpkg -x`; never installed) and Ecos runs in a subprocess
(ecos_step.py) with LD_LIBRARY_PATH pointing there. The subprocess inherits the CPU this process
is pinned to, so Ecos's worker threads share that one CPU.
"""

from __future__ import annotations

import ctypes.util
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from quadcosim.cache import cache_dir
from quadcosim.orchestrator.systems.ssp import PARAMETER_SET_NAME

from .workload import SCENARIO, STEP, STEPS, prepared

HERE = Path(__file__).resolve().parent


class EcosUnavailable(RuntimeError):
    """Ecos cannot run here; the message says exactly why."""


def libtbb() -> Path | None:
    """The folder of a libtbb.so.12 to put on LD_LIBRARY_PATH; None when the system has one."""
    if ctypes.util.find_library("tbb"):
        return None
    folder = cache_dir() / "tbb"
    found = sorted(folder.rglob("libtbb.so.12"))
    if found:
        return found[0].parent
    if shutil.which("apt-get") is None or shutil.which("dpkg") is None:
        raise EcosUnavailable("ecospy needs libtbb.so.12; no apt-get/dpkg to unpack Debian's libtbb12")
    with tempfile.TemporaryDirectory() as tmp:
        done = subprocess.run(["apt-get", "download", "libtbb12"], cwd=tmp, capture_output=True, text=True)
        if done.returncode != 0:
            raise EcosUnavailable(f"`apt-get download libtbb12` failed: {done.stderr.strip()[-300:]}")
        (deb,) = Path(tmp).glob("libtbb12_*.deb")
        subprocess.run(["dpkg", "-x", str(deb), str(folder)], check=True, capture_output=True)
    return sorted(folder.rglob("libtbb.so.12"))[0].parent


class Ecos:
    """The exported archive and the environment Ecos runs in, made once for all rounds."""

    def __init__(self, folder: Path):
        if importlib.util.find_spec("ecospy") is None:
            raise EcosUnavailable("ecospy is not installed (pip install -e '.[test]')")
        tbb = libtbb()
        self.env = dict(os.environ)
        if tbb is not None:
            self.env["LD_LIBRARY_PATH"] = os.pathsep.join(
                filter(None, [str(tbb), os.environ.get("LD_LIBRARY_PATH")])
            )
        self.archive = folder / f"{SCENARIO}.ssp"
        command = [sys.executable, "-m", "quadcosim", "export-ssp", str(self.archive), "--scenario", SCENARIO]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise EcosUnavailable(f"export-ssp failed: {done.stderr.strip()}")
        body = prepared().checked.infos["body"]
        self.names = [f"body.{v.name}" for v in body.outputs if v.type == "Real"]

    def run(self) -> dict:
        """One 10 s run: {'loop_s', 'cpu_s' of Ecos's step (its threads included), 'final'}."""
        command = [sys.executable, str(HERE / "ecos_step.py"), str(self.archive), repr(STEP), str(STEPS)]
        done = subprocess.run(
            command + [PARAMETER_SET_NAME],
            input="\n".join(self.names),
            env=self.env,
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise RuntimeError(f"Ecos failed: {done.stderr.strip()[-2000:]}")
        return json.loads(done.stdout.strip().splitlines()[-1])
