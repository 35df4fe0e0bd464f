"""The step chosen for a tolerance (issue 24; docs/orchestrator.md, "Step control: measured").

`python benchmarks/tolerance.py [--cpu N] [--repeat R] [--stop S] [--no-libcosim]
[--scenario-tolerances 1e-3 1e-4]`, after the test install. All in one invocation, pinned to one CPU:

  1. The hover recovery (10 s) against quadcosim/verification/reference.py on each run's own
     points: the largest attitude error (phi, theta, psi), the macro steps (accepted, rejected,
     kept over the tolerance) and the stepping loop's wall time (the least of R runs), for
       - ours with --tolerance 1e-3 and 1e-4 under Gauss-Seidel and Jacobi, and 1e-3 under the
         Jacobi that resolves direct feedthrough (the compiled kernel, when it builds),
       - ours at the two fixed steps the issue names for 1e-4 rad: 0.25 ms held and 0.5 ms with
         ramps, Gauss-Seidel (the compiled kernel, when it builds),
       - the step-doubling adaptive master at the scenario's rtol and atol,
       - libcosim (libcosimpy; its fixed-step algorithm, Jacobi with values held) at the largest
         step of LIBCOSIM_STEPS, halving from 0.25 ms, whose attitude error stays within 1e-4 rad
         (tried from the largest down; its stepping loop's wall time the least of R runs, or of
         one run when that one takes more than LIBCOSIM_ONE_RUN_S). `--no-libcosim` skips it.
     The targets: within 1e-4 rad in at most 2,500 steps, rejected included; a wall time at most
     1/4 of the cheaper fixed step that meets 1e-4 rad here, and at least 100x faster than
     libcosim. Each is judged on the cheapest tolerance run of each master within 1e-4 rad. The
     time inside the FMUs is given beside it (the FMUs' own floor, whatever the master does).
     Where the adaptive master could win: beside it, Gauss-Seidel with a tolerance of 3e-3 and
     every value held (its accuracy), in process, and the three over ISOLATED_STOP with every FMU
     in a process of its own (one run each; `isolated` in the JSON).
     The same two of ours, tolerance 1e-3 and fixed 0.25 ms held under Gauss-Seidel, run again on
     the native twins of the three FMUs (quadcosim/fmus/native: the same model in C, no Python
     inside), where the master's own cost is most of the run: their ratio is `native_twins`.
     `--stop S` runs them over S [s] instead of 10 s, to try the benchmark quickly (its numbers are
     not the issue's: it writes no file).
  2. The 14 built-in scenarios at each tolerance given, under both masters: the largest attitude
     error against the tolerance (within 2 TOL passes) and every group's error relative to the
     reference's largest magnitude of that group.

Writes benchmarks/tolerance_results.json (over 10 s only) and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    __package__ = "benchmarks"

from quadcosim.fmus.native.build import build_native  # noqa: E402
from quadcosim.orchestrator.runs.prepare import RunOptions, load_system, prepare  # noqa: E402
from quadcosim.orchestrator.runs.run import execute  # noqa: E402
from quadcosim.orchestrator.runs.scenario import load_scenario  # noqa: E402
from quadcosim.quadrotor import QUADROTOR  # noqa: E402
from quadcosim.verification.convergence import max_errors  # noqa: E402
from quadcosim.verification.tolerance import ATTITUDE, FACTOR, run_with_tolerance  # noqa: E402
from quadcosim.verification.verify import GROUPS, reference_for  # noqa: E402

from .libcosim_master import run_libcosim  # noqa: E402
from .workload import SCENARIO, STOP  # noqa: E402

TARGET_RAD = 1e-4
TARGET_STEPS = 2500
TARGET_RATIO = 0.25
TARGET_LIBCOSIM = 100.0  # libcosim's wall time over ours, at least
#: name -> the run's options (master, step, coupling, tolerance); hover recovery over STOP
HOVER = {
    "tolerance 1e-3, Gauss-Seidel": dict(master="gauss-seidel", tolerance=1e-3),
    "tolerance 1e-4, Gauss-Seidel": dict(master="gauss-seidel", tolerance=1e-4),
    "tolerance 1e-3, Jacobi": dict(master="jacobi", tolerance=1e-3),
    "tolerance 1e-4, Jacobi": dict(master="jacobi", tolerance=1e-4),
    "tolerance 1e-3, Jacobi (feedthrough resolve)": dict(
        master="jacobi", tolerance=1e-3, feedthrough="resolve"
    ),
    "fixed 0.25 ms held, Gauss-Seidel": dict(master="gauss-seidel", step=2.5e-4),
    "fixed 0.5 ms ramps, Gauss-Seidel": dict(master="gauss-seidel", step=5e-4, coupling="derivatives"),
    "adaptive (step doubling)": dict(master="adaptive"),
    "tolerance 3e-3 held, Gauss-Seidel": dict(master="gauss-seidel", tolerance=3e-3, coupling="constant"),
}
#: Where the adaptive master might win: every value held (it cannot take ramps) and every FMU call
#: a round trip to another process (`isolate`), over ISOLATED_STOP [s], one run each
ISOLATED = {
    "isolated: adaptive (step doubling)": dict(master="adaptive", isolate=("all",)),
    "isolated: tolerance 3e-3 held, Gauss-Seidel": dict(
        master="gauss-seidel", tolerance=3e-3, coupling="constant", isolate=("all",)
    ),
    "isolated: tolerance 1e-3, Gauss-Seidel": dict(master="gauss-seidel", tolerance=1e-3, isolate=("all",)),
}
ISOLATED_STOP = 2.0
FIXED = ("fixed 0.25 ms held, Gauss-Seidel", "fixed 0.5 ms ramps, Gauss-Seidel")
#: The runs again on the native twins (name -> the HOVER run it repeats)
NATIVE = {
    "native twins: tolerance 1e-3, Gauss-Seidel": "tolerance 1e-3, Gauss-Seidel",
    "native twins: fixed 0.25 ms held, Gauss-Seidel": "fixed 0.25 ms held, Gauss-Seidel",
}
TWINS = {"propulsion": "PropulsionNative", "body": "RigidBodyNative", "controller": "ControllerNative"}
#: libcosim's steps [s], tried from the largest down until one keeps within TARGET_RAD
LIBCOSIM_STEPS = (2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5, 1.5625e-5)
LIBCOSIM_ONE_RUN_S = 30.0  # [s] a libcosim run longer than this is timed once, not repeated
OUT = Path(__file__).resolve().parent / "tolerance_results.json"


def attitude_error(p, time, columns: dict) -> float:
    """The largest attitude error (phi, theta, psi) [rad] of the `columns` on `time` [s] against the
    reference of the prepared run `p`."""
    names = GROUPS[ATTITUDE]
    return max(max_errors(columns, reference_for(p, time), names).values())


def hover_run(options: dict, repeat: int, stop: float = STOP, replace: dict | None = None) -> dict:
    """The hover recovery with `options` over `stop` [s] (`replace`: instance -> another FMU): its
    attitude error [rad], steps and least wall time [s]."""
    scenario = load_scenario(SCENARIO, QUADROTOR)
    walls = []
    for _ in range(repeat):
        p = prepare(scenario, RunOptions(stop=stop, replace=replace or {}, **options), None, QUADROTOR)
        result = execute(p)
        if not result.complete:
            raise RuntimeError(f"{options}: {result.error}")
        walls.append(result.outcome.wall_time_s)
    error = attitude_error(p, result.time, result.columns)
    o = result.outcome
    return {
        "options": options,
        "attitude_error_rad": error,
        "steps": o.steps,
        "rejected": o.rejected_steps,
        "total_steps": o.steps + o.rejected_steps,
        "over_tolerance": o.over_tolerance,
        "wall_s": min(walls),
        "walls_s": walls,
        "inside_fmus_s": sum(o.time_per_fmu_s.values()),  # of the last run
        "step_control": o.step_control,
        "verdict": result.verdict,  # of the scenario's checks, settled voltages included
    }


def libcosim_run(step: float, stop: float) -> dict:
    """libcosim's hover recovery at `step` [s] over `stop` [s]: its attitude error [rad] and its
    stepping loop's wall time [s]."""
    options = RunOptions(step=step, stop=stop, master="jacobi", coupling="constant")
    p = prepare(load_scenario(SCENARIO, QUADROTOR), options, None, QUADROTOR)
    run = run_libcosim(step=step, steps=round(stop / step))
    time = run["series"]["phi"][0]
    columns = {f"body.{name}": samples for name, (_, samples) in run["series"].items()}
    return {"step_s": step, "attitude_error_rad": attitude_error(p, time, columns), "wall_s": run["loop_s"]}


