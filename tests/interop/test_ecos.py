"""Our SSP archives replayed by Ecos (ecospy, a C++ co-simulation engine) equal our Jacobi master.

Ecos applies an archive's parameter bindings only for the set named at `init` (its
`init(parameter_set=NAME)`, `ecos simulate --parameterSet NAME`), and with a plain `init()` none
at all, whatever the names: we name every set `initialValues`, so that one choice applies every
component's values. Its fixed-step algorithm is Jacobi, like `--master jacobi`.

ecospy's wheel needs libtbb.so.12, which the `tbb` wheel of the test extra brings into the
environment's `lib/`: nothing is installed system-wide and nothing is downloaded. Ecos runs in a
subprocess (ecos_replay.py), which loads that library before ecospy.
"""

from __future__ import annotations

import importlib.util
import json
import platform
import subprocess
import sys
from pathlib import Path

import pytest

import quadcosim
from quadcosim.cli import main
from quadcosim.orchestrator.systems.ssp import PARAMETER_SET_NAME, read_experiment, read_ssp
from quadcosim.orchestrator.systems.system import check_system
from tests.interop.ecos_replay import libtbb

REPLAY = Path(__file__).with_name("ecos_replay.py")
TEST_EXTRA = "pip install -e '.[test]'"


def ecos_missing() -> str | None:
    """Why Ecos cannot run here, or None."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        return "ecospy's wheel carries Ecos for linux x86_64 (and Windows) only"
    if importlib.util.find_spec("ecospy") is None:
        return f"no ecospy: {TEST_EXTRA}"
    if libtbb() is None:
        return f"no libtbb.so.12 for ecospy (the tbb wheel): {TEST_EXTRA}"
    return None


#: Skips a test of Ecos where it cannot run, saying why.
needs_ecos = pytest.mark.skipif(ecos_missing() is not None, reason=str(ecos_missing()))
pytestmark = [needs_ecos, pytest.mark.slow, pytest.mark.peers]


def ecos(archive: Path, names, step: float, steps: int, parameter_set=None) -> dict:
    """{"time": t, "values": {name: value}} after `steps` steps of Ecos on `archive`."""
    command = [sys.executable, str(REPLAY), str(archive), repr(step), str(steps)]
    command += [parameter_set] if parameter_set else []
    done = subprocess.run(command, input="\n".join(names), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


def real_outputs(archive: Path) -> list[str]:
    """`instance.variable` of every Real output of the archive's system."""
    checked = check_system(read_ssp(archive))
    return [
        f"{name}.{v.name}" for name, info in checked.infos.items() for v in info.outputs if v.type == "Real"
    ]


def test_the_default_system_with_a_plain_init_equals_our_jacobi_master(tmp_path):
    archive = tmp_path / "quadrotor.ssp"
    assert main(["export-ssp", str(archive)]) == 0
    experiment = read_experiment(archive)
    steps = 2000
    scenario = tmp_path / "free.toml"
    scenario.write_text(
        f'description = "the system as it is"\nstop_time = {steps * experiment.step!r}\n'
        f"step = {experiment.step!r}\n"
    )
    ours = quadcosim.run(scenario, system=archive, master="jacobi")
    names = real_outputs(archive)
    theirs = ecos(archive, names, experiment.step, steps)
    assert theirs["time"] == pytest.approx(ours.time[-1], abs=1e-9)
    moving = [n for n in names if abs(ours[n][-1]) > 1e-3]
    assert len(moving) >= 8, "the default system should move: rotor speeds, voltages, height"
    worst = max(abs(theirs["values"][n] - ours[n][-1]) for n in names)
    assert worst < 1e-9, worst


@pytest.mark.parametrize("where", ["inline", "--ssv"])
def test_the_hover_recovery_replayed_from_its_archive_equals_our_jacobi_master(tmp_path, where):
    archive = tmp_path / "hover-recovery.ssp"
    command = ["export-ssp", str(archive), "--scenario", "hover-recovery"]
    assert main(command + (["--ssv"] if where == "--ssv" else [])) == 0
    experiment = read_experiment(archive)
    assert (experiment.start, experiment.stop, experiment.step) == (0.0, 10.0, 0.001)
    ours = quadcosim.run("hover-recovery", master="jacobi")
    names = real_outputs(archive)
    steps = round(experiment.stop / experiment.step)
    theirs = ecos(archive, names, experiment.step, steps, PARAMETER_SET_NAME)
    assert theirs["time"] == pytest.approx(10.0, abs=1e-9) and ours.time[-1] == 10.0
    assert abs(theirs["values"]["body.phi"] - ours["body.phi"][0]) > 0.17, "the tilt must have levelled out"
    worst = max(abs(theirs["values"][n] - ours[n][-1]) for n in names)
    assert worst < 1e-9, worst
