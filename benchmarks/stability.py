"""The coupling's stability limit on the hover recovery (issue 24): the largest fixed macro step at
which each master's coupling stays resolved, and the fewest macro steps that leaves any step control.

`python benchmarks/stability.py [--cpu N]`, after the test install. Pinned to one CPU, the hover
recovery's 10 s run at each fixed step of NOMINAL, 1 to 6 ms (each made the nearest step that
divides 10 s into whole steps, 10 s / round(10 s / step): 3 ms runs at 10 s / 3333 = 3.0003 ms),
under Gauss-Seidel, Jacobi with feedthrough `lag` (the default) and Jacobi with feedthrough
`resolve`, each with values held (`constant`) and with ramps (`derivatives`). For each run: whether
it is reliable (`Result.reliable`: its coupling indicator judged it resolved), its verdict, the
largest attitude error (phi, theta, psi) against quadcosim/verification/reference.py on its own
points (as benchmarks/tolerance.py computes it), whether any connection's defect oscillated at the
macro step's own period (`Result.defects`), and beside them the range of controller.V1 over the last
second [V] (0 when steady, about 12 in the 0..12 V limit cycle) and the stepping loop's wall time.

A configuration's stability limit is the largest step tried whose run is reliable and does not
oscillate (`monotone` False: some smaller step's run is not). A step control that keeps its steps
at most that limit over the hover phase (the last HOVER_S = 9.5 s; the first 0.5 s is the
transient) takes at least ceil(9.5 s / limit) macro steps there; one that keeps them below the
first larger step tried that is not stable takes at least floor(9.5 s / that step) + 1. Both are
beside the issue's target of TARGET_STEPS = 2,500 macro steps over 10 s (the count of a 4 ms fixed
run). Writes benchmarks/stability_results.json and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    __package__ = "benchmarks"

from quadcosim.orchestrator.errors import QuadcosimWarning  # noqa: E402
from quadcosim.orchestrator.runs.prepare import RunOptions, prepare  # noqa: E402
from quadcosim.orchestrator.runs.run import execute  # noqa: E402
from quadcosim.orchestrator.runs.scenario import load_scenario  # noqa: E402
from quadcosim.quadrotor import QUADROTOR  # noqa: E402

from .tolerance import TARGET_STEPS, attitude_error  # noqa: E402
from .workload import SCENARIO, STOP  # noqa: E402

NOMINAL = (1e-3, 1.25e-3, 1.5e-3, 2e-3, 2.5e-3, 3e-3, 3.5e-3, 4e-3, 4.5e-3, 5e-3, 6e-3)  # [s]
STEPS = tuple(STOP / round(STOP / h) for h in NOMINAL)  # [s] each divides STOP into whole steps
HOVER_S = 9.5  # [s] the hover phase: the run's last 9.5 s
#: configuration -> (master, feedthrough, coupling)
CONFIGURATIONS = {
    "Gauss-Seidel, constant": ("gauss-seidel", None, "constant"),
    "Gauss-Seidel, derivatives": ("gauss-seidel", None, "derivatives"),
    "Jacobi, lag, constant": ("jacobi", "lag", "constant"),
    "Jacobi, lag, derivatives": ("jacobi", "lag", "derivatives"),
    "Jacobi, resolve, constant": ("jacobi", "resolve", "constant"),
    "Jacobi, resolve, derivatives": ("jacobi", "resolve", "derivatives"),
}
OUT = Path(__file__).resolve().parent / "stability_results.json"


def measure(master: str, feedthrough: str | None, coupling: str, step: float) -> dict:
    """One hover recovery at the fixed `step` [s]: {'step_s', 'steps' (macro steps), 'complete',
    'reliable', 'unreliable' (why, or None), 'verdict', 'attitude_error_rad' (None when incomplete),
    'oscillating' (the connections whose defect oscillated), 'v1_range_last_s' [V], 'wall_s'}."""
    options = RunOptions(step=step, stop=STOP, master=master, coupling=coupling, feedthrough=feedthrough)
    p = prepare(load_scenario(SCENARIO, QUADROTOR), options, None, QUADROTOR)
    with warnings.catch_warnings():  # an unreliable run warns; its record says so below
        warnings.simplefilter("ignore", QuadcosimWarning)
        result = execute(p)
    time = np.asarray(result.time)
    v1 = np.asarray(result.columns["controller.V1"])[time >= time[-1] - 1.0]
    return {
        "step_s": step,
        "steps": round(STOP / step),
        "complete": result.complete,
        "reliable": result.reliable,
        "unreliable": result.outcome.unreliable,
        "verdict": result.verdict,
        "attitude_error_rad": attitude_error(p, time, result.columns) if result.complete else None,
        "oscillating": [d.connection for d in result.defects if d.oscillating],
        "v1_range_last_s": float(np.ptp(v1)),
        "wall_s": result.outcome.wall_time_s,
    }


def stable(run: dict) -> bool:
    """Complete, reliable and no connection oscillating."""
    return run["complete"] and run["reliable"] and not run["oscillating"]


def limit(runs: list[dict]) -> dict:
    """The stability limit of one configuration's `runs` and the fewest macro steps it implies."""
    ok = [r["step_s"] for r in runs if stable(r)]
    largest = max(ok) if ok else None
    above = [r["step_s"] for r in runs if not stable(r) and (largest is None or r["step_s"] > largest)]
    first_unstable = min(above) if above else None
    hover_steps = math.ceil(HOVER_S / largest - 1e-9) if largest else None
    below_unstable = math.floor(HOVER_S / first_unstable + 1e-9) + 1 if first_unstable else None
    return {
        "stability_limit_s": largest,
        "first_unstable_above_s": first_unstable,
        "monotone": all(stable(r) for r in runs if largest is not None and r["step_s"] <= largest),
        "hover_phase_steps_at_least": hover_steps,
        "hover_phase_steps_at_least_below_first_unstable": below_unstable,
        "target_steps": TARGET_STEPS,
        "target_steps_possible": hover_steps is not None and hover_steps < TARGET_STEPS,
    }


