"""Our SSP archives replayed by libcosim (libcosimpy), which reads them with no code of ours.

libcosim takes the communication step from the DefaultExperiment's OSP annotation (no step is
given here) and applies each component's first parameter set when none is named. Its fixed-step
algorithm is Jacobi, like `--master jacobi`; it counts time in integer nanoseconds.
"""

from __future__ import annotations

import pytest

import quadcosim
from quadcosim.cli import main
from quadcosim.orchestrator.systems.ssp import read_experiment

pytest.importorskip("libcosimpy")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.peers]  # libcosim


def replay(archive, stop: float) -> dict[str, float]:
    """`instance.variable` -> value at `stop` of every Real variable, libcosim on the archive."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(archive))  # the step from the archive
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(round(stop * 1e9))
    assert execution.status().current_time == round(stop * 1e9)
    values = {}
    for slave in execution.slave_infos():
        reals = [v for v in execution.slave_variables(slave.index) if v.type == CosimVariableType.REAL.value]
        found = observer.last_real_values(slave.index, [v.reference for v in reals])
        values.update({f"{slave.name.decode()}.{v.name.decode()}": x for v, x in zip(reals, found)})
    return values


def test_the_hover_recovery_replayed_from_its_archive_equals_our_jacobi_master(tmp_path):
    archive = tmp_path / "hover-recovery.ssp"
    assert main(["export-ssp", str(archive), "--scenario", "hover-recovery"]) == 0
    theirs = replay(archive, read_experiment(archive).stop)
    ours = quadcosim.run("hover-recovery", master="jacobi")
    compared = [name for name in ours.columns if name in theirs]
    assert len(compared) >= 24, compared
    assert theirs["body.z0"] == 1.0 and theirs["propulsion.w1_0"] > 200.0  # the bindings applied
    worst = max(abs(theirs[name] - ours[name][-1]) for name in compared)
    assert worst < 1e-9, worst
