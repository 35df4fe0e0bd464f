"""The adaptive master's tolerance: every accepted step within it, and the error it leaves against
the reference falling with it (quadcosim/orchestrator/engine/algorithm.py, `Adaptive`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadcosim.api import load_scenario
from quadcosim.orchestrator.engine.algorithm import Adaptive
from quadcosim.orchestrator.engine.execution import Execution
from quadcosim.orchestrator.engine.observer import Recorder
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system
from quadcosim.verification.convergence import STATES, max_errors
from quadcosim.verification.verify import cosimulate, reference_for
from tests.support.small_fmus import build, build_lag

#: A block whose step of h adds c h^6 to y: one step of H and two of H/2 differ by exactly
#: (31/32) c H^6, so the master's error estimate of every step is known. With a sixth power the
#: step controller (made for an error of order H^2) overshoots again and again: steps get rejected.
PROBE = '''
from pythonfmu import Fmi2Slave, Real
from pythonfmu import Fmi2Causality as C
from pythonfmu import Fmi2Variability as V


class QcTestProbe(Fmi2Slave):
    """y grows by c h^6 over a step of h."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.c = 1.0
        self.register_variable(Real("y", causality=C.output))
        self.register_variable(Real("c", causality=C.parameter, variability=V.tunable))

    def do_step(self, t, h):
        self.y += self.c * h**6
        return True
'''
ATOL = 1e-12  # a step of 10 ms has an estimate of 1 (the largest step is 100 ms)


@pytest.fixture(scope="module")
def probed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("probe")
    probe = build(folder / "probe", "qc_test_probe", PROBE, {"y": "rad"}, {"y": []})
    wire = Connection(Endpoint("probe", "y"), Endpoint("sink", "u"))
    system = System("probed", {"probe": probe, "sink": build_lag(folder)}, [wire])
    return check_system(system)


def test_every_accepted_step_has_an_error_estimate_within_the_tolerance(probed):
    recorder = Recorder()
    master = Adaptive(rtol=0.0, atol=ATOL)
    execution = Execution(probed, master, 0.0, 5.0, 1e-3, observers=[recorder])
    outcome = execution.run()
    assert outcome.complete, outcome.error
    time, columns = recorder.columns()
    H = np.diff(time)
    estimate = (31 / 32) * H**6 / ATOL  # |one step of H - two of H/2| / atol, exactly
    assert np.allclose(np.diff(columns["probe.y"]), 2 * (H / 2) ** 6)  # the two half steps were kept
    assert outcome.rejected_steps >= 20, outcome.rejected_steps  # the tolerance did bite
    worst = int(np.argmax(estimate))
    where = f"the step of {H[worst]:.6g} s at t = {time[worst]:.6g} s"
    assert estimate[worst] <= 1.0 + 1e-9, f"{where} was accepted with an estimate of {estimate[worst]:.3g}"
    assert estimate.max() > 0.9  # and the steps were as long as it allows, not needlessly short


#: The largest error of any state against the reference (a rotor speed, rad/s) over the square root
#: of the tolerance (rtol, atol = rtol / 100): the coupling error of a step is of order H^2, so the
#: steps grow as sqrt(tol) and the error with them. Measured: 11.4 (1e-2), 13.4 (1e-3), 14.0 (1e-4);
#: accepting estimates up to 3 gives 16.8 at 1e-2, a tolerance three times looser 22-24.
ERROR_PER_ROOT_TOLERANCE = 16.0
TOLERANCES = (1e-2, 1e-3, 1e-4)


@pytest.mark.slow
def test_the_adaptive_masters_error_against_the_reference_follows_its_tolerance():
    """The hover recovery (feedback, the motors' models switching: steps get rejected) for 2 s."""
    scenario = load_scenario("hover-recovery")
    errors = []
    for rtol in TOLERANCES:
        run = cosimulate(dataclasses.replace(scenario, rtol=rtol, atol=rtol / 100), "adaptive", stop=2.0)
        assert run.result.outcome.rejected_steps > 0
        found = max_errors(run.columns, reference_for(run.prepared, run.result.time), STATES)
        errors.append(max(found.values()))
    per_root = [e / rtol**0.5 for e, rtol in zip(errors, TOLERANCES)]
    assert max(per_root) <= ERROR_PER_ROOT_TOLERANCE, per_root
    order = np.polyfit(np.log(TOLERANCES), np.log(errors), 1)[0]
    assert 0.4 <= order <= 0.6, (order, errors)  # the error follows sqrt(tol): a tighter one buys that
