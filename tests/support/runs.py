"""Runs of the quadrotor's scenarios for the tests: their start values, by name, and their errors."""

from __future__ import annotations

from quadcosim.orchestrator.results.result import Result
from quadcosim.orchestrator.runs.prepare import Prepared, RunOptions, prepare
from quadcosim.orchestrator.runs.scenario import Scenario
from quadcosim.quadrotor import QUADROTOR
from quadcosim.verification.convergence import max_errors
from quadcosim.verification.verify import group_errors, reference_for


def start_values(scenario: Scenario, checked=None, **options) -> dict[str, object]:
    """`instance.variable` -> the value a run of `scenario` sets: the trim's, then [parameters]."""
    prepared = prepare(scenario, RunOptions(**options), checked, QUADROTOR)
    return {str(end): value for end, value in prepared.start_values.items()}


def true_errors(prepared: Prepared, result: Result) -> dict[str, float]:
    """Largest error of each group of states (verification.verify.GROUPS) of a run against the
    reference solution on its own points [each group's unit]."""
    reference = reference_for(prepared, result.time)
    return group_errors(max_errors({"time": result.time, **result.columns}, reference))
