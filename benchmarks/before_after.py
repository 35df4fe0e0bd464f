"""Two checkouts of this project, one against the other: the cost per step and the results.

    python benchmarks/before_after.py BEFORE AFTER [--rounds N] [--cpu K] [--out FILE]

BEFORE and AFTER are source trees of this project (e.g. `git worktree add /tmp/before c44151c`;
a tree of the layout before quadcosim/ held every subpackage needs a folder that links them in).
Each variant (the hover recovery, 10 s at 1 ms, under each master and coupling, on the compiled
kernel and on the Python path; the adaptive master from a first step of 1 ms) runs in a fresh
process of each tree in turn, `--rounds` times, pinned to one CPU; a run's cost is the CPU time
of its stepping loop per step, read through the public API's progress reports, and each tree's
figure is its best round (other programs on the machine only ever add). Beside the costs it says
whether the two trees' results are the same bit for bit: a SHA-256 of the time and every
recorded column of each run. Only the public API (`quadcosim.run`) is used, so any two versions
compare. Writes a JSON file (default benchmarks/before_after.json) and prints a table with the
ratios after / before.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

#: Name -> (quadcosim.run keywords, QUADCOSIM_KERNEL).
VARIANTS = {
    "gauss-seidel": ({"master": "gauss-seidel"}, "auto"),
    "jacobi": ({"master": "jacobi"}, "auto"),
    "gauss-seidel, derivatives": ({"master": "gauss-seidel", "coupling": "derivatives"}, "auto"),
    "gauss-seidel, Python path": ({"master": "gauss-seidel"}, "off"),
    "jacobi, derivatives, Python path": ({"master": "jacobi", "coupling": "derivatives"}, "off"),
    "adaptive": ({"master": "adaptive"}, "auto"),
}
STEPS = 10_000
#: Run in the tree's own interpreter process: prints {"cpu_us", "wall_us", "digest"}.
PROBE = """
import hashlib, json, sys
from time import process_time
import numpy as np
import quadcosim
clock = []
result = quadcosim.run("hover-recovery", step=1e-3, progress=lambda f: clock.append((f, process_time())),
                       **json.loads(sys.argv[1]))
assert result.complete, result.outcome.error
(f0, c0), (f1, c1) = clock[0], clock[-1]
digest = hashlib.sha256(np.asarray(result.time).tobytes())
for name, column in result.columns.items():
    digest.update(name.encode() + np.asarray(column).tobytes())
steps = result.outcome.steps
print(json.dumps({"cpu_us": (c1 - c0) / (f1 - f0) / steps * 1e6,
                  "wall_us": result.outcome.wall_time_s / steps * 1e6, "digest": digest.hexdigest()}))
"""


def measure(tree: Path, keywords: dict, kernel: str, cpu: int) -> dict:
    """One run of the hover recovery in a fresh process of `tree`, pinned to `cpu`."""
    env = {**os.environ, "PYTHONPATH": str(tree), "QUADCOSIM_KERNEL": kernel}
    command = [sys.executable, "-c", PROBE, json.dumps(keywords)]
    done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True,
                          preexec_fn=lambda: os.sched_setaffinity(0, {cpu}))  # fmt: skip
    if done.returncode != 0:
        raise RuntimeError(f"{tree}: {keywords}: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(before: Path, after: Path, rounds: int, cpu: int, names: list[str]) -> dict:
    """Variant -> {"before": best round, "after": best round, "ratio", "same_results"}."""
    found = {}
    for name in names:
        keywords, kernel = VARIANTS[name]
        runs = {"before": [], "after": []}
        for _ in range(rounds):
            for side, tree in (("before", before), ("after", after)):
                runs[side].append(measure(tree, keywords, kernel, cpu))
        best = {side: min(values, key=lambda r: r["cpu_us"]) for side, values in runs.items()}
        digests = {r["digest"] for values in runs.values() for r in values}
        found[name] = {**best, "ratio": best["after"]["cpu_us"] / best["before"]["cpu_us"],
                       "same_results": len(digests) == 1}  # fmt: skip
        print(f"{name:34s} {best['before']['cpu_us']:7.1f} {best['after']['cpu_us']:7.1f} us/step "
              f"x{found[name]['ratio']:.3f}  {'same' if len(digests) == 1 else 'DIFFERENT'} results",
              flush=True)  # fmt: skip
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="the source tree measured first")
    parser.add_argument("after", type=Path, help="the source tree compared with it")
    parser.add_argument("--rounds", type=int, default=5, help="runs of each variant per tree (default 5)")
    parser.add_argument("--cpu", type=int, default=max(os.sched_getaffinity(0)), help="the CPU to pin to")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("before_after.json"))
    parser.add_argument("--variant", action="append", choices=list(VARIANTS), dest="variants",
                        help="run only this variant (repeatable; default: all)")  # fmt: skip
    args = parser.parse_args(argv)
    names = args.variants or list(VARIANTS)
    found = compare(args.before.resolve(), args.after.resolve(), args.rounds, args.cpu, names)
    load = os.getloadavg()
    document = {"before": str(args.before), "after": str(args.after), "rounds": args.rounds,
                "cpu": args.cpu, "load_average": load, "steps": STEPS, "variants": found}  # fmt: skip
    args.out.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
