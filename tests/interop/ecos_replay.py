"""Run an SSP archive in Ecos (ecospy) and print the named variables at the end, as JSON.

    python ecos_replay.py ARCHIVE STEP STEPS [PARAMETER_SET] < names (one instance.variable a line)

Ecos's own in-process FMU mode (no proxyfmu), a plain `init()` unless a parameter set is named.
ecospy's library needs libtbb.so.12, which the `tbb` wheel (the test extra) puts into the
environment's `lib/`, outside the loader's search path: `load_ecospy` loads it first, globally,
so that ecospy's library finds it already there. A script of its own, so that Ecos, its threads
and the FMUs it loads stay out of pytest's process.
"""

import ctypes
import importlib.metadata
import json
import sys
from pathlib import Path


def libtbb() -> Path | None:
    """libtbb.so.12 of the installed `tbb` distribution, or None when it is not installed."""
    try:
        files = importlib.metadata.files("tbb") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    found = [Path(file.locate()).resolve() for file in files if file.name == "libtbb.so.12"]
    return next((path for path in found if path.is_file()), None)


def load_ecospy():
    """ecospy's EcosSimulation, after loading the `tbb` wheel's libtbb.so.12 (RTLD_GLOBAL)."""
    library = libtbb()
    if library is None:
        raise SystemExit("ecospy needs libtbb.so.12: pip install tbb (in the test extra)")
    ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)
    from ecospy import EcosSimulation

    return EcosSimulation


def main(archive: str, step: str, steps: str, parameter_set: str | None = None) -> None:
    """Print {"time": t, "values": {name: value}} after `steps` steps of `step` seconds."""
    names = sys.stdin.read().split()
    simulation = load_ecospy()(ssp_path=archive, step_size=float(step))
    if not simulation.init(parameter_set=parameter_set):
        raise SystemExit("Ecos: init failed")
    simulation.step(int(steps))
    values = {name: simulation.get_real(name.replace(".", "::", 1)) for name in names}
    simulation.terminate()
    print(json.dumps({"time": simulation.get_time(), "values": values}))


if __name__ == "__main__":
    main(*sys.argv[1:])
