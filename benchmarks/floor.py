"""(c) The FMI floor: the FMI calls of our Gauss-Seidel master on the three FMUs, and nothing else.

Per communication step, in the master's order (controller -> propulsion -> body), the same twelve
calls with the same value counts:

    controller  fmi2DoStep
    propulsion  fmi2SetReal(V1..V4), fmi2SetInteger(phase), fmi2DoStep,
                fmi2GetReal(w1..w4), fmi2GetInteger(model1..4)
    body        fmi2SetReal(w1..w4), fmi2DoStep, fmi2GetReal(all 16 outputs)
    controller  fmi2SetReal(attitude), fmi2GetReal(V1..V4, U1..U4), fmi2GetInteger(phase)

Values move without a single copy: an FMU's output array is the next one's input array (the body's
outputs are read with the six attitude variables first, so that their first six elements are the
controller's inputs). No status checks, no timers, no recording: no master could make these calls
from Python for less. `run_c_floor` makes the same calls from C (benchmarks/c_floor.c, compiled
into the cache and called once for the whole run): the limit of any master on these FMUs.
"""

from __future__ import annotations

import ctypes
from contextlib import contextmanager
from pathlib import Path
from statistics import median
from time import perf_counter, perf_counter_ns, process_time

from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

from quadcosim.orchestrator.compiled import build_library
from quadcosim.orchestrator.fmi.fmu import extract_fmu

from .workload import STEP, STEPS, prepared, start_values

C_SOURCE = Path(__file__).with_name("c_floor.c")
ATTITUDE = ("phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot")
ROTORS = (1, 2, 3, 4)


def _ignore(env, instance, status, category, message):
    pass


_LOGGER = fmi2CallbackLoggerTYPE(_ignore)


class _Call(ctypes.Structure):
    """One FMI call of c_floor.c: a doStep when `vr` is NULL."""

    _fields_ = [
        ("fn", ctypes.c_void_p),
        ("component", ctypes.c_void_p),
        ("vr", ctypes.c_void_p),
        ("count", ctypes.c_size_t),
        ("values", ctypes.c_void_p),
    ]


def c_calls(calls) -> tuple:
    """c_floor.c's library (called with the GIL held, as our kernel is) and `calls`, entries
    (instance, FMI function name, function, arguments) as in `Floor.calls`, as its call array."""
    library = ctypes.PyDLL(str(build_library(C_SOURCE)))
    array = (_Call * len(calls))()
    for k, (_, _, fn, (component, vr, n, values)) in enumerate(calls):
        address = ctypes.cast(fn, ctypes.c_void_p).value
        if vr is None:
            array[k] = _Call(address, component)
        else:
            array[k] = _Call(address, component, ctypes.addressof(vr), n, ctypes.addressof(values))
    return library, array


def c_median_us(calls, steps: int, first: int = 0) -> list[float]:
    """The median microseconds of each of `calls` (as `c_calls` takes them) made from C, in turn,
    for `steps` steps of STEP from t = first STEP."""
    library, array = c_calls(calls)
    ns = (ctypes.c_int64 * (steps * len(array)))()
    library.floor_times(
        array, len(array), ctypes.c_double(STEP), ctypes.c_long(first), ctypes.c_long(steps), ns
    )
    return [median(ns[k :: len(array)]) / 1e3 for k in range(len(array))]


class Instance:
    """One FMU instance through fmpy, logging on like our master's, for raw calls."""

    def __init__(self, name: str, info, values: dict[str, object]):
        self.info = info
        self.fmu = FMU2Slave(
            guid=info.guid,
            unzipDirectory=str(extract_fmu(info)),
            modelIdentifier=info.model_identifier,
            instanceName=name,
        )
        self.callbacks = fmi2CallbackFunctions(
            logger=_LOGGER,
            allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
            freeMemory=fmi2CallbackFreeMemoryTYPE(free),
        )
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0, stopTime=STEP * STEPS)
        for variable, value in values.items():
            v = info.variables[variable]
            setter = {
                "Real": self.fmu.setReal,
                "Boolean": self.fmu.setBoolean,
                "String": lambda refs, values: self.fmu.setString(refs, [str(x).encode() for x in values]),
            }.get(v.type, self.fmu.setInteger)
            setter([v.value_reference], [value])
        self.dll, self.c = self.fmu.dll, self.fmu.component

    def refs(self, names) -> ctypes.Array:
        return (fmi2ValueReference * len(names))(*(self.info.variables[n].value_reference for n in names))

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


