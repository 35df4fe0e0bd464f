"""fmpy's own SSP simulator (fmpy.ssp.simulation.simulate_ssp, fmpy 0.3.32) on our archives.

It reads them (its reader validates them against the SSP 1.0 schemas: tests/orchestrator/
test_ssp.py), but it cannot replay them: it starts every connector at 0.0 instead of the FMUs'
values after initialisation, so the propulsion gets phase 0, which is no movement phase, at its
first doStep and refuses it (fmi2Discard); it feeds an input that no connection drives from the
source of the input declared before it (and fails when there is none); and it applies none of an
archive's parameter bindings and ignores its DefaultExperiment (1 s in steps of 1/100 of that
unless told). docs/interop.md says so; these tests hold each of those limits, so a fixed fmpy
shows here first.

Each run is a subprocess with TMPDIR in the test's folder: simulate_ssp unpacks the archive and
every FMU into temporary folders that it keeps when a step fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import fmpy
import pytest
from fmpy.ssp.simulation import add_path
from fmpy.ssp.ssd import get_connections, read_ssd

from quadcosim.cli import main
from quadcosim.orchestrator.runs.prepare import RunOptions, load_system
from quadcosim.orchestrator.systems.ssp import Experiment, read_experiment, write_ssp
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system
from quadcosim.quadrotor import QUADROTOR
from tests.support.small_fmus import build_lag

pytestmark = pytest.mark.skipif(
    fmpy.__version__ != "0.3.32", reason="the limits of fmpy 0.3.32's simulate_ssp"
)

#: Runs simulate_ssp(ARCHIVE, **KWARGS) and prints, as JSON, either the failing doStep (component,
#: time, inputs) or the result's time column and one column's values.
SCRIPT = """
import json, sys
import fmpy.ssp.simulation as simulation

archive, kwargs, column = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
step = simulation.do_step


def do_step(component, time, step_size):
    try:
        step(component, time, step_size)
    except Exception as error:
        inputs = {c.name: c.value for c in component.connectors if c.kind == "input"}
        print(json.dumps({"failed": component.name, "time": time, "inputs": inputs, "error": str(error)}))
        raise SystemExit(0)


simulation.do_step = do_step
result = simulation.simulate_ssp(archive, **kwargs)
print(json.dumps({"time": result["time"].tolist(), "values": result[column].tolist()}))
"""


def simulate_ssp(archive, tmp_path, column: str, **kwargs) -> dict:
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    command = [sys.executable, "-c", SCRIPT, str(archive), json.dumps(kwargs), column]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.slow
def test_simulate_ssp_stops_at_the_first_step_of_our_system_on_phase_0(tmp_path):
    archive = tmp_path / "quadrotor.ssp"
    assert main(["export-ssp", str(archive)]) == 0
    experiment = read_experiment(archive)
    outcome = simulate_ssp(archive, tmp_path, "body.z", stop_time=experiment.stop, step_size=experiment.step)
    assert outcome["failed"] == "propulsion" and outcome["time"] == 0.0
    assert outcome["inputs"]["phase"] == 0.0  # every connector starts at 0.0; phases are 1..8
    assert "fmi2DoStep failed with status 2 (discard)" in outcome["error"]


def connections(archive) -> dict[str, str]:
    """Input -> the output simulate_ssp feeds it from, as fmpy's SSP reader resolves them."""
    ssd = read_ssd(str(archive))
    add_path(ssd.system)
    return {end.path: start.path for start, end in get_connections(ssd.system)}


def test_simulate_ssp_feeds_an_unconnected_input_from_the_source_of_the_input_before_it(tmp_path):
    archive = tmp_path / "quadrotor.ssp"
    assert main(["export-ssp", str(archive)]) == 0
    fed = connections(archive)
    assert fed["controller.psi_dot"] == "body.psi_dot"
    assert fed["controller.phi_ref"] == "body.psi_dot"  # connected to nothing in the archive
    quadrotor = load_system(RunOptions(), QUADROTOR).system
    body = System("body", {"body": quadrotor.instances["body"]}, [])  # w1, its first input, is free
    with pytest.raises(UnboundLocalError):
        connections(write_ssp(check_system(body), tmp_path / "body.ssp"))


def test_simulate_ssp_applies_no_binding_and_ignores_the_default_experiment(tmp_path):
    """A system it can run, two lags in a loop: a starts at y0 = 1 by its binding; 10 s at 1 ms."""
    lag = build_lag(tmp_path / "fmus")
    loop = System(
        "loop",
        {"a": lag, "b": lag},
        [
            Connection(Endpoint("a", "y"), Endpoint("b", "u")),
            Connection(Endpoint("b", "y"), Endpoint("a", "u")),
        ],
        {"a": {"y0": 1.0}},
    )
    archive = write_ssp(check_system(loop), tmp_path / "loop.ssp", experiment=Experiment(10.0, 0.001))
    outcome = simulate_ssp(archive, tmp_path, "a.y")
    assert "failed" not in outcome
    assert len(outcome["time"]) == 100 and outcome["time"][-1] == pytest.approx(0.99)  # 1 s in 0.01 s
    assert outcome["values"] == [0.0] * 100  # from y0 = 0, not 1: the binding is not applied
