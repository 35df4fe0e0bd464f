"""An FMI 2.0 co-simulation instance through fmpy's fmi2 bindings: what FMI 2.0 does its own way.

The interface and every call both versions make alike are `Instance`'s
(quadcosim/orchestrator/fmi/instance.py); here:

- Messages. Each message is routed by the instance's handle, the componentEnvironment of the
  callbacks it was given, to that instance's last messages. The callback structs are never freed
  (an FMU keeps a pointer to its own and may use it up to fmi2FreeInstance, an abandoned one for
  ever): a freed instance's struct goes back to a pool for the next instance, so their number is
  that of the instances alive at once. Messages arrive unformatted (no printf arguments); '%%' is
  unescaped.
- The experiment: fmi2SetupExperiment after fmi2Instantiate and after fmi2Reset.
- The end of a simulation: a step answered fmi2Discard, and fmi2GetBooleanStatus says
  fmi2Terminated: the FMU ended the run at fmi2LastSuccessfulTime (`Terminated`).
"""

from __future__ import annotations

import ctypes
import threading
import weakref
from pathlib import Path
from time import perf_counter_ns

from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
    fmi2Integer,
    fmi2Real,
    fmi2String,
)

from .fmu import Variable
from .fmu3 import Type, value_type
from .instance import DISCARD, Instance, InstanceError, Terminated, Version

FMI2 = Version(
    fmi=2,
    statuses=("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"),
    fmu=FMU2Slave,
    state=fmi2FMUstate,
    state_name="FMUstate",
    real=fmi2Real,
    order=fmi2Integer,
    output_derivatives="fmi2GetRealOutputDerivatives",
    input_derivatives="fmi2SetRealInputDerivatives",
    sizes=False,
)
#: fmi2StatusKind values of the status inquiries.
LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3
#: The C type of each FMI 2.0 kind (an Enumeration is an Integer).
_CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean, "String": fmi2String}

#: Instantiated instances by the handle (componentEnvironment) of their callbacks.
_LIVE: weakref.WeakValueDictionary[int, Fmi2Instance] = weakref.WeakValueDictionary()


def _route(env, instance, status, category, message) -> None:
    """The one logger of every instance: keep the message with the live instance of that handle."""
    slave = _LIVE.get(env) if env else None
    if slave is not None:
        slave.log(status, message.decode("utf-8", "replace").replace("%%", "%") if message else "")


_LOGGER = fmi2CallbackLoggerTYPE(_route)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)
#: Every callback struct made (kept alive: see the module's notes), and those no instance holds.
_MADE: list[fmi2CallbackFunctions] = []
_SPARE: list[fmi2CallbackFunctions] = []
_POOL_LOCK = threading.Lock()


def _take_callbacks() -> fmi2CallbackFunctions:
    """A callback struct no live instance holds; its componentEnvironment is its handle (1, 2, ...)."""
    with _POOL_LOCK:
        if _SPARE:
            return _SPARE.pop()
        callbacks = fmi2CallbackFunctions()
        callbacks.logger, callbacks.allocateMemory, callbacks.freeMemory = _LOGGER, _ALLOCATE, _FREE
        callbacks.componentEnvironment = len(_MADE) + 1
        _MADE.append(callbacks)
        return callbacks


def _give_back(callbacks: fmi2CallbackFunctions) -> None:
    """After fmi2FreeInstance: the struct's handle routes nothing until another instance takes it."""
    _LIVE.pop(callbacks.componentEnvironment, None)
    with _POOL_LOCK:
        _SPARE.append(callbacks)


class Fmi2Instance(Instance):
    """An instance of an FMI 2.0 co-simulation FMU."""

    VERSION = FMI2

    def __init__(self, name, info, keep_messages: int = 20):
        super().__init__(name, info, keep_messages)
        self._callbacks: fmi2CallbackFunctions | None = None  # while instantiated

    def _value_type(self, variable: Variable) -> tuple[Type, str, type]:
        kind = value_type(variable.type)
        return kind, kind.kind, _CTYPE[kind.kind]

    def _instantiate(self) -> None:
        """fmi2Instantiate, logging on."""
        resources = Path(self._fmu.unzipDirectory, "resources").as_uri().encode()
        self._callbacks = _take_callbacks()
        _LIVE[self._callbacks.componentEnvironment] = self  # before the call: instantiation may log
        self._component = self._fmu.fmi2Instantiate(
            self.name.encode(), 1, self.info.guid.encode(), resources, ctypes.byref(self._callbacks), 0, 1
        )
        if not self._component:
            self._component = None
            self._release()  # nothing to free: no instance holds the callbacks
            raise InstanceError(self, "fmi2Instantiate", None)

    def _release(self) -> None:
        if self._callbacks is not None:
            _give_back(self._callbacks)
            self._callbacks = None

    def _setup_experiment(self) -> None:
        start, stop = self._experiment
        self._call("fmi2SetupExperiment", 0, 0.0, start, stop is not None, 0.0 if stop is None else stop)

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep from t over h seconds; `time` becomes t + h when it succeeds.

        Parameters:
            t: the current communication point [s].
            h: the step [s].
        """
        self.time = t
        t0 = perf_counter_ns()
        status = self._do_step_fn(self._component, t, h, 1)
        self.time_ns += perf_counter_ns() - t0
        if status > 1:
            self.failed("fmi2DoStep", status)
        self.time = t + h

    def failed(self, function: str, status: int):
        """A hot-path call answered `status` (worse than fmi2Warning).

        Parameters:
            function: the function called.
            status: its status value.

        Raises:
            Terminated: a discarded step ended the simulation.
            InstanceError: otherwise.
        """
        ended = self._terminated_at() if function == "fmi2DoStep" and status == DISCARD else None
        if ended is not None:
            self.time = ended
            raise Terminated(self, ended, "fmi2Terminated")
        self._fail(function, status)

    def _terminated_at(self) -> float | None:
        """After a discarded step: fmi2LastSuccessfulTime [s] when fmi2GetBooleanStatus says the
        FMU wants to end the simulation (fmi2Terminated), else None. An FMU that answers neither
        inquiry has not terminated; what it logs for them is not kept. PythonFMU's FMUs are not
        asked: pythonfmu 0.7.0 answers fmi2Terminated = true after every discarded step (its
        slaves can only return False from do_step), also those of a refused value, so for them a
        discard stays a failure."""
        if "PythonFMU" in (self.info.generation_tool or ""):
            return None
        kept = list(self.messages)
        try:
            flag, last = fmi2Boolean(), fmi2Real()
            dll = self._dll
            if dll.fmi2GetBooleanStatus(self._component, TERMINATED, ctypes.byref(flag)) != 0 or not flag:
                return None
            if dll.fmi2GetRealStatus(self._component, LAST_SUCCESSFUL_TIME, ctypes.byref(last)) != 0:
                return self.time  # it wants to end, and says no more: at the step's start
            return last.value
        finally:
            self.messages.clear()
            self.messages.extend(kept)
