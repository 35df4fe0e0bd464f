"""A run's own error estimate (`--estimate-error`, quadcosim/orchestrator/results/richardson.py) against its
true error,
the distance to the reference solution.

What would make these fail: a factor for the wrong order (2 instead of 1 halves the estimate, 1
instead of 2 inflates it by 1.5x: the order-2 case sits near the bounds), the finer run at another
step or its points taken off the run's grid (the estimate is then the solution's own change), the
estimate of one column given to another, or a master without a fixed step accepted.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import quadcosim
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.results.richardson import coupling_order, estimate, summary
from quadcosim.orchestrator.runs.prepare import RunOptions, load_system, prepare
from quadcosim.orchestrator.runs.run import execute
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR
from quadcosim.verification.verify import group_errors
from tests.support.runs import true_errors

pytestmark = pytest.mark.slow  # every scenario at two steps


@pytest.fixture(scope="module")
def checked():
    return load_system(RunOptions(), QUADROTOR, load_scenario("hover-recovery", QUADROTOR))


@pytest.mark.parametrize(
    "master, coupling, step",
    [
        ("gauss-seidel", "constant", 1e-3),
        ("gauss-seidel", "constant", 4e-3),
        ("jacobi", "constant", 1e-3),
        ("gauss-seidel", "derivatives", 1e-3),
    ],
)
def test_the_estimate_of_each_group_of_states_is_within_a_factor_2_of_its_true_error(
    checked, master, coupling, step
):
    scenario = load_scenario("hover-recovery", QUADROTOR)
    options = RunOptions(step=step, stop=0.5, master=master, coupling=coupling, estimate_error=True)
    prepared = prepare(scenario, options, checked, QUADROTOR)
    result = execute(prepared)
    assert result.complete and result.error_estimate["finer_step"] == step / 2
    assert result.error_estimate["order"] == (2 if coupling == "derivatives" else 1)
    true = true_errors(prepared, result)
    estimated = group_errors(result.error_estimate["max_abs"])
    ratios = {group: estimated[group] / true[group] for group in true}
    assert all(0.5 <= r <= 2.0 for r in ratios.values()), ratios


def test_the_estimate_is_the_factor_of_the_order_times_the_largest_difference_on_the_runs_points():
    """Two made-up results: the finer one has twice the points; x_h - x_h/2 is largest (0.3) at
    t = 0.5, a point of the finer run only off the coarser grid would miss."""
    from quadcosim.orchestrator.results.outcome import Outcome
    from quadcosim.orchestrator.results.result import Result

    def result(time, phi):
        columns = {"body.phi": np.asarray(phi, dtype=float), "body.mode": np.zeros(len(time), dtype=np.int32)}
        return Result("r", "", np.asarray(time, dtype=float), columns, {}, Outcome(complete=True))

    coarse = result([0.0, 0.5, 1.0], [0.0, 1.3, 2.0])
    fine = result([0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 9.0, 1.0, 9.0, 2.1])
    assert estimate(coarse, fine, 1) == pytest.approx({"body.phi": 2 * 0.3})
    assert estimate(coarse, fine, 2) == pytest.approx({"body.phi": 4 / 3 * 0.3})  # no Integer column
    with pytest.raises(ValueError, match="does not pass through every point"):
        estimate(fine, coarse, 1)
    assert coupling_order("gauss-seidel", "derivatives", ["a -> b"]) == 2
    assert (
        coupling_order("gauss-seidel", "derivatives", [])
        == coupling_order("jacobi", "derivatives", ["a"])
        == 1
    )
    lines = summary({"body.phi": 1e-4, "body.theta": 3e-4, "propulsion.w1": 2.0}, {"body.phi": "rad",
                    "body.theta": "rad", "propulsion.w1": "rad/s"})  # fmt: skip
    assert lines == ["rad: 3.00e-04 in body.theta (largest of 2)", "rad/s: 2.00e+00 in propulsion.w1"]


def test_the_adaptive_master_refuses_it_in_one_line():
    with pytest.raises(UserError, match=r"estimate_error=True .* needs a fixed step"):
        quadcosim.run("hover-recovery", master="adaptive", estimate_error=True)


def test_the_command_line_writes_it_into_the_json_and_prints_it_per_unit(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "quadcosim", "run", "hover-recovery", "--stop", "0.2", "--estimate-error",
         "--no-plot", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    document = json.loads((tmp_path / "hover-recovery.json").read_text())
    section = document["error_estimate"]
    assert section["method"] == "richardson" and section["order"] == 1 and section["finer_step"] == 5e-4
    assert set(section["max_abs"]) >= {"body.phi", "propulsion.w1"}
    assert (
        "estimated error, largest over the run (Richardson, order 1, against a run at 0.0005 s):"
        in out.stdout
    )
    assert "    rad/s: " in out.stdout and "in propulsion.w" in out.stdout
    plain = quadcosim.run("hover-recovery", stop=0.05)
    plain.save(tmp_path / "plain", plot=False)
    assert plain.error_estimate == {}
    assert "error_estimate" not in json.loads((tmp_path / "plain" / "hover-recovery.json").read_text())


#: Errors below this [of each group's unit] are not the coupling's: the trims and the open-loop
#: phases co-simulate to 1e-13..2e-7 of the reference whatever the step (the reference's own
#: tolerance, DOP853 at rtol 1e-10, and where a motor model switch falls), which no halving sees.
FLOOR = 1e-6


@pytest.mark.parametrize("name", sorted(QUADROTOR.scenarios()))
def test_for_every_paper_scenario_the_estimate_is_within_a_factor_2_of_the_true_error(name):
    """At each scenario's own step, master and stop time; a group whose true error lies under FLOOR
    must be estimated under 10 FLOOR (no false alarm)."""
    prepared = prepare(load_scenario(name, QUADROTOR), RunOptions(estimate_error=True), None, QUADROTOR)
    result = execute(prepared)
    assert result.complete, result.error
    true = true_errors(prepared, result)
    estimated = group_errors(result.error_estimate["max_abs"])
    for group, error in true.items():
        if error > FLOOR:
            assert 0.5 <= estimated[group] / error <= 2.0, (group, error, estimated[group])
        else:
            assert estimated[group] < 10 * FLOOR, (group, error, estimated[group])
