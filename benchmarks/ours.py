"""(a) and (e): our master on the hover recovery through `run_scenario`, recording every output."""

from __future__ import annotations

from pathlib import Path
from time import perf_counter

from orchestrator.run import execute

from .workload import prepared


def run_ours(out_dir, master: str = "gauss-seidel", replace: dict[str, Path] | None = None) -> dict:
    """One 10 s run: the stepping loop, the whole run (CSV and JSON written, checks), per FMU."""
    p = prepared(Path(out_dir), master=master, replace=replace)
    began = perf_counter()
    report = execute(p)
    total = perf_counter() - began
    if not report.outcome.complete:
        raise RuntimeError(f"our master failed: {report.outcome.error}")
    columns = report.columns
    final = {name[5:]: column[-1] for name, column in columns.items() if name.startswith("body.")}
    return {
        "loop_s": report.outcome.wall_time_s,
        "run_s": total,
        "time_per_fmu_s": dict(report.outcome.time_per_fmu_s),
        "final": final,
    }
