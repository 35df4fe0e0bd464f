"""FMI 3.0 in the other engines, as docs/interop.md's FMI version table says: Ecos replays our FMI 3.0
quadrotor archive as our Jacobi master does, and some FMI 3.0 types of the C FMU Types3 but not all;
libcosim crashes on an FMI 3.0 FMU; fmpy's SSP simulator loads every component as FMI 2.0.

Each limit is held by a test, so that the table is told when a peer moves on."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

import quadcosim
from quadcosim.cli import main
from quadcosim.fmus.build import ensure_built
from quadcosim.orchestrator.systems.ssp import (
    PARAMETER_SET_NAME,
    Experiment,
    read_experiment,
    read_ssp,
    write_ssp,
)
from quadcosim.orchestrator.systems.system import System, check_system
from tests.interop.test_ecos import REPLAY, ecos, needs_ecos
from tests.support import c_fmus3

TYPES3 = c_fmus3.TYPES3_START


@pytest.mark.slow
@pytest.mark.peers
@needs_ecos
def test_ecos_replays_the_quadrotor_of_fmi3_blocks_as_our_jacobi_master(tmp_path):
    fmus3 = ensure_built(fmi=3)
    archive = tmp_path / "fmi3.ssp"
    replace = [f"--replace={i}={fmus3[n]}" for i, n in (("controller", "Controller"), ("propulsion",
               "Propulsion"), ("body", "RigidBody"))]  # fmt: skip
    assert main(["export-ssp", str(archive), "--scenario", "hover-recovery", *replace]) == 0
    experiment = read_experiment(archive)
    ours = quadcosim.run("hover-recovery", master="jacobi")  # as test_ecos.py's FMI 2.0 archive: 10 s
    infos = check_system(read_ssp(archive)).infos
    names = [f"{name}.{v.name}" for name, info in infos.items() for v in info.outputs if v.type == "Float64"]
    assert len(names) == 28  # every Real output of the three
    theirs = ecos(archive, names, experiment.step, 10_000, PARAMETER_SET_NAME)
    assert theirs["time"] == pytest.approx(10.0, abs=1e-9)
    worst = max(abs(theirs["values"][n] - ours[n][-1]) for n in names)
    assert worst < 1e-9, worst


ECOS_TYPES = """
import json, sys
sys.path.insert(0, sys.argv[3])
from ecos_replay import load_ecospy
sim = load_ecospy()(ssp_path=sys.argv[1], step_size=0.125)
assert sim.init()
sim.step(2)
get = {"real": sim.get_real, "integer": sim.get_integer, "bool": sim.get_bool, "string": sim.get_string}
print(json.dumps({name: get[kind]("a::" + name) for name, kind in json.loads(sys.argv[2]).items()}))
"""


@pytest.mark.slow
@pytest.mark.peers
@needs_ecos
def test_ecos_reads_some_fmi3_types_right_and_not_others(tmp_path):
    archive = write_ssp(check_system(System("t", {"a": c_fmus3.build_types3()}, [])), tmp_path / "t.ssp",
                        experiment=Experiment(1.0, 0.125))  # fmt: skip
    asked = {"f64_out": "real", "i32_out": "integer", "b_out": "bool", "f32_out": "real", "u8_out": "integer",
             "i64_out": "integer", "s_out": "string"}  # fmt: skip
    command = [sys.executable, "-c", ECOS_TYPES, str(archive), json.dumps(asked), str(REPLAY.parent)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    got = json.loads(done.stdout.splitlines()[-1])
    right = {
        "f64_out": 0.25 + 0.25,
        "i32_out": TYPES3["i32_in"] ^ 2,
        "b_out": TYPES3["b_in"],
    }  # at t = 0.25 s
    assert {name: got[name] for name in right} == right
    wrong = {
        "f32_out": 0.75,
        "u8_out": TYPES3["u8_in"] ^ 2,
        "i64_out": TYPES3["i64_in"] ^ 2,
        "s_out": "step 2",
    }
    assert all(got[name] != value for name, value in wrong.items()), got  # measured: each differs
    assert "Variable named 'e_in' is of unsupported type, skipping." in done.stdout + done.stderr


LIBCOSIM = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
execution = CosimExecution.from_step_size(step_size=1_000_000)
print("adding", flush=True)
execution.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="x"))
print("added", flush=True)
"""


@pytest.mark.peers
@pytest.mark.parametrize("fmu", ["Types3", "Propulsion"])
def test_libcosim_crashes_on_an_fmi3_fmu(tmp_path, fmu):
    pytest.importorskip("libcosimpy")
    path = c_fmus3.build_types3() if fmu == "Types3" else ensure_built(fmi=3)["Propulsion"]
    done = subprocess.run(
        [sys.executable, "-c", LIBCOSIM, str(path)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == -11 and done.stdout.startswith("adding\n")  # SIGSEGV in add_local_slave
    assert "added" not in done.stdout


FMPY_SSP = """
import sys
from fmpy.ssp.simulation import simulate_ssp
try:
    simulate_ssp(sys.argv[1], stop_time=0.01, step_size=0.001)
except Exception as error:
    print(error)
"""


@pytest.mark.slow
def test_fmpys_ssp_simulator_loads_an_fmi3_component_as_fmi2(tmp_path):
    """In a process of its own: fmpy leaves the components it loaded before the failure instantiated."""
    fmus3 = ensure_built(fmi=3)
    archive = tmp_path / "q3.ssp"
    replace = [f"--replace=propulsion={fmus3['Propulsion']}"]
    assert main(["export-ssp", str(archive), "--scenario", "hover", *replace]) == 0
    done = subprocess.run(
        [sys.executable, "-c", FMPY_SSP, str(archive)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0
    assert re.search(r"Cannot find shared library .*/binaries/linux64/Propulsion\.so", done.stdout), (
        done.stdout
    )
