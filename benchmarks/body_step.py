"""The rigid body's doStep at 1 ms against the same step of quadcosim/components/, and where the time goes.

Four levels of the same step, each timed call by call (median of `calls` calls, hover speeds held,
the body tilted as in the hover recovery):

    components   RigidBody.advance(s, w, h, w_prev)              the physics alone
    slave        the FMU script's advance(h): the physics + the 16 outputs (Euler angles, rates)
    runtime      SlaveBase.do_step(t, h) (quadcosim/fmus/runtime): + the checks of t and h,
                 the snapshot for a Discard
    fmi          fmi2DoStep through ctypes: + pythonfmu's C++ wrapper and the ctypes call
    fmi from C   fmi2DoStep from C with the GIL held (benchmarks/c_floor.c), as our kernel calls it

The slave levels call the very class the FMU carries (imported from its extracted resources/),
in this process, without FMI. Then cProfile runs the doSteps through FMI, for the functions
behind them. fmi2SetReal of the 4 inputs and fmi2GetReal of the 16 outputs are timed through FMI
and as the slave's own set_real/get_real; their difference is pythonfmu's C++ and ctypes, and
`native_call_us` times a call to a C FMU, which is ctypes alone.
"""

from __future__ import annotations

import cProfile
import importlib
import pstats
import sys
from collections.abc import Callable
from pathlib import Path
from statistics import median
from time import perf_counter_ns

from fmpy.fmi2 import fmi2Real

from quadcosim.components.parameters import load_parameters
from quadcosim.components.rigid_body import RigidBody, state_from_euler
from quadcosim.orchestrator.fmi.fmu import extract_fmu, read_fmu

from .floor import Instance, c_median_us
from .workload import STEP, prepared, start_values

STATE = ("x0", "y0", "z0", "phi0", "theta0", "psi0", "vx0", "vy0", "vz0", "p0", "q0", "r0")


def _median_us(call: Callable[[int], object], calls: int, first: int = 0) -> float:
    """Median microseconds of call(n) for n = first, first + 1, ... (`calls` calls)."""
    times = []
    for n in range(first, first + calls):
        t0 = perf_counter_ns()
        call(n)
        times.append(perf_counter_ns() - t0)
    return median(times) / 1e3


def _slave_class(info):
    """The slave class an FMU carries, imported from its extraction (the module the FMU loads)."""
    resources = extract_fmu(info) / "resources"
    module_name = (resources / "slavemodule.txt").read_text().strip()
    if str(resources) not in sys.path:
        sys.path.insert(0, str(resources))
    return getattr(importlib.import_module(module_name), info.model_name), resources


def _in_python(info, values: dict, w: tuple):
    """An initialised instance of the FMU's slave class, called directly (no FMI)."""
    cls, resources = _slave_class(info)
    slave = cls(instance_name="benchmark", resources=str(resources))
    slave.setup_experiment(0.0)
    refs = {name: v.value_reference for name, v in info.variables.items()}
    for name, value in values.items():
        setter = {float: slave.set_real, bool: slave.set_boolean}.get(type(value), slave.set_integer)
        setter([refs[name]], [value])
    slave.set_real([refs[f"w{i}"] for i in (1, 2, 3, 4)], list(w))
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def measure(calls: int = 5000, profile_rows: int = 14) -> dict:
    """Median microseconds per call at each level, their ratios, and the cProfile of the FMI level."""
    p = prepared()
    info, values = p.checked.infos["body"], start_values(p)["body"]
    params = load_parameters().replace(**{k: v for k, v in values.items() if k in ("m", "b", "g")})
    w = (params.hover_speed,) * 4
    h = STEP
    body = RigidBody(params)
    s = [state_from_euler(*(values.get(name, 0.0) for name in STATE))]

    def physics(n):
        s[0] = body.advance(s[0], w, h, w_prev=w)

    result = {"components_us": _median_us(physics, calls)}
    slave = _in_python(info, values, w)
    result["slave_advance_us"] = _median_us(lambda n: slave.advance(h), calls)
    slave = _in_python(info, values, w)
    result["slave_do_step_us"] = _median_us(lambda n: slave.do_step(n * h, h), calls)
    refs = [info.variables[f"w{i}"].value_reference for i in (1, 2, 3, 4)]
    result["slave_set_real_4_us"] = _median_us(lambda n: slave.set_real(refs, list(w)), calls)
    out_names = [v.name for v in info.outputs]
    out_vrs = [info.variables[name].value_reference for name in out_names]
    result["slave_get_real_16_us"] = _median_us(lambda n: slave.get_real(out_vrs), calls)

    fmu = Instance("body", info, values)
    w_refs, w_values = fmu.refs([f"w{i}" for i in (1, 2, 3, 4)]), (fmi2Real * 4)(*w)
    out_refs, out_values = fmu.refs(out_names), (fmi2Real * len(out_names))()
    n_out = len(out_names)
    dll, c = fmu.dll, fmu.c
    set_real, do_step, get_real = dll.fmi2SetReal, dll.fmi2DoStep, dll.fmi2GetReal
    set_real(c, w_refs, 4, w_values)
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    result["fmi_do_step_us"] = _median_us(lambda n: do_step(c, n * h, h, 1), calls)
    result["fmi_set_real_4_us"] = _median_us(lambda n: set_real(c, w_refs, 4, w_values), calls)
    result["fmi_get_real_16_us"] = _median_us(lambda n: get_real(c, out_refs, n_out, out_values), calls)
    (result["fmi_do_step_c_us"],) = c_median_us(
        [("body", "fmi2DoStep", do_step, (c, None, h, 1))], calls, calls
    )
    result["ratio_fmi_to_components"] = result["fmi_do_step_c_us"] / result["components_us"]

    profiler = cProfile.Profile()
    profiler.enable()
    for n in range(2 * calls, 3 * calls):
        do_step(c, n * h, h, 1)
    profiler.disable()
    fmu.free()
    stats = pstats.Stats(profiler)
    rows = []
    for (file, line, function), (_, ncalls, tottime, cumtime, _) in stats.stats.items():
        rows.append(
            {
                "function": f"{Path(file).name}:{line}({function})",
                "calls_per_step": ncalls / calls,
                "self_us_per_step": tottime / calls * 1e6,
                "cumulative_us_per_step": cumtime / calls * 1e6,
            }
        )
    rows.sort(key=lambda r: -r["self_us_per_step"])
    result["profile_total_us_per_step"] = stats.total_tt / calls * 1e6
    result["profile"] = rows[:profile_rows]
    return result


def native_call_us(fmu_path: Path, calls: int = 5000) -> float:
    """Median microseconds of fmi2GetReal of 4 values on a native (C) FMU: ctypes' share of a call."""
    info = read_fmu(fmu_path)
    fmu = Instance("native", info, {})
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    refs, values = fmu.refs([f"w{i}" for i in (1, 2, 3, 4)]), (fmi2Real * 4)()
    get_real, c = fmu.dll.fmi2GetReal, fmu.c
    try:
        return _median_us(lambda n: get_real(c, refs, 4, values), calls)
    finally:
        fmu.free()
