"""The native twins' loop against the pythonfmu loop: `python benchmarks/native_loop.py [--repeats N]`.

In one invocation, pinned to one CPU (`--cpu`, default the last), the hover recovery (10 s at
1 ms, 10,000 communication steps) through our Gauss-Seidel master recording every output, once on
the three pythonfmu FMUs and once on their native C twins (ControllerNative, PropulsionNative,
RigidBodyNative), and the same FMI calls made from C (benchmarks/c_floor.c) on the native twins:
the limit of any master on them. On the native twins too: our Jacobi master, libcosim (Jacobi,
recording every output, benchmarks/libcosim_master.py) and Ecos (Jacobi, recording nothing,
benchmarks/ecos_master.py), when they are installed (the test extra). The variants run in turn,
`--repeats` rounds; each figure is the best round (least CPU time: the machine is shared, other
programs only ever add). Then where our native loop's time goes against the C loop's
(native_costs.py), and the 64-run sweep of benchmarks/sweep_throughput.py (1 s a run, one local
worker, best of 3 rounds) on the pythonfmu and on the native blocks. Writes benchmarks/native_results.json and
prints the table.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import tempfile
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.ecos_master import Ecos, EcosUnavailable
from benchmarks.floor import run_c_floor
from benchmarks.native_costs import split
from benchmarks.ours import run_ours
from benchmarks.sweep_throughput import timed_sweep
from benchmarks.workload import SCENARIO, STEP, STEPS, STOP
from quadcosim.fmus.native.build import build_native

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "native_results.json"
#: The quadrotor's instances and the native twin of each.
NATIVE = {"controller": "ControllerNative", "propulsion": "PropulsionNative", "body": "RigidBodyNative"}


def variants(natives: dict[str, Path], ecos: Ecos | None) -> dict:
    """Name -> (description, function returning {'loop_s', 'cpu_s', 'final'}); libcosim and Ecos
    only where they are installed (`ecos`: the natives' archive, or None)."""
    table = {
        "pythonfmu": ("ours, Gauss-Seidel, the three pythonfmu FMUs", run_ours),
        "native": ("ours, Gauss-Seidel, the three native C twins", lambda: run_ours(replace=natives)),
        "native_c_floor": ("the same FMI calls from C, on the native twins",
                           lambda: run_c_floor(replace=natives)),
        "native_jacobi": ("ours, Jacobi, the three native C twins",
                          lambda: run_ours("jacobi", replace=natives)),
    }  # fmt: skip
    if importlib.util.find_spec("libcosimpy") is not None:
        from benchmarks.libcosim_master import run_libcosim

        table["native_libcosim"] = ("libcosim, Jacobi, recording every output, the native C twins",
                                    lambda: run_libcosim(replace=natives))  # fmt: skip
    if ecos is not None:
        table["native_ecos"] = ("Ecos (ecospy), Jacobi, recording nothing, the native C twins", ecos.run)
    return table


def account(where: dict, floor: float) -> dict:
    """`where` (native_costs.split) with the gap over the C loop's `floor` [us per step] taken apart."""
    inside = where["inside_qc_advance_cpu_us_per_step"]
    return {
        **where,
        "c_floor_cpu_us_per_step": floor,
        "gap_over_c_floor_us_per_step": where["loop_cpu_us_per_step"] - floor,
        "inside_qc_advance_over_c_floor_us_per_step": inside - floor,
        "inside_qc_advance_besides_clock_us_per_step": inside - floor - where["clock_us_per_step"],
        "us_per_return_to_python": where["python_between_kernel_calls_us_per_step"]
        * STEPS / where["returns_to_python"],
        "budget_at_1_10x_us_per_step": 0.1 * floor,
    }


def sweeps(natives: dict[str, Path], rounds: int = 3) -> dict:
    """The 64-run sweep (1 s a run, one local worker) on each set of blocks, in turn for `rounds`
    rounds: the best round's wall time, runs per s, CPU and stepping loop per run."""
    sets = {"pythonfmu": None, "native": natives}
    runs: dict[str, list[dict]] = {label: [] for label in sets}
    for _ in range(rounds):
        for label, replace in sets.items():
            runs[label].append(timed_sweep(1.0, 1, replace=replace))
    found = {}
    for label, done in runs.items():
        best = min(done, key=lambda r: r["wall_s"])
        kept = ("wall_s", "runs_per_s", "cpu_s_per_run", "stepping_loop_s_per_run")
        found[label] = {**{k: best[k] for k in kept}, "wall_s_rounds": [r["wall_s"] for r in done]}
    native, pythonfmu = found["native"]["runs_per_s"], found["pythonfmu"]["runs_per_s"]
    found["native_over_pythonfmu_runs_per_s"] = native / pythonfmu
    return found


def measure(repeats: int) -> dict:
    """Every variant `repeats` rounds in turn; the best round of each, per step, and the ratios."""
    natives = {instance: build_native(name=name) for instance, name in NATIVE.items()}
    with tempfile.TemporaryDirectory() as folder:
        try:
            ecos = Ecos(Path(folder), replace=natives)
        except EcosUnavailable as why:
            print(f"Ecos left out: {why}")
            ecos = None
        return _measure(natives, ecos, repeats)


def _measure(natives: dict[str, Path], ecos: Ecos | None, repeats: int) -> dict:
    table = variants(natives, ecos)
    rounds: dict[str, list[dict]] = {name: [] for name in table}
    for _ in range(repeats):
        for name, (_, run) in table.items():
            rounds[name].append(run())
    best = {name: min(runs, key=lambda r: r["cpu_s"]) for name, runs in rounds.items()}
    figures = {
        name: {
            "description": table[name][0],
            "cpu_us_per_step": best[name]["cpu_s"] / STEPS * 1e6,
            "wall_us_per_step": best[name]["loop_s"] / STEPS * 1e6,
            "cpu_s_rounds": [r["cpu_s"] for r in rounds[name]],
        }
        for name in table
    }
    reference = best["pythonfmu"]["final"]
    native_final = best["native"]["final"]
    per_step = {name: f["cpu_us_per_step"] for name, f in figures.items()}
    return {
        "workload": {"scenario": SCENARIO, "step_s": STEP, "stop_s": STOP, "steps": STEPS,
                     "repeats": repeats},
        "variants": figures,
        "speedup_native_over_pythonfmu": per_step["pythonfmu"] / per_step["native"],
        "native_over_c_floor": per_step["native"] / per_step["native_c_floor"],
        "others_over_native": {name: per_step[name] / per_step["native"] for name in per_step
                               if name in ("native_libcosim", "native_ecos")},
        "where_the_native_loop_goes": account(split(natives, repeats), per_step["native_c_floor"]),
        "sweep_64_runs_1_s_one_worker": sweeps(natives),
        "largest_end_state_difference": max(abs(native_final[k] - reference[k])
                                            for k in native_final if not k.endswith("gyro_torque")),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Measure, write benchmarks/native_results.json, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="rounds of every variant (default 5)")
    parser.add_argument("--cpu", type=int, default=(os.cpu_count() or 1) - 1, help="CPU to pin to")
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"the JSON file (default {RESULTS})")
    args = parser.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.cpu})
    results = measure(args.repeats)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    for name, figure in results["variants"].items():
        print(f"{name:16s} {figure['cpu_us_per_step']:8.2f} us/step CPU  "
              f"{figure['wall_us_per_step']:8.2f} us/step wall  {figure['description']}")
    print(f"native {results['speedup_native_over_pythonfmu']:.1f}x faster than pythonfmu; "
          f"{results['native_over_c_floor']:.2f}x the C loop on the same FMUs; end state "
          f"difference {results['largest_end_state_difference']:g}")
    for name, ratio in results["others_over_native"].items():
        print(f"{name} {ratio:.1f}x ours per step")
    print("where the native loop goes:", json.dumps(results["where_the_native_loop_goes"], indent=1))
    print("sweep:", json.dumps(results["sweep_64_runs_1_s_one_worker"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
