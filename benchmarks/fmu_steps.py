"""Each FMU's calls of one step against the quadcosim/components/ work they wrap (docs/performance.md).

The components' work of one step is timed inside the no-FMI loop (benchmarks/no_fmi.py), piece
by piece, median over the 10 s: the controller's law (`Controller.outputs`, which the FMU
evaluates when its outputs are read), the motors' model switch and step, the body's step. The
FMUs' calls are the twelve of a Gauss-Seidel step made from C (floor.py's `call_costs`, median
of each call over 10 s), summed per FMU; its doStep alone beside them.
"""

from __future__ import annotations

from statistics import median
from time import perf_counter_ns

from quadcosim.components.rigid_body import euler_angles, euler_rates, unwrap

from .no_fmi import _configured
from .workload import STEP, STEPS, prepared, start_values


def components_us() -> dict[str, float]:
    """instance -> median microseconds of its components' work in one step."""
    p = prepared()
    values = start_values(p)
    setups = _configured(values)
    body, motors, control = setups["body"].body, setups["propulsion"].propulsion, setups["controller"]
    law, refs, s, w = control.controller, control.references, setups["body"].state, setups["propulsion"].w0
    models = motors.initial_models(w, int(p.checked.infos["propulsion"].variables["phase"].start))
    angles = euler_angles(s)
    rates = euler_rates(s, angles)
    phi, theta, psi = angles
    psi = unwrap(psi, values["body"].get("psi0", 0.0))
    times = {"controller": [], "propulsion": [], "body": []}
    clock = perf_counter_ns
    for _ in range(STEPS):
        t0 = clock()
        out = law.outputs(phi, theta, psi, *rates, *refs)
        t1 = clock()
        models, K, a = motors.select(w, out[8], models)
        w_new = motors.advance(w, out[:4], K, a, STEP, motors.V_max)
        t2 = clock()
        s = body.advance(s, w_new, STEP, w_prev=w)
        t3 = clock()
        times["controller"].append(t1 - t0)
        times["propulsion"].append(t2 - t1)
        times["body"].append(t3 - t2)
        w = w_new
        angles = euler_angles(s)
        rates = euler_rates(s, angles)
        phi, theta, psi_new = angles
        psi = unwrap(psi_new, psi)
    return {name: median(ns) / 1e3 for name, ns in times.items()}


def per_fmu(calls: list[dict], components: dict[str, float]) -> dict[str, dict]:
    """instance -> its doStep and all its calls of a step from C [us], their ratios to components."""
    result = {}
    for name, work in components.items():
        mine = [c for c in calls if c["instance"] == name]
        step = next(c["median_c_us"] for c in mine if c["call"] == "fmi2DoStep")
        every = sum(c["median_c_us"] for c in mine)
        result[name] = {
            "components_us": work,
            "do_step_us": step,
            "calls_us": every,
            "do_step_ratio": step / work,
            "calls_ratio": every / work,
        }
    return result
