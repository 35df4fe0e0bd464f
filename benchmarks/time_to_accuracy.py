"""Time to accuracy: the CPU time each master needs for the hover recovery's attitude to stay within
a bound of the reference over its 10 s (issue 19; docs/performance.md, "Time to accuracy").

`python benchmarks/time_to_accuracy.py [--cpu N]`, after the test install. Each configuration
runs at the steps of its list, halving: ours under Gauss-Seidel with values held (`constant`) and
with ramps (`derivatives`), ours under Jacobi with ramps, and libcosim (its fixed-step algorithm,
Jacobi with values held, recording the body's outputs as ours records every output). The error
is the largest attitude error (phi, theta, psi) against quadcosim/verification/reference.py on the run's
own points; the cost is the stepping loop's CPU time (and its wall time beside it), pinned to one
CPU. For each bound the figure is the least CPU time of the steps whose error stays within it; a
bound no step of the list meets is "not reached". Then the issue's ratio: the wall times of ours
with derivatives and of libcosim at the largest step of each within 1e-4 rad. Writes
benchmarks/accuracy_results.json and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    __package__ = "benchmarks"

from quadcosim.orchestrator.runs.prepare import RunOptions, prepare  # noqa: E402
from quadcosim.orchestrator.runs.scenario import load_scenario  # noqa: E402
from quadcosim.quadrotor import QUADROTOR  # noqa: E402
from quadcosim.verification.verify import reference_for  # noqa: E402

from .libcosim_master import run_libcosim  # noqa: E402
from .ours import timed  # noqa: E402
from .workload import SCENARIO, STOP  # noqa: E402

BOUNDS = (1e-3, 2.5e-4, 1e-4)  # attitude [rad]
ANGLES = ("phi", "theta", "psi")
#: configuration -> (engine, master, coupling, steps [s])
CONFIGURATIONS = {
    "ours, Gauss-Seidel, constant": ("ours", "gauss-seidel", "constant", (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)),
    "ours, Gauss-Seidel, derivatives": ("ours", "gauss-seidel", "derivatives", (4e-3, 2e-3, 1e-3, 5e-4)),
    "ours, Jacobi, derivatives": ("ours", "jacobi", "derivatives", (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)),
    "libcosim (Jacobi, constant)": (
        "libcosim",
        "jacobi",
        "constant",
        (1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5),
    ),
}
OUT = Path(__file__).resolve().parent / "accuracy_results.json"


def _prepared(master: str, coupling: str, step: float):
    options = RunOptions(step=step, stop=STOP, master=master, coupling=coupling)
    return prepare(load_scenario(SCENARIO, QUADROTOR), options, None, QUADROTOR)


def _attitude_error(p, time, angles: dict[str, np.ndarray]) -> float:
    reference = reference_for(p, time)
    return max(float(np.max(np.abs(angles[a] - reference[f"body.{a}"]))) for a in ANGLES)


def measure(engine: str, master: str, coupling: str, step: float) -> dict:
    """One run: {'step', 'error' [rad], 'cpu_s' and 'wall_s' of the stepping loop}."""
    p = _prepared(master, coupling, step)
    if engine == "libcosim":
        run = run_libcosim(step=step, steps=round(STOP / step))
        time = np.asarray(run["series"]["phi"][0])
        angles = {a: np.asarray(run["series"][a][1]) for a in ANGLES}
        cpu, wall = run["cpu_s"], run["loop_s"]
    else:
        result, cpu = timed(p)
        wall = result.outcome.wall_time_s
        time, angles = result.time, {a: result[f"body.{a}"] for a in ANGLES}
    return {"step": step, "error": _attitude_error(p, time, angles), "cpu_s": cpu, "wall_s": wall}


def least_cpu(runs: list[dict], bound: float) -> dict | None:
    """The run of least CPU time whose error stays within `bound`, or None."""
    within = [r for r in runs if r["error"] <= bound]
    return min(within, key=lambda r: r["cpu_s"]) if within else None


def largest_step(runs: list[dict], bound: float) -> dict | None:
    """The run of the largest step whose error stays within `bound`, or None."""
    within = [r for r in runs if r["error"] <= bound]
    return max(within, key=lambda r: r["step"]) if within else None


def ratio_line(results: dict[str, list[dict]], ours: str, theirs: str, bound: float) -> str:
    """Ours against theirs at the largest step of each that keeps within `bound`, in wall time."""
    a, b = largest_step(results[ours], bound), largest_step(results[theirs], bound)
    if a is None or b is None:
        return f"within {bound:.1e} rad: {ours if a is None else theirs} reaches it at no step of its list"
    return (
        f"within {bound:.1e} rad, the largest step that keeps within it: {ours} {a['step'] * 1e3:g} ms, "
        f"{a['wall_s']:.2f} s wall; {theirs} {b['step'] * 1e3:g} ms, {b['wall_s']:.2f} s wall; "
        f"ratio {b['wall_s'] / a['wall_s']:.1f}"
    )


def table(results: dict[str, list[dict]]) -> str:
    head = "| configuration | " + " | ".join(f"within {b:.1e} rad: CPU [s] (step)" for b in BOUNDS) + " |"
    lines = [head, "|---" * (len(BOUNDS) + 1) + "|"]
    for name, runs in results.items():
        cells = []
        for bound in BOUNDS:
            best = least_cpu(runs, bound)
            cells.append(
                "not reached" if best is None else f"{best['cpu_s']:.2f} ({best['step'] * 1e3:g} ms)"
            )
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("| configuration | step [ms]: attitude error [rad], CPU [s] |")
    lines.append("|---|---|")
    for name, runs in results.items():
        cells = ", ".join(f"{r['step'] * 1e3:g}: {r['error']:.1e}, {r['cpu_s']:.2f}" for r in runs)
        lines.append(f"| {name} | {cells} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/time_to_accuracy.py", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--cpu", type=int, default=max(os.sched_getaffinity(0)), help="the CPU to pin to (default: the last)"
    )
    args = parser.parse_args(argv)
    os.sched_setaffinity(0, {args.cpu})
    results = {
        name: [measure(engine, master, coupling, h) for h in steps]
        for name, (engine, master, coupling, steps) in CONFIGURATIONS.items()
    }
    OUT.write_text(json.dumps({"bounds_rad": BOUNDS, "cpu": args.cpu, "runs": results}, indent=2) + "\n")
    print(table(results))
    print()
    print(ratio_line(results, "ours, Gauss-Seidel, derivatives", "libcosim (Jacobi, constant)", 1e-4))
    return 0


if __name__ == "__main__":
    sys.exit(main())
