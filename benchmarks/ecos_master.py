"""(f) Ecos (ecospy, a C++ co-simulation engine) on the same FMU files, from our exported SSP.

The hover recovery is written by `quadcosim export-ssp --scenario hover-recovery` (its start values
as the one parameter set `initialValues`, which Ecos applies at init); Ecos's fixed-step algorithm
is Jacobi, so its end state is compared with our Jacobi master's. It records nothing. ecospy's
wheel needs libtbb.so.12, which the `tbb` wheel of the test extra puts in the venv: Ecos runs in
a subprocess (ecos_step.py) with LD_LIBRARY_PATH pointing at its folder. The subprocess inherits
the CPU this process is pinned to, so Ecos's worker threads share that one CPU.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

from quadcosim.orchestrator.systems.ssp import PARAMETER_SET_NAME
from tests.interop import ecos_replay

from .workload import SCENARIO, STEP, STEPS, prepared

HERE = Path(__file__).resolve().parent


class EcosUnavailable(RuntimeError):
    """Ecos cannot run here; the message says exactly why."""


def libtbb() -> Path:
    """The folder of the `tbb` wheel's libtbb.so.12, to put on LD_LIBRARY_PATH."""
    library = ecos_replay.libtbb()
    if library is None:
        raise EcosUnavailable("ecospy needs libtbb.so.12: pip install tbb (in the test extra)")
    return library.parent


class Ecos:
    """The exported archive and the environment Ecos runs in, made once for all rounds."""

    def __init__(self, folder: Path, replace: dict[str, Path] | None = None):
        """`folder`: where the archive is written; `replace`: instance -> another FMU for it (the
        native twins), as `quadcosim export-ssp --replace`."""
        if importlib.util.find_spec("ecospy") is None:
            raise EcosUnavailable("ecospy is not installed (pip install -e '.[test]')")
        self.env = dict(os.environ)
        self.env["LD_LIBRARY_PATH"] = os.pathsep.join(
            filter(None, [str(libtbb()), os.environ.get("LD_LIBRARY_PATH")])
        )
        self.archive = folder / f"{SCENARIO}.ssp"
        command = [sys.executable, "-m", "quadcosim", "export-ssp", str(self.archive), "--scenario", SCENARIO]
        for instance, fmu in (replace or {}).items():
            command += ["--replace", f"{instance}={fmu}"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise EcosUnavailable(f"export-ssp failed: {done.stderr.strip()}")
        body = prepared(replace=replace).checked.infos["body"]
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
