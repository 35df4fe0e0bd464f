"""The rigid body's doStep at 1 ms against the same step of components/, and where the time goes.

Four levels of the same step, each timed call by call (median of `calls` calls, hover speeds held,
the body tilted as in the hover recovery):

    components   RigidBody.advance(s, w, h, w_prev)              the physics alone
    slave        the FMU script's advance(h): the physics + the 16 outputs (Euler angles, rates)
    slave_base   SlaveBase.do_step(t, h): + the checks of t and h, the snapshot for a Discard
    fmi          fmi2DoStep through ctypes: + pythonfmu's C++ wrapper and the ctypes call

The slave levels call the very class the FMU carries (imported from its extracted resources/),
in this process, without FMI. Then cProfile runs the doSteps through FMI, for the functions
behind them; fmi2SetReal of the 4 inputs and fmi2GetReal of the 16 outputs are timed too.
"""

from __future__ import annotations

import cProfile
import importlib
import pstats
import sys
from pathlib import Path
from statistics import median
from time import perf_counter_ns

from fmpy.fmi2 import fmi2Real

from components.parameters import load_parameters
from components.rigid_body import RigidBody, state_from_euler
from orchestrator.fmu import extract_fmu

from .floor import Instance
from .workload import STEP, prepared, start_values

STATE = ("x0", "y0", "z0", "phi0", "theta0", "psi0", "vx0", "vy0", "vz0", "p0", "q0", "r0")


def _median_us(times: list[int]) -> float:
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


def measure(out_dir, calls: int = 5000, profile_rows: int = 14) -> dict:
    """Median microseconds per call at each level, their ratios, and the cProfile of the FMI level."""
    p = prepared(out_dir)
    info, values = p.checked.infos["body"], start_values(p)["body"]
    params = load_parameters().replace(**{k: v for k, v in values.items() if k in ("m", "b", "g")})
    w = (params.hover_speed,) * 4
    h = STEP
    body = RigidBody(params)
    s = state_from_euler(*(values.get(name, 0.0) for name in STATE))
    times = []
    for _ in range(calls):
        t0 = perf_counter_ns()
        s = body.advance(s, w, h, w_prev=w)
        times.append(perf_counter_ns() - t0)
    result = {"components_us": _median_us(times)}

    slave = _in_python(info, values, w)
    times = []
    for _ in range(calls):
        t0 = perf_counter_ns()
        slave.advance(h)
        times.append(perf_counter_ns() - t0)
    result["slave_advance_us"] = _median_us(times)
    slave = _in_python(info, values, w)
    times = []
    for n in range(calls):
        t0 = perf_counter_ns()
        slave.do_step(n * h, h)
        times.append(perf_counter_ns() - t0)
    result["slave_do_step_us"] = _median_us(times)

    fmu = Instance("body", info, values)
    w_refs = fmu.refs([f"w{i}" for i in (1, 2, 3, 4)])
    w_values = (fmi2Real * 4)(*w)
    out_names = [v.name for v in info.outputs]
    out_refs, out_values = fmu.refs(out_names), (fmi2Real * len(out_names))()
    dll, c = fmu.dll, fmu.c
    dll.fmi2SetReal(c, w_refs, 4, w_values)
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    set_t, step_t, get_t = [], [], []
    set_real, do_step, get_real = dll.fmi2SetReal, dll.fmi2DoStep, dll.fmi2GetReal
    n_out = len(out_names)
    for n in range(calls):
        t0 = perf_counter_ns()
        set_real(c, w_refs, 4, w_values)
        t1 = perf_counter_ns()
        do_step(c, n * h, h, 1)
        t2 = perf_counter_ns()
        get_real(c, out_refs, n_out, out_values)
        t3 = perf_counter_ns()
        set_t.append(t1 - t0)
        step_t.append(t2 - t1)
        get_t.append(t3 - t2)
    result["fmi_do_step_us"] = _median_us(step_t)
    result["fmi_set_real_4_us"] = _median_us(set_t)
    result["fmi_get_real_16_us"] = _median_us(get_t)
    result["ratio_fmi_to_components"] = result["fmi_do_step_us"] / result["components_us"]

    profiler = cProfile.Profile()
    profiler.enable()
    for n in range(calls, 2 * calls):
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
