"""`quadcosim verify --tolerance`: a scenario co-simulated with its step chosen for a tolerance
(quadcosim/orchestrator/engine/algorithm.py, Tolerance), under each master, against the reference.

Each run is compared with the monolithic reference on its own communication points. The attitude
error is judged against the tolerance: within 2 TOL passes (the target of docs/orchestrator.md, step
control); each group's largest error is also given relative to its scale, so that the states can be
read against the same relative tolerance. The scale is the coupling indicator's (defects.py): per
variable the larger of its declared nominal (FMI's default 1) and the reference's largest |value|,
the largest of the group's. A state that stays near 0 (the position of a pure yaw rotation, 1e-12
m) is not judged relative to its own round-off.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadcosim.orchestrator.runs.prepare import RunOptions, load_system
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR

from .convergence import max_errors
from .verify import GROUPS, MASTERS, cosimulate, group_errors, markdown_table, reference_for

#: The attitude error passes within FACTOR x TOL.
FACTOR = 2.0
ATTITUDE = "attitude [rad]"


@dataclass
class ToleranceRun:
    """One master's run with a tolerance, against the reference.

    Attributes:
        master: "gauss-seidel" or "jacobi".
        errors: group -> its largest absolute error [its unit].
        relative: group -> that error over the group's scale (the largest of its variables'
            max(nominal, largest |reference|)).
        steps: the accepted macro steps.
        rejected: the rejected ones (retried).
        over: the steps kept over the tolerance.
        wall_time_s: the stepping loop's wall time [s].
        step_control: how a step over the tolerance was handled.
        coupling: how the values crossed the connections ("constant" or "derivatives").
    """

    master: str
    errors: dict[str, float]
    relative: dict[str, float]
    steps: int
    rejected: int
    over: int
    wall_time_s: float
    step_control: str
    coupling: str

    def within(self, tolerance: float) -> bool:
        """The attitude error is within FACTOR x `tolerance`."""
        return self.errors[ATTITUDE] <= FACTOR * tolerance


def run_with_tolerance(
    scenario,
    master: str,
    tolerance: float,
    stop: float | None = None,
    checked=None,
    coupling: str | None = None,
    feedthrough: str | None = None,
):
    """One master's run of `scenario` with `tolerance`, against the reference on its own points.

    Parameters:
        scenario: the Scenario.
        master: "gauss-seidel" or "jacobi".
        tolerance: the tolerance.
        stop: the stop time [s] (default: the scenario's).
        checked: the system (default: the scenario's).
        coupling: "constant" or "derivatives" (default: the run's choice, derivatives).
        feedthrough: Jacobi's "lag" or "resolve" (default: the scenario's, else lag).

    Returns:
        The ToleranceRun.
    """
    how = dict(stop=stop, checked=checked, coupling=coupling, feedthrough=feedthrough, tolerance=tolerance)
    run = cosimulate(scenario, master, **how)
    reference = reference_for(run.prepared, run.columns["time"])
    errors = group_errors(max_errors(run.columns, reference))
    infos = run.prepared.checked.infos
    relative = {}
    for group, names in GROUPS.items():
        size = max(max(_nominal(infos, name), float(np.max(np.abs(reference[name])))) for name in names)
        relative[group] = errors[group] / size
    o = run.result.outcome
    return ToleranceRun(
        master,
        errors,
        relative,
        o.steps,
        o.rejected_steps,
        o.over_tolerance,
        o.wall_time_s,
        o.step_control,
        run.prepared.coupling,
    )


def _nominal(infos: dict, name: str) -> float:
    """The declared nominal of variable `name` ("instance.variable") of the FMUs `infos`, else 1."""
    instance, variable = name.split(".", 1)
    nominal = infos[instance].variables[variable].nominal
    return 1.0 if nominal is None else nominal


def verify_tolerance(
    name: str | Path,
    tolerance: float,
    masters=MASTERS,
    stop: float | None = None,
    coupling: str | None = None,
    feedthrough: str | None = None,
):
    """Scenario `name` with `tolerance` under each master against the reference.

    Parameters:
        name: a built-in scenario or a scenario file.
        tolerance: the tolerance.
        masters: the masters (default: Gauss-Seidel and Jacobi).
        stop: the stop time [s] (default: the scenario's).
        coupling: "constant" or "derivatives" (default: the run's choice, derivatives).
        feedthrough: Jacobi's "lag" or "resolve" (default: the scenario's, else lag).

    Returns:
        (the scenario, its ToleranceRun per master).
    """
    scenario = load_scenario(name, QUADROTOR)
    checked = load_system(RunOptions(), QUADROTOR, scenario)
    runs = [run_with_tolerance(scenario, m, tolerance, stop, checked, coupling, feedthrough) for m in masters]
    return scenario, runs


def tolerance_table(scenario, tolerance: float, runs: list[ToleranceRun]) -> str:
    """What `quadcosim verify --tolerance` prints: per master the steps and each group's error."""
    header = ["master", "steps", "rejected", "over TOL", "wall [s]"] + list(GROUPS) + ["attitude"]
    rows = [
        [r.master, str(r.steps), str(r.rejected), str(r.over), f"{r.wall_time_s:.3f}"]
        + [f"{r.errors[g]:.3e} ({r.relative[g]:.1e})" for g in GROUPS]
        + ["within" if r.within(tolerance) else f"OVER {FACTOR:g} TOL"]
        for r in runs
    ]
    lines = [
        f"{scenario.name}: {scenario.description}",
        f"Largest error against the reference with tolerance {tolerance:g} (relative in parentheses)",
        markdown_table(header, rows),
    ]
    return "\n\n".join(lines + [f"{r.master} (coupling {r.coupling}): {r.step_control}" for r in runs])


def write_tolerance(scenario, tolerance: float, runs: list[ToleranceRun], out_dir: Path) -> Path:
    """DIR/NAME-verify-tolerance.json."""
    path = Path(out_dir) / f"{scenario.name}-verify-tolerance.json"
    document = {
        "scenario": scenario.name,
        "tolerance": tolerance,
        "reference": "verification.reference: the closed loop as one ODE, scipy DOP853, rtol 1e-10",
        "runs": [{**vars(r), "within": r.within(tolerance)} for r in runs],
    }
    path.write_text(json.dumps(document, indent=2) + "\n")
    return path
