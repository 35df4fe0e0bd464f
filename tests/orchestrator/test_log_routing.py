"""FMU messages reach the run whose instance logged them, whatever the instances are called
(quadcosim/orchestrator/fmi/instance2.py routes by the handle of each instance's callbacks)."""

from __future__ import annotations

import threading

import pytest

from quadcosim.orchestrator.engine.execution import Instances
from quadcosim.orchestrator.errors import RunError
from quadcosim.orchestrator.fmi import instance2
from quadcosim.orchestrator.fmi.fmu import read_fmu
from quadcosim.orchestrator.runs.simulation import Simulation
from quadcosim.orchestrator.systems.system import check_system
from quadcosim.quadrotor.system import default_system
from tests.support import faults


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return faults.all_fmus(tmp_path_factory.mktemp("native"))


def test_two_runs_with_equal_instance_names_at_once_each_get_their_own_messages():
    """Two Simulations of the default system (both have `controller`), alive at once, each told a
    phase it cannot take, step in two threads together: each error quotes its own value only."""
    checked = check_system(default_system())
    values = {"a": 9, "b": -1}
    sims = {run: Simulation(checked, name=run) for run in values}
    errors: dict[str, str] = {}
    together = threading.Barrier(len(sims))

    def run(name: str) -> None:
        sim = sims[name]
        together.wait()
        sim.advance(0.2)  # good steps first, interleaved with the other thread's
        sim.set("controller.phase_cmd", values[name])
        try:
            sim.advance(0.4)
        except RunError as error:
            errors[name] = str(error)

    threads = [threading.Thread(target=run, args=(name,)) for name in sims]
    try:
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=120)
    finally:
        for sim in sims.values():
            sim.close()
    assert sorted(errors) == ["a", "b"], errors
    for name, other in (("a", "b"), ("b", "a")):
        assert errors[name].startswith("controller: fmi2DoStep at t = 0.2 s returned fmi2Discard")
        assert f"phase_cmd = {values[name]} refused" in errors[name], errors[name]
        assert f"phase_cmd = {values[other]} " not in errors[name], errors[name]


def test_messages_of_an_instance_that_is_gone_reach_no_one(fmus):
    """A freed instance's handle is reused by the next instance, with none of the old messages,
    and the number of callback structs stays that of the instances alive at once."""
    info = read_fmu(fmus["PropulsionNative"])
    instances = Instances()
    first = instances.acquire("same", info, 0.0, 1.0)
    with pytest.raises(RunError, match="V_max = -1"):
        first.set_value("V_max", -1.0)
    handle = first._callbacks.componentEnvironment
    made = len(instance2._MADE)
    instances.release(first)
    second = instances.acquire("same", info, 0.0, 1.0)
    try:
        assert second._callbacks.componentEnvironment == handle  # the struct came back from the pool
        assert len(instance2._MADE) == made
        assert not any("V_max" in text for _, text in second.messages)
        with pytest.raises(RunError, match="V_max = -2"):
            second.set_value("V_max", -2.0)
        assert not any("V_max = -1" in text for _, text in second.messages)
    finally:
        instances.release(second)
