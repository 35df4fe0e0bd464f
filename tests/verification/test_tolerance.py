"""`quadcosim verify --tolerance` (quadcosim/verification/tolerance.py): each master once with its
step chosen for the tolerance, against the reference on the run's own points.

An error measured on another grid than the run's, a group's relative error over the wrong
scale (the reference's largest |value| without the nominal's floor, or the nominal alone), or a
verdict that ignores the factor 2 fails here.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR
from quadcosim.verification.tolerance import ATTITUDE, FACTOR, run_with_tolerance
from quadcosim.verification.verify import MASTERS, cosimulate, reference_for


def test_a_run_with_a_tolerance_is_judged_on_its_own_points_against_the_reference():
    scenario = load_scenario("pitch-step", QUADROTOR)
    judged = run_with_tolerance(scenario, "gauss-seidel", 1e-3, stop=1.0)
    run = cosimulate(scenario, "gauss-seidel", stop=1.0, tolerance=1e-3)
    time = run.columns["time"]
    assert len(np.unique(np.round(np.diff(time), 12))) > 3  # a variable step
    reference = reference_for(run.prepared, time)
    theta = np.abs(run.columns["body.theta"] - reference["body.theta"]).max()
    assert judged.errors[ATTITUDE] >= theta > 0
    # the scale is the indicator's, max(nominal, largest |reference|): the undeclared nominal (1)
    # for the angles (theta reaches 0.05 rad), the reference for the rotor speeds (hundreds of rad/s)
    largest = max(np.abs(reference[f"body.{a}"]).max() for a in ("phi", "theta", "psi"))
    assert largest < 1 and judged.relative[ATTITUDE] == judged.errors[ATTITUDE]
    speeds = "rotor speeds [rad/s]"
    fastest = max(np.abs(reference[f"propulsion.w{i}"]).max() for i in range(1, 5))
    assert fastest > 1 and judged.relative[speeds] == pytest.approx(judged.errors[speeds] / fastest)
    assert judged.within(1e-3) and not judged.within(judged.errors[ATTITUDE] / (FACTOR * 1.01))
    assert judged.steps == run.result.outcome.steps and "rejected and retried" in judged.step_control
    assert judged.coupling == run.prepared.coupling == "derivatives"  # the run's own choice
    held = run_with_tolerance(scenario, "gauss-seidel", 1e-3, stop=1.0, coupling="constant")
    assert held.coupling == "constant" and held.steps > judged.steps  # a held value's defect is O(H)


def test_the_cli_prints_each_master_and_writes_the_json(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "quadcosim",
            "verify",
            "pitch-step",
            "--stop",
            "1",
            "--tolerance",
            "1e-3",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    document = json.loads((tmp_path / "pitch-step-verify-tolerance.json").read_text())
    assert document["tolerance"] == 1e-3 and [r["master"] for r in document["runs"]] == list(MASTERS)
    assert all(r["within"] and r["errors"][ATTITUDE] <= FACTOR * 1e-3 for r in document["runs"])
    assert all(f"| {m} " in done.stdout for m in MASTERS)


def test_jacobi_lagging_keeps_the_body_rates_within_the_tolerance_too():
    """Under Jacobi lagging, the controller's voltages are those of the attitude of the point before:
    a lag of one step, O(H), that the ramps' O(H^2) defect does not see. The step control takes it
    (each lagging link's change over the step, order 1); without it the body rates erred by 2.2 TOL
    at 0.26 s of the hover recovery, where the attitude stayed within 0.1 TOL."""
    scenario = load_scenario("hover-recovery", QUADROTOR)
    lagging = run_with_tolerance(scenario, "jacobi", 1e-3, stop=1.0)
    assert lagging.relative["body rates [rad/s]"] <= 1e-3 and lagging.within(1e-3)
    resolved = run_with_tolerance(scenario, "jacobi", 1e-3, stop=1.0, feedthrough="resolve")
    assert resolved.steps < lagging.steps / 2  # no lag to take: the defects alone choose its steps
