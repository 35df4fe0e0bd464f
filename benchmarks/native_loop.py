"""The native twins' loop against the pythonfmu loop: `python benchmarks/native_loop.py [--repeats N]`.

In one invocation, pinned to one CPU (`--cpu`, default the last), the hover recovery (10 s at
1 ms, 10,000 communication steps) through our Gauss-Seidel master recording every output, once on
the three pythonfmu FMUs and once on their native C twins (ControllerNative, PropulsionNative,
RigidBodyNative), and the same FMI calls made from C (benchmarks/c_floor.c) on the native twins:
the limit of any master on them. The variants run in turn, `--repeats` rounds; each figure is the
best round (least CPU time: the machine is shared, other programs only ever add). Writes
benchmarks/native_results.json and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.floor import run_c_floor
from benchmarks.ours import run_ours
from benchmarks.workload import SCENARIO, STEP, STEPS, STOP
from quadcosim.fmus.native.build import build_native

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "native_results.json"
#: The quadrotor's instances and the native twin of each.
NATIVE = {"controller": "ControllerNative", "propulsion": "PropulsionNative", "body": "RigidBodyNative"}


def variants(natives: dict[str, Path]) -> dict:
    """Name -> (description, function returning {'loop_s', 'cpu_s', 'final'})."""
    return {
        "pythonfmu": ("ours, Gauss-Seidel, the three pythonfmu FMUs", run_ours),
        "native": ("ours, Gauss-Seidel, the three native C twins", lambda: run_ours(replace=natives)),
        "native_c_floor": ("the same FMI calls from C, on the native twins",
                           lambda: run_c_floor(replace=natives)),
    }  # fmt: skip


def measure(repeats: int) -> dict:
    """Every variant `repeats` rounds in turn; the best round of each, per step, and the ratios."""
    natives = {instance: build_native(name=name) for instance, name in NATIVE.items()}
    table = variants(natives)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