def libcosim_row(repeat: int, stop: float = STOP) -> dict:
    """libcosim at the largest of LIBCOSIM_STEPS within TARGET_RAD, tried from the largest down:
    its step [s] (None: no step of the list is within), attitude error [rad], steps, the least of
    its wall times [s], and every step tried."""
    tried = []
    for step in LIBCOSIM_STEPS:
        tried.append(libcosim_run(step, stop))
        if tried[-1]["attitude_error_rad"] <= TARGET_RAD:
            break
    else:
        return {"step_s": None, "reached": False, "tried": tried}
    first = tried[-1]
    walls = [first["wall_s"]]
    if first["wall_s"] <= LIBCOSIM_ONE_RUN_S:
        walls += [libcosim_run(first["step_s"], stop)["wall_s"] for _ in range(repeat - 1)]
    return {
        "step_s": first["step_s"],
        "reached": True,
        "attitude_error_rad": first["attitude_error_rad"],
        "steps": round(stop / first["step_s"]),
        "wall_s": min(walls),
        "walls_s": walls,
        "repeats": len(walls),
        "repeats_why": (
            f"one run: it takes more than {LIBCOSIM_ONE_RUN_S:g} s" if len(walls) < repeat else "as every row"
        ),
        "tried": tried,
    }


def hover_verdicts(runs: dict[str, dict], libcosim: dict | None = None) -> dict:
    """The targets, judged on the measured runs (`libcosim`: its row, None when not run; its
    verdicts are then None, as when it reaches 1e-4 rad at no step of its list)."""
    meeting = [name for name in FIXED if runs[name]["attitude_error_rad"] <= TARGET_RAD]
    cheaper = min(meeting, key=lambda n: runs[n]["wall_s"]) if meeting else None
    found = {"cheaper_fixed": cheaper}
    if all(name in runs for name in NATIVE):
        tolerance, fixed = (runs[name] for name in NATIVE)
        found["native_twins"] = {
            "wall_ratio_to_fixed": tolerance["wall_s"] / fixed["wall_s"],
            "within_1e-4": tolerance["attitude_error_rad"] <= TARGET_RAD
            and fixed["attitude_error_rad"] <= TARGET_RAD,
        }
    for master in ("Gauss-Seidel", "Jacobi", "Jacobi (feedthrough resolve)"):
        mine = [n for n in runs if n.startswith("tolerance") and n.split(", ", 1)[1] == master]
        within = [n for n in mine if runs[n]["attitude_error_rad"] <= TARGET_RAD]
        best = min(within, key=lambda n: runs[n]["total_steps"]) if within else None
        found[master] = {
            "cheapest_within_1e-4": best,
            "steps_target_met": best is not None and runs[best]["total_steps"] <= TARGET_STEPS,
            "wall_ratio_to_cheaper_fixed": (
                runs[best]["wall_s"] / runs[cheaper]["wall_s"] if best and cheaper else None
            ),
        }
        ratio = found[master]["wall_ratio_to_cheaper_fixed"]
        found[master]["time_target_met"] = ratio is not None and ratio <= TARGET_RATIO
        theirs = libcosim["wall_s"] if libcosim and libcosim["reached"] else None
        ratio = theirs / runs[best]["wall_s"] if theirs is not None and best else None
        found[master]["libcosim_wall_ratio"] = ratio
        found[master]["libcosim_target_met"] = None if ratio is None else ratio >= TARGET_LIBCOSIM
    return found


