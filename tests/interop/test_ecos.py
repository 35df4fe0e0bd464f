"""Our SSP archives replayed by Ecos (ecospy, a C++ co-simulation engine) equal our Jacobi master.

Ecos applies an archive's parameter bindings only for the set named at `init` (its
`init(parameter_set=NAME)`, `ecos simulate --parameterSet NAME`), and with a plain `init()` none
at all, whatever the names: we name every set `initialValues`, so that one choice applies every
component's values. Its fixed-step algorithm is Jacobi, like `--master jacobi`.

ecospy's wheel needs libtbb.so.12, which this machine lacks: the `libtbb` fixture unpacks
Debian's libtbb12 package into pytest's cache folder (apt-get download and dpkg -x, never an
installation) and Ecos runs in a subprocess (ecos_replay.py) with LD_LIBRARY_PATH pointing there.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import quadcosim
from quadcosim.cli import main
from quadcosim.orchestrator.systems.ssp import PARAMETER_SET_NAME, read_experiment, read_ssp
from quadcosim.orchestrator.systems.system import check_system

REPLAY = Path(__file__).with_name("ecos_replay.py")

pytestmark = pytest.mark.skipif(
    sys.platform != "linux" or platform.machine() != "x86_64",
    reason="ecospy's wheel carries Ecos for linux x86_64 (and Windows) only",
)


def _apt_download(folder: str) -> subprocess.CompletedProcess:
    command = ["apt-get", "download", "libtbb12"]
    return subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="session")
def libtbb(request) -> Path:
    """The folder of Debian's libtbb.so.12, unpacked once into pytest's cache (not installed)."""
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy is not installed: pip install -e '.[test]'")
    folder = request.config.cache.mkdir("libtbb12")
    found = sorted(folder.rglob("libtbb.so.12"))
    if found:
        return found[0].parent
    if shutil.which("apt-get") is None or shutil.which("dpkg") is None:
        pytest.skip(
            "ecospy needs libtbb.so.12, which this test takes from Debian's libtbb12: no apt-get here"
        )
    with tempfile.TemporaryDirectory() as tmp:
        done = _apt_download(tmp)
        if done.returncode != 0 and os.geteuid() == 0:  # no or an old package list: fetch it once
            subprocess.run(["apt-get", "update"], capture_output=True, timeout=600)
            done = _apt_download(tmp)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["no message"])[-1]
            pytest.skip(f"ecospy needs libtbb.so.12: `apt-get download libtbb12` failed: {last}")
        (deb,) = Path(tmp).glob("libtbb12_*.deb")
        subprocess.run(["dpkg", "-x", str(deb), str(folder)], check=True, capture_output=True)
    return sorted(folder.rglob("libtbb.so.12"))[0].parent


def ecos(libtbb: Path, archive: Path, names, step: float, steps: int, parameter_set=None) -> dict:
    """{"time": t, "values": {name: value}} after `steps` steps of Ecos on `archive`."""
    env = {
        **os.environ,
        "LD_LIBRARY_PATH": os.pathsep.join(filter(None, [str(libtbb), os.environ.get("LD_LIBRARY_PATH")])),
    }
    command = [sys.executable, str(REPLAY), str(archive), repr(step), str(steps)]
    command += [parameter_set] if parameter_set else []
    done = subprocess.run(
        command, input="\n".join(names), env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


def real_outputs(archive: Path) -> list[str]:
    """`instance.variable` of every Real output of the archive's system."""
    checked = check_system(read_ssp(archive))
    return [
        f"{name}.{v.name}" for name, info in checked.infos.items() for v in info.outputs if v.type == "Real"
    ]


def test_the_default_system_with_a_plain_init_equals_our_jacobi_master(libtbb, tmp_path):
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
    theirs = ecos(libtbb, archive, names, experiment.step, steps)
    assert theirs["time"] == pytest.approx(ours.time[-1], abs=1e-9)
    moving = [n for n in names if abs(ours[n][-1]) > 1e-3]
    assert len(moving) >= 8, "the default system should move: rotor speeds, voltages, height"
    worst = max(abs(theirs["values"][n] - ours[n][-1]) for n in names)
    assert worst < 1e-9, worst


@pytest.mark.parametrize("where", ["inline", "--ssv"])
def test_the_hover_recovery_replayed_from_its_archive_equals_our_jacobi_master(libtbb, tmp_path, where):
    archive = tmp_path / "hover-recovery.ssp"
    command = ["export-ssp", str(archive), "--scenario", "hover-recovery"]
    assert main(command + (["--ssv"] if where == "--ssv" else [])) == 0
    experiment = read_experiment(archive)
    assert (experiment.start, experiment.stop, experiment.step) == (0.0, 10.0, 0.001)
    ours = quadcosim.run("hover-recovery", master="jacobi")
    names = real_outputs(archive)
    steps = round(experiment.stop / experiment.step)
    theirs = ecos(libtbb, archive, names, experiment.step, steps, PARAMETER_SET_NAME)
    assert theirs["time"] == pytest.approx(10.0, abs=1e-9) and ours.time[-1] == 10.0
    assert abs(theirs["values"]["body.phi"] - ours["body.phi"][0]) > 0.17, "the tilt must have levelled out"
    worst = max(abs(theirs["values"][n] - ours[n][-1]) for n in names)
    assert worst < 1e-9, worst
