"""Where a step of (a) goes: one hover-recovery run of our master under cProfile, by origin.

The run is the whole of `execute`: loading the FMUs and making the Result are in it, a few
percent of a 10 s run.

cProfile counts the time of each Python function without its callees (a built-in such as
getattr or math.sin is counted with the functions that call it). A ctypes call into an FMU
is no Python function: its time, less the Python the FMU runs (the slave, pythonfmu's get/set,
quadcosim/components/), stays with the master's function that made the call. So the master's hot-path
functions (`Instance.set_inputs`, `get_outputs`, `do_step`) hold the cost of ctypes and of
pythonfmu's C++ wrapper besides their own few lines; with the compiled kernel
(quadcosim/orchestrator/engine/kernel.py) its one ctypes call holds the whole loop's C: the calls,
the copies, the recording. cProfile slows every Python call, so the shares, not the absolute times, are the
result.
"""

from __future__ import annotations

import cProfile
import pstats
from pathlib import Path

from .ours import run_ours
from .workload import STEPS

#: Origin of a function by its file: the first pattern found in the path wins.
ORIGINS = (
    ("/orchestrator/engine/kernel.py", "master: the compiled loop, its FMI calls (pythonfmu's C++ inside)"),
    ("/orchestrator/fmi/instance", "master: FMI calls (ctypes + pythonfmu's C++ inside)"),
    ("/orchestrator/", "master: the rest"),
    ("/pythonfmu/", "pythonfmu's Python (fmi2slave.py)"),
    ("/fmus/runtime/", "slaves: SlaveBase (quadcosim/fmus/runtime)"),
    ("/fmus/interface/", "slaves: the interface tables (quadcosim/fmus/interface)"),
    ("/fmus/slaves/", "slaves: the slave classes (quadcosim/fmus/slaves)"),
    ("_fmu_", "slaves: the three FMU scripts"),
    ("/components/", "quadcosim/components/: the physics"),
    ("/numpy/", "the Result's columns, made after the loop (numpy)"),
    ("/fmpy/", "set-up: fmpy (modelDescriptions, loading the FMUs)"),
    ("/pathlib.py", "set-up: paths and files (the FMUs' build check, extraction)"),
    ("/zipfile.py", "set-up: paths and files (the FMUs' build check, extraction)"),
)
OTHER = "other"


def origin(file: str) -> str:
    for pattern, name in ORIGINS:
        if pattern in file:
            return name
    return OTHER


def profile(rows: int = 12) -> dict:
    """Self time per step [us] under cProfile, by origin and for the top functions."""
    profiler = cProfile.Profile()
    profiler.enable()
    run_ours()
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    by_origin: dict[str, float] = {}
    functions = []
    for (file, line, function), (_, ncalls, tottime, _, callers) in stats.items():
        us = tottime / STEPS * 1e6
        if file == "~" and callers:  # a built-in (getattr, math.sin, ...): its callers' origins
            total = sum(c[2] for c in callers.values()) or 1.0
            for (caller_file, *_), c in callers.items():
                key = origin(caller_file)
                by_origin[key] = by_origin.get(key, 0.0) + us * c[2] / total
        else:
            by_origin[origin(file)] = by_origin.get(origin(file), 0.0) + us
        functions.append((us, ncalls / STEPS, f"{Path(file).name}:{line}({function})", origin(file)))
    functions.sort(reverse=True)
    total = sum(by_origin.values())
    return {
        "total_us_per_step": total,
        "by_origin_us_per_step": dict(sorted(by_origin.items(), key=lambda item: -item[1])),
        "top": [
            {"function": name, "origin": where, "calls_per_step": calls, "self_us_per_step": us}
            for us, calls, name, where in functions[:rows]
        ],
    }
