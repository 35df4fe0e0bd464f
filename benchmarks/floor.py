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
from Python for less.
"""

from __future__ import annotations

import ctypes
from time import perf_counter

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

from orchestrator.fmu import extract_fmu

from .workload import STEP, STEPS, prepared, start_values

ATTITUDE = ("phi", "theta", "psi", "phi_dot", "theta_dot", "psi_dot")
ROTORS = (1, 2, 3, 4)


def _ignore(env, instance, status, category, message):
    pass


_LOGGER = fmi2CallbackLoggerTYPE(_ignore)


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


def run_floor(out_dir) -> dict:
    """One 10 s run; {'loop_s': wall time of the stepping loop, 'final': body outputs at the end}."""
    p = prepared(out_dir)
    values = start_values(p)
    ins = {name: Instance(name, info, values[name]) for name, info in p.checked.infos.items()}
    ctrl, prop, body = ins["controller"], ins["propulsion"], ins["body"]
    for i in ins.values():
        i.fmu.enterInitializationMode()
    for i in ins.values():
        i.fmu.exitInitializationMode()
    body_names = ATTITUDE + tuple(v.name for v in body.info.outputs if v.name not in ATTITUDE)
    b_out_vr, b_out = body.refs(body_names), (fmi2Real * len(body_names))()
    n_b = len(body_names)
    c_in_vr = ctrl.refs(ATTITUDE)
    c_out_names = tuple(f"V{i}" for i in ROTORS) + tuple(f"U{i}" for i in ROTORS)
    c_out_vr, c_out = ctrl.refs(c_out_names), (fmi2Real * 8)()
    c_phase_vr, c_phase = ctrl.refs(("phase",)), (fmi2Integer * 1)()
    p_in_vr, p_phase_vr = prop.refs(tuple(f"V{i}" for i in ROTORS)), prop.refs(("phase",))
    p_w_vr, p_w = prop.refs(tuple(f"w{i}" for i in ROTORS)), (fmi2Real * 4)()
    p_m_vr, p_m = prop.refs(tuple(f"model{i}" for i in ROTORS)), (fmi2Integer * 4)()
    b_in_vr = body.refs(tuple(f"w{i}" for i in ROTORS))
    cc, pc, bc = ctrl.c, prop.c, body.c
    c_step, c_set, c_get, c_geti = (
        ctrl.dll.fmi2DoStep,
        ctrl.dll.fmi2SetReal,
        ctrl.dll.fmi2GetReal,
        ctrl.dll.fmi2GetInteger,
    )
    p_set, p_seti, p_step, p_get, p_geti = (
        prop.dll.fmi2SetReal,
        prop.dll.fmi2SetInteger,
        prop.dll.fmi2DoStep,
        prop.dll.fmi2GetReal,
        prop.dll.fmi2GetInteger,
    )
    b_set, b_step, b_get = body.dll.fmi2SetReal, body.dll.fmi2DoStep, body.dll.fmi2GetReal
    # consistent start, as the master's initialize(): every output, then the controller's
    b_get(bc, b_out_vr, n_b, b_out)
    p_get(pc, p_w_vr, 4, p_w)
    p_geti(pc, p_m_vr, 4, p_m)
    c_set(cc, c_in_vr, 6, b_out)
    c_get(cc, c_out_vr, 8, c_out)
    c_geti(cc, c_phase_vr, 1, c_phase)
    h = STEP
    began = perf_counter()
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
    loop = perf_counter() - began
    final = dict(zip(body_names, b_out))
    for i in ins.values():
        i.free()
    return {"loop_s": loop, "final": final}