class Floor:
    """The three instances, initialised as by the master, with the arrays of the twelve calls.

    `replace`: instance -> another FMU for it (the native twins), as `quadcosim run --replace`.
    """

    def __init__(self, replace: dict[str, Path] | None = None):
        p = prepared(replace=replace)
        values = start_values(p)
        self.instances = {name: Instance(name, info, values[name]) for name, info in p.checked.infos.items()}
        ctrl, prop, body = (self.instances[name] for name in ("controller", "propulsion", "body"))
        self.body_names = ATTITUDE + tuple(v.name for v in body.info.outputs if v.name not in ATTITUDE)
        n_b = len(self.body_names)
        self.b_out = b_out = (fmi2Real * n_b)()
        c_out, c_phase = (fmi2Real * 8)(), (fmi2Integer * 1)()
        p_w, p_m = (fmi2Real * 4)(), (fmi2Integer * 4)()
        V, U = tuple(f"V{i}" for i in ROTORS), tuple(f"U{i}" for i in ROTORS)
        w, models = tuple(f"w{i}" for i in ROTORS), tuple(f"model{i}" for i in ROTORS)
        cc, pc, bc = ctrl.c, prop.c, body.c
        C, P, B = ctrl.dll, prop.dll, body.dll
        #: (instance, FMI function, function, arguments; None where doStep takes the time)
        self.calls = (
            ("controller", "fmi2DoStep", C.fmi2DoStep, (cc, None, STEP, 1)),
            ("propulsion", "fmi2SetReal", P.fmi2SetReal, (pc, prop.refs(V), 4, c_out)),
            ("propulsion", "fmi2SetInteger", P.fmi2SetInteger, (pc, prop.refs(("phase",)), 1, c_phase)),
            ("propulsion", "fmi2DoStep", P.fmi2DoStep, (pc, None, STEP, 1)),
            ("propulsion", "fmi2GetReal", P.fmi2GetReal, (pc, prop.refs(w), 4, p_w)),
            ("propulsion", "fmi2GetInteger", P.fmi2GetInteger, (pc, prop.refs(models), 4, p_m)),
            ("body", "fmi2SetReal", B.fmi2SetReal, (bc, body.refs(w), 4, p_w)),
            ("body", "fmi2DoStep", B.fmi2DoStep, (bc, None, STEP, 1)),
            ("body", "fmi2GetReal", B.fmi2GetReal, (bc, body.refs(self.body_names), n_b, b_out)),
            ("controller", "fmi2SetReal", C.fmi2SetReal, (cc, ctrl.refs(ATTITUDE), 6, b_out)),
            ("controller", "fmi2GetReal", C.fmi2GetReal, (cc, ctrl.refs(V + U), 8, c_out)),
            ("controller", "fmi2GetInteger", C.fmi2GetInteger, (cc, ctrl.refs(("phase",)), 1, c_phase)),
        )
        outputs = (self.calls[8], self.calls[4], self.calls[5], self.calls[10], self.calls[11])
        in_order = (*self.calls[9:], *self.calls[1:3], *self.calls[4:7], self.calls[8])  # set, get
        # as the master's Execution: in initialization mode every output, then the values through
        # the connections once per instance in stepping order; after it, every output and the
        # controller's (algorithm.initialize)
        for i in self.instances.values():
            i.fmu.enterInitializationMode()
        for _, _, fn, args in (*outputs, *in_order * len(self.instances)):
            fn(*args)
        for i in self.instances.values():
            i.fmu.exitInitializationMode()
        for _, _, fn, args in (*outputs, *self.calls[9:]):
            fn(*args)

    def run(self) -> dict:
        """The 10 s: {'loop_s', 'cpu_s': the loop's wall and CPU time, 'final': the body's outputs}."""
        (
            (_, _, c_step, (cc, _, h, _)),
            (_, _, p_set, (pc, p_in_vr, _, c_out)),
            (_, _, p_seti, (_, p_phase_vr, _, c_phase)),
            (_, _, p_step, _),
            (_, _, p_get, (_, p_w_vr, _, p_w)),
            (_, _, p_geti, (_, p_m_vr, _, p_m)),
            (_, _, b_set, (bc, b_in_vr, _, _)),
            (_, _, b_step, _),
            (_, _, b_get, (_, b_out_vr, n_b, b_out)),
            (_, _, c_set, (_, c_in_vr, _, _)),
            (_, _, c_get, (_, c_out_vr, _, _)),
            (_, _, c_geti, (_, c_phase_vr, _, _)),
        ) = self.calls
        began, cpu = perf_counter(), process_time()
        for n in range(STEPS):
            t = n * h
            c_step(cc, t, h, 1)
            p_set(pc, p_in_vr, 4, c_out)
            p_seti(pc, p_phase_vr, 1, c_phase)
            p_step(pc, t, h, 1)
            p_get(pc, p_w_vr, 4, p_w)
            p_geti(pc, p_m_vr, 4, p_m)
            b_set(bc, b_in_vr, 4, p_w)
            b_step(bc, t, h, 1)
            b_get(bc, b_out_vr, n_b, b_out)
            c_set(cc, c_in_vr, 6, b_out)
            c_get(cc, c_out_vr, 8, c_out)
            c_geti(cc, c_phase_vr, 1, c_phase)
        loop, cpu = perf_counter() - began, process_time() - cpu
        return {"loop_s": loop, "cpu_s": cpu, "final": dict(zip(self.body_names, b_out))}

    def run_c(self) -> dict:
        """The 10 s from C: as `run`, the twelve calls made by c_floor.c's loop."""
        library, calls = c_calls(self.calls)
        began, cpu = perf_counter(), process_time()
        library.floor_run(calls, len(calls), ctypes.c_double(STEP), ctypes.c_long(STEPS))
        loop, cpu = perf_counter() - began, process_time() - cpu
        return {"loop_s": loop, "cpu_s": cpu, "final": dict(zip(self.body_names, self.b_out))}

    def call_costs(self) -> list[dict]:
        """The 10 s with each call timed: the median microseconds of each of the twelve calls."""
        times = [[] for _ in self.calls]
        for n in range(STEPS):
            t = n * STEP
            for k, (_, _, fn, args) in enumerate(self.calls):
                args = (args[0], t, *args[2:]) if args[1] is None else args
                t0 = perf_counter_ns()
                fn(*args)
                times[k].append(perf_counter_ns() - t0)
        return [
            {
                "instance": instance,
                "call": call,
                "values": args[2] if args[1] is not None else None,
                "median_us": median(spent) / 1e3,
            }
            for (instance, call, _, args), spent in zip(self.calls, times)
        ]

    def free(self) -> None:
        for i in self.instances.values():
            i.free()


@contextmanager
def fresh_floor(replace: dict[str, Path] | None = None):
    """A Floor of three new instances (`replace`: as Floor's), freed afterwards."""
    floor = Floor(replace)
    try:
        yield floor
    finally:
        floor.free()


def run_floor() -> dict:
    """One 10 s run of the floor loop."""
    with fresh_floor() as floor:
        return floor.run()


def run_c_floor(replace: dict[str, Path] | None = None) -> dict:
    """One 10 s run of the floor loop in C (`replace`: as Floor's)."""
    with fresh_floor(replace) as floor:
        return floor.run_c()


def call_costs() -> list[dict]:
    """The median cost of each of the twelve calls over a 10 s run, from Python (ctypes) and, on a
    second 10 s run, from C (`median_c_us`, as our kernel makes them)."""
    with fresh_floor() as floor:
        costs = floor.call_costs()
    with fresh_floor() as floor:
        for cost, c_us in zip(costs, c_median_us(floor.calls, STEPS)):
            cost["median_c_us"] = c_us
    return costs