def scenario_runs(tolerance: float) -> list[dict]:
    """Every built-in scenario under both masters with `tolerance`, against the reference."""
    found = []
    for name in QUADROTOR.scenarios():
        scenario = load_scenario(name, QUADROTOR)
        checked = load_system(RunOptions(), QUADROTOR, scenario)
        for master in ("gauss-seidel", "jacobi"):
            r = run_with_tolerance(scenario, master, tolerance, checked=checked)
            found.append({"scenario": name, **vars(r), "within": r.within(tolerance)})
    return found


def hover_table(runs: dict[str, dict], libcosim: dict | None = None) -> str:
    lines = [
        "| run | attitude error [rad] | steps | rejected | kept over TOL | wall [s] | inside FMUs [s] "
        "| checks |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name, r in runs.items():
        lines.append(
            f"| {name} | {r['attitude_error_rad']:.2e} | {r['steps']} | {r['rejected']} | "
            f"{r['over_tolerance']} | {r['wall_s']:.2f} | {r['inside_fmus_s']:.2f} | {r['verdict']} |"
        )
    if libcosim and libcosim["reached"]:
        r = libcosim
        lines.append(
            f"| libcosim fixed {r['step_s'] * 1e3:g} ms held, Jacobi | {r['attitude_error_rad']:.2e} | "
            f"{r['steps']} | 0 | - | {r['wall_s']:.2f} ({r['repeats']} runs) | - | - |"
        )
    elif libcosim:
        lines.append(
            f"| libcosim fixed, Jacobi: over 1e-4 rad down to {LIBCOSIM_STEPS[-1] * 1e3:g} ms "
            "| - | - | - | - | - | - | - |"
        )
    return "\n".join(lines)


def scenario_table(tolerance: float, runs: list[dict]) -> str:
    lines = [
        f"| scenario (TOL {tolerance:g}) | GS attitude [rad] | GS steps | GS worst relative | "
        "Jacobi attitude [rad] | Jacobi steps | Jacobi worst relative |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    by = {(r["scenario"], r["master"]): r for r in runs}
    for name in dict.fromkeys(r["scenario"] for r in runs):
        cells = []
        for master in ("gauss-seidel", "jacobi"):
            r = by[(name, master)]
            flag = "" if r["within"] else f" (over {FACTOR:g} TOL)"
            cells += [
                f"{r['errors'][ATTITUDE]:.2e}{flag}",
                f"{r['steps']} + {r['rejected']}",
                f"{max(r['relative'].values()):.1e}",
            ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/tolerance.py", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--cpu", type=int, default=max(os.sched_getaffinity(0)), help="the CPU to pin to (default: the last)"
    )
    parser.add_argument("--repeat", type=int, default=3, help="runs of each hover configuration timed")
    parser.add_argument(
        "--scenario-tolerances", type=float, nargs="*", default=[1e-3], help="the 14 scenarios' tolerances"
    )
    parser.add_argument(
        "--stop",
        type=float,
        default=STOP,
        help="the hover recovery's stop time [s] (default: 10; another is a quick try, not written)",
    )
    parser.add_argument("--no-libcosim", action="store_true", help="skip libcosim (minutes) for a quick run")
    args = parser.parse_args(argv)
    os.sched_setaffinity(0, {args.cpu})
    hover = {name: hover_run(options, args.repeat, args.stop) for name, options in HOVER.items()}
    twins = {instance: build_native(name=name) for instance, name in TWINS.items()}
    for name, mine in NATIVE.items():
        hover[name] = hover_run(HOVER[mine], args.repeat, args.stop, twins)
    short = min(args.stop, ISOLATED_STOP)
    isolated = {name: hover_run(options, 1, short) for name, options in ISOLATED.items()}
    libcosim = None if args.no_libcosim else libcosim_row(args.repeat, args.stop)
    verdicts = hover_verdicts(hover, libcosim)
    print(hover_table(hover, libcosim))
    print()
    print(hover_table(isolated))
    print(json.dumps(verdicts, indent=2))
    scenarios = {}
    for tolerance in args.scenario_tolerances:
        scenarios[str(tolerance)] = scenario_runs(tolerance)
        print()
        print(scenario_table(tolerance, scenarios[str(tolerance)]))
    document = {
        "cpu": args.cpu,
        "repeat": args.repeat,
        "stop_s": args.stop,
        "hover_recovery": hover,
        "isolated": isolated,
        "libcosim": libcosim,
        "targets": {
            "attitude_rad": TARGET_RAD,
            "steps": TARGET_STEPS,
            "wall_ratio": TARGET_RATIO,
            "libcosim_wall_ratio": TARGET_LIBCOSIM,
        },
        "verdicts": verdicts,
        "scenarios": scenarios,
    }
    if args.stop == STOP:  # a quick try's numbers are not the issue's: they do not replace the file's
        OUT.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
