"""Where our native loop's time per step goes, beside the C loop on the same FMUs (native_loop.py).

The C loop (c_floor.c) makes the twelve FMI calls of a Gauss-Seidel step and nothing else. Our
master, on the compiled kernel (quadcosim/orchestrator/engine/kernel.c), also times each instance
(`time_per_fmu_s`: the clock read at each change of instance), copies the values between the
instances' buffers, records every output into the recorder's block (a row per point, in memory
the run has never touched before: page faults) and returns to Python at the progress reports and
when a block is full. `split` measures the part of each: the CPU time inside `qc_advance` against
the whole loop's, the returns to Python, the clock readings per step and the cost of one, the
minor page faults of the stepping loop and the cost of one. Whether a run faults depends on what
the process did before: glibc serves the recorder's blocks from memory freed by earlier runs
once its thresholds have grown, so `split` also counts them in the first run of a fresh process
(`python -m benchmarks.native_costs`, which prints that run's faults).
"""

from __future__ import annotations

import ctypes
import json
import mmap
import resource
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from time import perf_counter_ns, process_time

from quadcosim.orchestrator.compiled import build_library
from quadcosim.orchestrator.engine.execution import Execution
from quadcosim.orchestrator.engine.kernel import Kernel

from .floor import C_SOURCE
from .ours import run_ours
from .workload import STEPS

PAGE = mmap.PAGESIZE


@contextmanager
def instrumented(stats: dict):
    """While active, every kernel bound counts its returns and CPU time inside qc_advance, and
    every Execution.advance its minor page faults, into `stats` (added to)."""
    bind, advance, raw_bind = Kernel.bind, Execution.advance, Kernel.__dict__["bind"]

    def timed_bind(*args, **kwargs):
        kernel = bind(*args, **kwargs)
        if kernel is not None:
            inner = kernel._advance

            def timed(run):
                began = process_time()
                status = inner(run)
                stats["kernel_cpu_s"] += process_time() - began
                stats["returns"] += 1
                return status

            kernel._advance = timed
            stats["clock_readings_per_step"] = clock_readings(kernel)
        return kernel

    def counted(self, until):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        try:
            return advance(self, until)
        finally:
            stats["page_faults"] += resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

    Kernel.bind, Execution.advance = staticmethod(timed_bind), counted
    try:
        yield stats
    finally:
        Kernel.bind, Execution.advance = raw_bind, advance


def clock_readings(kernel: Kernel) -> int:
    """Clock readings per step of a one-phase plan: before it, at each change of instance, after it."""
    slaves = [op.slave for op in kernel._ops]
    return 2 + sum(a != b for a, b in zip(slaves, slaves[1:]))


def clock_ns(readings: int = 1_000_000) -> float:
    """The cost of one reading of the kernel's clock (CLOCK_MONOTONIC) [ns], from C."""
    library = ctypes.CDLL(str(build_library(C_SOURCE)))
    library.clock_ns.argtypes, library.clock_ns.restype = [ctypes.c_long], ctypes.c_double
    return min(library.clock_ns(readings) for _ in range(5))


def page_fault_us(pages: int = 512) -> float:
    """The cost of the first write to a page of fresh memory (a minor fault) [us]: `pages` pages
    of a new anonymous mapping, one byte each, the best of five."""
    best = float("inf")
    for _ in range(5):
        with mmap.mmap(-1, pages * PAGE) as memory:
            began = perf_counter_ns()
            for k in range(0, pages * PAGE, PAGE):
                memory[k] = 1
            best = min(best, (perf_counter_ns() - began) / pages / 1e3)
    return best


def split(natives: dict[str, Path], repeats: int) -> dict:
    """The native loop's cost per step taken apart, from the best of `repeats` runs (least CPU)."""
    runs = []
    for _ in range(repeats):
        stats = {"kernel_cpu_s": 0.0, "returns": 0, "page_faults": 0}
        with instrumented(stats):
            stats["cpu_s"] = run_ours(replace=natives)["cpu_s"]
        runs.append(stats)
    best = min(runs, key=lambda r: r["cpu_s"])
    reading, fault = clock_ns(), page_fault_us()
    fresh = fresh_process_faults(natives)
    per_step = 1e6 / STEPS
    return {
        "loop_cpu_us_per_step": best["cpu_s"] * per_step,
        "inside_qc_advance_cpu_us_per_step": best["kernel_cpu_s"] * per_step,
        "python_between_kernel_calls_us_per_step": (best["cpu_s"] - best["kernel_cpu_s"]) * per_step,
        "returns_to_python": best["returns"],
        "clock_readings_per_step": best["clock_readings_per_step"],
        "clock_reading_ns": reading,
        "clock_us_per_step": best["clock_readings_per_step"] * reading / 1e3,
        "page_faults_per_run": best["page_faults"],
        "page_fault_us": fault,
        "page_faults_us_per_step": best["page_faults"] * fault * per_step / 1e6,
        "page_faults_first_run_of_a_fresh_process": fresh,
        "page_faults_first_run_us_per_step": fresh * fault * per_step / 1e6,
    }


def fresh_process_faults(natives: dict[str, Path]) -> int:
    """The minor page faults of the stepping loop of the first native run of a new process."""
    root = str(Path(__file__).resolve().parent.parent)
    given = json.dumps({instance: str(fmu) for instance, fmu in natives.items()})
    command = [sys.executable, "-m", "benchmarks.native_costs", given]
    done = subprocess.run(command, cwd=root, capture_output=True, text=True, check=True)
    return int(done.stdout.split()[-1])


def main(argv: list[str]) -> None:
    """One native run (argv[0]: the natives as JSON, instance -> FMU); prints its loop's page faults."""
    stats = {"kernel_cpu_s": 0.0, "returns": 0, "page_faults": 0}
    with instrumented(stats):
        run_ours(replace={k: Path(v) for k, v in json.loads(argv[0]).items()})
    print(stats["page_faults"])


if __name__ == "__main__":
    main(sys.argv[1:])
