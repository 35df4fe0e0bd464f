"""The cost of an isolated instance: `python benchmarks/isolation.py [--repeats N]`.

In one invocation, the hover recovery (10 s at 1 ms, 10,000 communication steps) through our
Gauss-Seidel master recording every output: in one process on the Python path (QUADCOSIM_KERNEL
=off: an isolated run takes it, so it is the baseline), in one process as a run goes by default
(the compiled kernel), and with the body isolated (`isolate=("body",)`, its FMU in a process of
its own, quadcosim/orchestrator/fmi/isolated.py), then with every instance isolated. The variants
run in turn, `--repeats` rounds; each figure is the best round (least wall time of the stepping
loop: the machine is shared, other programs only ever add). The CPU time is the whole run's, the
worker processes' included (getrusage of the process and its reaped children). Each isolated
run's results are checked bit for bit against the Python path's, and a bare round trip over
a socket pair to a worker process is timed too (what an isolated call costs). Writes
benchmarks/isolation_results.json and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import subprocess
import sys
from multiprocessing.connection import Connection
from pathlib import Path
from time import perf_counter

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.workload import SCENARIO, STEP, STEPS, STOP, prepared
from quadcosim.orchestrator.engine.kernel import ENVIRONMENT_VARIABLE as KERNEL_VARIABLE
from quadcosim.orchestrator.runs.run import execute

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "isolation_results.json"
#: Name -> (description, QUADCOSIM_KERNEL, instances isolated).
VARIANTS = {
    "python_path": ("one process, the Python path", "off", ()),
    "kernel": ("one process, the compiled kernel (a run's default)", "auto", ()),
    "body_isolated": ("the body isolated (its FMU in a process of its own)", "auto", ("body",)),
    "all_isolated": ("every instance isolated (three worker processes)", "auto", ("all",)),
}


def _cpu_s() -> float:
    """User and system CPU time [s] of this process and its reaped children."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        total += usage.ru_utime + usage.ru_stime
    return total


def run(kernel: str, isolate: tuple[str, ...]):
    """One 10 s run: (its Result, the stepping loop's wall time [s], the whole run's CPU time [s])."""
    os.environ[KERNEL_VARIABLE] = kernel
    p = prepared(isolate=isolate)
    cpu = _cpu_s()
    result = execute(p)
    cpu = _cpu_s() - cpu
    if not result.complete:
        raise RuntimeError(f"the run failed: {result.error}")
    return result, result.outcome.wall_time_s, cpu


#: An echo worker: answers each message as an isolated instance's worker answers a call.
_ECHO = """
import sys
from multiprocessing.connection import Connection
pipe = Connection(int(sys.argv[1]))
while pipe.recv() is not None:
    pipe.send(("ok", None, 0.0, False, []))
"""


def round_trip_us(n: int = 20_000) -> float:
    """The wall time [us] of one bare round trip over a socket pair to a worker process, a step's
    message out (the body's inputs, the method, its arguments) and an empty answer back: what an
    isolated call costs beyond the FMU's own work."""
    ours, theirs = socket.socketpair()
    fd = theirs.fileno()
    worker = subprocess.Popen([sys.executable, "-c", _ECHO, str(fd)], pass_fds=(fd,))
    theirs.close()
    pipe = Connection(ours.detach())
    message = ([("inputs", [bytes(8 * 7)])], "do_step", (0.5, 0.001))
    for k in range(n // 10 + n):
        if k == n // 10:  # after a warm-up
            began = perf_counter()
        pipe.send(message)
        pipe.recv()
    elapsed = perf_counter() - began
    pipe.send(None)
    worker.wait()
    return elapsed / n * 1e6


def measure(repeats: int) -> dict:
    """Every variant `repeats` rounds in turn; the best round of each, per step, and the costs."""
    rounds: dict[str, list[tuple[float, float]]] = {name: [] for name in VARIANTS}
    results = {}
    for _ in range(repeats):
        for name, (_, kernel, isolate) in VARIANTS.items():
            result, wall, cpu = run(kernel, isolate)
            rounds[name].append((wall, cpu))
            results[name] = result
    reference = results["python_path"]
    figures = {}
    for name, (description, _, _) in VARIANTS.items():
        wall, cpu = min(rounds[name])
        r = results[name]
        figures[name] = {
            "description": description,
            "isolated": r.settings["isolated"],
            "wall_us_per_step": wall / STEPS * 1e6,
            "cpu_us_per_step": cpu / STEPS * 1e6,
            "wall_s_rounds": [w for w, _ in rounds[name]],
            "bit_for_bit": bool(
                np.array_equal(r.time, reference.time)
                and all(np.array_equal(r.columns[k], reference.columns[k]) for k in reference.columns)
            ),
        }
    wall = {name: f["wall_us_per_step"] for name, f in figures.items()}
    return {
        "workload": {"scenario": SCENARIO, "step_s": STEP, "stop_s": STOP, "steps": STEPS,
                     "repeats": repeats},
        "variants": figures,
        "body_isolated_cost_us_per_step": wall["body_isolated"] - wall["python_path"],
        "body_isolated_over_python_path": wall["body_isolated"] / wall["python_path"],
        "body_isolated_over_kernel": wall["body_isolated"] / wall["kernel"],
        "all_isolated_cost_us_per_step": wall["all_isolated"] - wall["python_path"],
        "bare_round_trip_us": min(round_trip_us() for _ in range(repeats)),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Measure, write benchmarks/isolation_results.json, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="rounds of every variant (default 5)")
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"the JSON file (default {RESULTS})")
    args = parser.parse_args(argv)
    results = measure(args.repeats)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    for name, figure in results["variants"].items():
        print(f"{name:14s} {figure['wall_us_per_step']:8.2f} us/step wall  {figure['cpu_us_per_step']:8.2f} "
              f"us/step CPU  bit for bit {figure['bit_for_bit']}  {figure['description']}")
    print(f"the body isolated costs {results['body_isolated_cost_us_per_step']:.1f} us a step over the "
          f"Python path ({results['body_isolated_over_python_path']:.2f}x; "
          f"{results['body_isolated_over_kernel']:.2f}x the kernel's run); a bare round trip "
          f"{results['bare_round_trip_us']:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
