"""(a) and (e): our master on the hover recovery through `run_scenario`, recording every output."""

from __future__ import annotations

import os
from pathlib import Path
from time import perf_counter, process_time

from quadcosim.orchestrator.engine.kernel import ENVIRONMENT_VARIABLE as KERNEL_VARIABLE
from quadcosim.orchestrator.results.result import Result
from quadcosim.orchestrator.runs.prepare import Prepared
from quadcosim.orchestrator.runs.run import execute

from .workload import prepared


def run_ours(
    master: str = "gauss-seidel", replace: dict[str, Path] | None = None, kernel: str = "auto"
) -> dict:
    """One 10 s run: the stepping loop (wall and CPU), the whole run (its Result made), per FMU.
    `kernel`: QUADCOSIM_KERNEL for the run (off: the Python path).

    The loop's CPU time is `timed`'s.
    """
    before = os.environ.get(KERNEL_VARIABLE)
    os.environ[KERNEL_VARIABLE] = kernel
    try:
        return _run(master, replace)
    finally:
        if before is None:
            del os.environ[KERNEL_VARIABLE]
        else:
            os.environ[KERNEL_VARIABLE] = before


def timed(p: Prepared) -> tuple[Result, float]:
    """Execute a prepared run: its Result, and the stepping loop's CPU time [s], read at the progress
    reports (about 200 a run, the first at t = 0) and scaled from the first to the last report to the
    whole loop. RuntimeError when the run did not complete."""
    clock: list[tuple[float, float]] = []  # (fraction of the run, CPU time) at each progress report
    p.options.progress = lambda fraction: clock.append((fraction, process_time()))
    result = execute(p)
    if not result.complete:
        raise RuntimeError(f"our master failed ({p.master}, {p.coupling}, h = {p.step:g} s): {result.error}")
    (f0, c0), (f1, c1) = clock[0], clock[-1]
    return result, (c1 - c0) / (f1 - f0)


def _run(master: str, replace: dict[str, Path] | None) -> dict:
    began = perf_counter()
    result, cpu = timed(prepared(master=master, replace=replace))
    total = perf_counter() - began
    final = {name[5:]: column[-1] for name, column in result.columns.items() if name.startswith("body.")}
    return {
        "loop_s": result.outcome.wall_time_s,
        "cpu_s": cpu,
        "run_s": total,
        "time_per_fmu_s": dict(result.outcome.time_per_fmu_s),
        "final": final,
    }