def cell(run: dict) -> str:
    if not run["complete"]:
        return "ERROR"
    state = (
        "ok"
        if stable(run)
        else ("osc" if run["oscillating"] else "")
        + ("" if run["reliable"] else ("+unrel" if run["oscillating"] else "unrel"))
    )
    return f"{state} {run['attitude_error_rad']:.1e} ({run['v1_range_last_s']:.1f} V)"


def tables(results: dict[str, list[dict]], limits: dict[str, dict]) -> str:
    lines = [
        "| configuration | " + " | ".join(f"{h * 1e3:.4g} ms" for h in STEPS) + " |",
        "|---" * (len(STEPS) + 1) + "|",
    ]
    for name, runs in results.items():
        lines.append(f"| {name} | " + " | ".join(cell(r) for r in runs) + " |")
    lines += [
        "",
        "each cell: ok (reliable, no oscillation), osc (oscillating), unrel (unreliable); the attitude "
        "error [rad]; (the range of controller.V1 over the last second)",
        "",
        "| configuration | stability limit [ms] | first unstable above [ms] | hover-phase steps at least "
        f"(at the limit; below the first unstable) | {TARGET_STEPS} possible |",
        "|---|---:|---:|---:|---|",
    ]
    for name, found in limits.items():
        h, above = found["stability_limit_s"], found["first_unstable_above_s"]
        flag = "" if found["monotone"] else " (not monotone)"
        at_limit = found["hover_phase_steps_at_least"] or "-"
        below = found["hover_phase_steps_at_least_below_first_unstable"] or "-"
        lines.append(
            f"| {name} | {'-' if h is None else f'{h * 1e3:.4g}'}{flag} | "
            f"{'-' if above is None else f'{above * 1e3:.4g}'} | {at_limit}; {below} | "
            f"{'yes' if found['target_steps_possible'] else 'no'} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/stability.py", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--cpu", type=int, default=max(os.sched_getaffinity(0)), help="the CPU to pin to (default: the last)"
    )
    args = parser.parse_args(argv)
    os.sched_setaffinity(0, {args.cpu})
    results = {
        name: [measure(master, feedthrough, coupling, h) for h in STEPS]
        for name, (master, feedthrough, coupling) in CONFIGURATIONS.items()
    }
    limits = {name: limit(runs) for name, runs in results.items()}
    print(tables(results, limits))
    document = {
        "cpu": args.cpu,
        "stop_s": STOP,
        "hover_phase_s": HOVER_S,
        "nominal_steps_s": NOMINAL,
        "configurations": {
            name: {"master": m, "feedthrough": f, "coupling": c} for name, (m, f, c) in CONFIGURATIONS.items()
        },
        "limits": limits,
        "runs": results,
    }
    OUT.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
