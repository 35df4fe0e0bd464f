"""The benchmark's workload: the hover-recovery scenario, 10 s at 1 ms, on the built FMUs.

Every variant (our master, libcosim, the FMI floor, the loop without FMI) starts from the start
values the scenario gives (`prepared(...).start_values`), so they all compute the same run.
"""

from __future__ import annotations

from pathlib import Path

from quadcosim.orchestrator.runs.prepare import Prepared, RunOptions, prepare
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR

SCENARIO = "hover-recovery"
STEP = 1e-3  # communication step [s]
STOP = 10.0  # stop time [s]
STEPS = round(STOP / STEP)


def prepared(
    stop: float = STOP,
    master: str = "gauss-seidel",
    replace: dict[str, Path] | None = None,
    isolate: tuple[str, ...] = (),
) -> Prepared:
    """The checked hover-recovery run (`isolate`: instances run in a process of their own)."""
    options = RunOptions(step=STEP, stop=stop, master=master, replace=dict(replace or {}), isolate=isolate)
    return prepare(load_scenario(SCENARIO, QUADROTOR), options, None, QUADROTOR)


def start_values(p: Prepared) -> dict[str, dict[str, object]]:
    """instance -> {variable: start value} of a prepared run."""
    by_instance: dict[str, dict[str, object]] = {name: {} for name in p.checked.infos}
    for end, value in p.start_values.items():
        by_instance[end.instance][end.variable] = value
    return by_instance
