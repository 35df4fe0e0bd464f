"""One FMU instance, driven through fmpy's FMI 2.0 bindings with the standard's own call names.

The hot path (`set_inputs`, `get_outputs`, `do_step`) calls the FMU's C functions directly with
ctypes arrays built once by `configure`: one fmi2SetReal/fmi2SetInteger/fmi2SetBoolean per type
and step over the connected inputs, one fmi2Get* per type over every output, no per-step
allocation. With the derivative coupling (`configure_derivatives`), `set_rates` is one
fmi2SetRealInputDerivatives over the inputs passed as ramps and `get_derivatives` one
fmi2GetRealOutputDerivatives over the outputs that feed them, both of order 1. Time spent inside
the FMU's calls is summed in `time_ns`.

The FMU is instantiated with logging on, so that an error quotes the FMU's own words. Each
message is routed by the instance's handle, the componentEnvironment of the callbacks it was given,
to that instance's last messages; never by instance name, which two runs in one process (threads
of a Dask worker) may share. The callback structs are never freed (an FMU keeps a pointer to its
own and may use it up to fmi2FreeInstance, an abandoned one for ever): a freed instance's struct
goes back to a pool for the next instance, so their number is that of the instances alive at
once. Messages arrive unformatted (no printf arguments); '%%' is unescaped.

Any status worse than fmi2Warning raises SlaveError. After fmi2Error the instance is only freed
(fmi2FreeInstance), never called again. After fmi2Fatal, FMI 2.0 forbids any further call to any
instance of that FMU: they are abandoned, not freed (pythonfmu has already released a fatal
instance, and freeing it again corrupts the host's memory).
"""

from __future__ import annotations

import ctypes
import threading
import weakref
from collections import deque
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
    fmi2ValueReference,
)

from ..errors import RunError
from .fmu import FmuInfo, Variable, extract_fmu

STATUS = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
DISCARD = 2
#: fmi2StatusKind values of the status inquiries.
LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3
_CTYPE = {
    "Real": fmi2Real,
    "Integer": fmi2Integer,
    "Enumeration": fmi2Integer,
    "Boolean": fmi2Boolean,
    "String": fmi2String,
}
_SETTER = {
    "Real": "fmi2SetReal",
    "Integer": "fmi2SetInteger",
    "Enumeration": "fmi2SetInteger",
    "Boolean": "fmi2SetBoolean",
    "String": "fmi2SetString",
}
_GETTER = {
    "Real": "fmi2GetReal",
    "Integer": "fmi2GetInteger",
    "Enumeration": "fmi2GetInteger",
    "Boolean": "fmi2GetBoolean",
    "String": "fmi2GetString",
}

#: Extraction folders of FMUs that answered fmi2Fatal, and the abandoned instances of them.
_FATAL: set[str] = set()
_ABANDONED: list = []


def any_fatal() -> bool:
    """True once an FMU in this process answered fmi2Fatal.

    Such a process should end with os._exit: pythonfmu 0.7.0's library, at the process's exit,
    uses freed memory, and glibc then aborts the process now and then ("corrupted double-linked
    list", seen about once in 50 runs), after all results were written, turning exit status 1
    into SIGABRT. Our FMUs' shim prevents it (docs/fmus.md, "At the host's exit"); pythonfmu FMUs
    without it still do it.
    """
    return bool(_FATAL)


#: Instantiated slaves by the handle (componentEnvironment) of their callbacks.
_LIVE: weakref.WeakValueDictionary[int, Slave] = weakref.WeakValueDictionary()


def _route(env, instance, status, category, message) -> None:
    """The one logger of every instance: keep the message with the live instance of that handle."""
    slave = _LIVE.get(env) if env else None
    if slave is not None:
        text = message.decode("utf-8", "replace").replace("%%", "%") if message else ""
        slave.messages.append((status, " ".join(text.split())))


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


class Terminated(Exception):
    """An FMU ended the simulation on its own (fmi2Discard with fmi2Terminated), at `time` [s]."""

    def __init__(self, slave: Slave, time: float):
        super().__init__(f"{slave.name} ended the simulation at t = {time:.9g} s (fmi2Terminated)")
        self.slave = slave
        self.time = time


class SlaveError(RunError):
    """An FMU call answered fmi2Discard, fmi2Error or fmi2Fatal (or instantiation failed)."""

    def __init__(self, slave: Slave, function: str, status: int | None):
        what = "failed" if status is None else f"returned {STATUS[status] if 0 <= status < 6 else status}"
        super().__init__(f"{slave.name}: {function} at t = {slave.time:.9g} s {what}: {slave.last_message()}")
        self.instance = slave.name
        self.function = function
        self.status = status
        self.time = slave.time


class Batch:
    """Value references and values of one type, as ctypes arrays for one batched call."""

    def __init__(self, variables: list[Variable]):
        self.names = tuple(v.name for v in variables)
        self.type = "Integer" if variables[0].type == "Enumeration" else variables[0].type
        n = len(variables)
        self.n = n
        self.vr = (fmi2ValueReference * n)(*(v.value_reference for v in variables))
        self.values = (_CTYPE[self.type] * n)(*((b"",) * n if self.type == "String" else ()))


class Slave:
    """An instance of an FMU: lifecycle, batched exchange, state, and values by name."""

    def __init__(self, name: str, info: FmuInfo, keep_messages: int = 20):
        self.name = name
        self.info = info
        self.time = 0.0  # current communication point [s]
        self.time_ns = 0  # time spent inside this FMU's calls [ns]
        self.messages: deque[tuple[int, str]] = deque(maxlen=keep_messages)
        self.dead = False  # after fmi2Error or fmi2Fatal: no call but fmi2FreeInstance (Error only)
        self.inputs: tuple[Batch, ...] = ()
        self.outputs: tuple[Batch, ...] = ()
        self._component = None
        self._callbacks: fmi2CallbackFunctions | None = None  # while instantiated
        self._initialized = False
        self._fmu = FMU2Slave(
            guid=info.guid,
            unzipDirectory=str(extract_fmu(info)),
            modelIdentifier=info.model_identifier,
            instanceName=name,
        )
        dll = self._fmu.dll
        self._do_step_fn = dll.fmi2DoStep
        self._set_calls: tuple = ()
        self._get_calls: tuple = ()
        self._texts = None  # the String outputs' buffer, if any
        self.rates: Batch | None = None  # the inputs passed as ramps: their rates [unit/s]
        self.derivatives: Batch | None = None  # the outputs that feed ramps: their derivatives [unit/s]
        self._rate_calls: tuple = ()
        self._derivative_calls: tuple = ()

    # -- messages -------------------------------------------------------------------------
    def last_message(self) -> str:
        """The FMU's last logged messages of status Discard or worse (else its last message), each
        reason once: a message that a later one repeats (but for a closing remark in parentheses)
        is left out."""
        bad = [text for status, text in self.messages if status >= 2][-3:]
        chosen = [
            text
            for k, text in enumerate(bad)
            if not any(text.split(" (")[0] and text.split(" (")[0] in later for later in bad[k + 1 :])
        ] or [text for _, text in self.messages][-1:]
        return " | ".join(chosen) if chosen else "(the FMU logged no message)"

    # -- lifecycle ------------------------------------------------------------------------
    def _call(self, function: str, *args) -> None:
        """A non-hot-path FMI call by name; raises SlaveError on Discard, Error or Fatal."""
        if self.dead:
            raise RuntimeError(f"{self.name}: {function} called after a fatal error")
        fn = getattr(self._fmu.dll, function)
        t0 = perf_counter_ns()
        status = fn(self._component, *args)
        self.time_ns += perf_counter_ns() - t0
        if status > 1:
            self._fail(function, status)

    def _fail(self, function: str, status: int):
        if status >= 3:
            self.dead = True
        if status == 4:
            _FATAL.add(self._fmu.unzipDirectory)
        raise SlaveError(self, function, status)

    def instantiate(self, start_time: float, stop_time: float | None) -> None:
        """fmi2Instantiate (logging on) and fmi2SetupExperiment."""
        fmu = self._fmu
        self.time = start_time
        resources = Path(fmu.unzipDirectory, "resources").as_uri().encode()
        self._callbacks = _take_callbacks()
        _LIVE[self._callbacks.componentEnvironment] = self  # before the call: instantiation may log
        self._component = fmu.fmi2Instantiate(
            self.name.encode(), 1, self.info.guid.encode(), resources, ctypes.byref(self._callbacks), 0, 1
        )
        if not self._component:
            self._component = None
            _give_back(self._callbacks)  # nothing to free: no instance holds it
            self._callbacks = None
            raise SlaveError(self, "fmi2Instantiate", None)
        self._setup_experiment(start_time, stop_time)

    def _setup_experiment(self, start_time: float, stop_time: float | None) -> None:
        self._call(
            "fmi2SetupExperiment",
            0,
            0.0,
            start_time,
            stop_time is not None,
            0.0 if stop_time is None else stop_time,
        )

    def reset(self, start_time: float, stop_time: float | None) -> bool:
        """fmi2Reset and fmi2SetupExperiment: ready for another run, the instance kept; False (and
        nothing done) when the instance died, its FMU answered fmi2Fatal, or it refuses the reset."""
        if self._component is None or self.dead or self._fmu.unzipDirectory in _FATAL:
            return False
        if self._fmu.dll.fmi2Reset(self._component) > 1:
            return False
        self.messages.clear()
        self._initialized = False
        self.time = start_time
        self._setup_experiment(start_time, stop_time)
        return True

    def terminate(self) -> None:
        """fmi2Terminate when initialised and healthy; the instance stays, for `reset` or `free`."""
        if self._component is not None and self._initialized and not self.dead:
            self._initialized = False
            if self._fmu.dll.fmi2Terminate(self._component) >= 3:
                self.dead = True

    def enter_initialization_mode(self) -> None:
        self._call("fmi2EnterInitializationMode")

    def exit_initialization_mode(self) -> None:
        self._call("fmi2ExitInitializationMode")
        self._initialized = True

    def free(self) -> None:
        """fmi2Terminate (when healthy), fmi2FreeInstance, unload the library; safe to call twice.

        An instance of an FMU that answered fmi2Fatal is abandoned instead (see the module's notes).
        """
        if self._fmu is None:
            return
        if self._fmu.unzipDirectory in _FATAL:
            _ABANDONED.append(self._fmu)  # its callbacks stay out of the pool: it may still log
            self._component = self._fmu = None
            return
        try:
            if self._component is not None:
                if self._initialized and not self.dead:
                    if self._fmu.dll.fmi2Terminate(self._component) >= 3:
                        self.dead = True
                self._fmu.dll.fmi2FreeInstance(self._component)
        finally:
            if self._callbacks is not None:
                _give_back(self._callbacks)
                self._callbacks = None
            self._component = None
            self._fmu.freeLibrary()
            self._fmu = None

    # -- values by name (setup, events, tests) ---------------------------------------------
    def set_value(self, name: str, value) -> None:
        """Set one variable by name; `value` must already have the variable's Python type."""
        v = self.info.variables[name]
        vr = (fmi2ValueReference * 1)(v.value_reference)
        if v.type == "String":
            values = (fmi2String * 1)(str(value).encode("utf-8"))
        else:
            values = (_CTYPE[v.type] * 1)(value)
        self._call(_SETTER[v.type], vr, 1, values)

    def get_value(self, name: str):
        """One variable's current value by name (float, int, bool or str)."""
        v = self.info.variables[name]
        vr = (fmi2ValueReference * 1)(v.value_reference)
        if v.type == "String":
            values = (fmi2String * 1)()
            self._call(_GETTER[v.type], vr, 1, values)
            return (values[0] or b"").decode("utf-8")
        values = (_CTYPE[v.type] * 1)()
        self._call(_GETTER[v.type], vr, 1, values)
        return bool(values[0]) if v.type == "Boolean" else values[0]

    # -- the hot path -----------------------------------------------------------------------
    def configure(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        """Build the batches: `inputs` are set by `set_inputs`, `outputs` read by `get_outputs`."""
        self.inputs = _batches(inputs)
        self.outputs = _batches(outputs)
        dll = self._fmu.dll
        self._set_calls = tuple(
            (getattr(dll, _SETTER[b.type]), (b.vr, b.n, b.values), _SETTER[b.type]) for b in self.inputs
        )
        self._get_calls = tuple(
            (getattr(dll, _GETTER[b.type]), (b.vr, b.n, b.values), _GETTER[b.type]) for b in self.outputs
        )
        texts = self.output_batch("String")
        self._texts = None if texts is None else texts.values

    def configure_derivatives(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        """The batches of `set_rates` (the Real `inputs`) and `get_derivatives` (the Real `outputs`)."""
        self.rates = Batch(inputs) if inputs else None
        self.derivatives = Batch(outputs) if outputs else None
        self._rate_calls = self._order_one(self.rates, "fmi2SetRealInputDerivatives")
        self._derivative_calls = self._order_one(self.derivatives, "fmi2GetRealOutputDerivatives")

    def _order_one(self, batch: Batch | None, name: str) -> tuple:
        if batch is None:
            return ()
        orders = (fmi2Integer * batch.n)(*(1,) * batch.n)
        return ((getattr(self._fmu.dll, name), (batch.vr, batch.n, orders, batch.values), name),)

    def input_batch(self, type_: str) -> Batch | None:
        return next((b for b in self.inputs if b.type == type_), None)

    def output_batch(self, type_: str) -> Batch | None:
        return next((b for b in self.outputs if b.type == type_), None)

    def _batched(self, calls: tuple) -> None:
        """Each (FMI function, its arguments after the component, its name) of `calls`."""
        c = self._component
        for fn, args, name in calls:
            t0 = perf_counter_ns()
            status = fn(c, *args)
            self.time_ns += perf_counter_ns() - t0
            if status > 1:
                self._fail(name, status)

    def set_inputs(self) -> None:
        """One batched fmi2Set* per type over the configured inputs' current buffer values."""
        self._batched(self._set_calls)

    def get_outputs(self) -> None:
        """One batched fmi2Get* per type into the output buffers. Strings are copied out of the
        FMU's memory at once (FMI 2.0 keeps them valid only until its next call)."""
        self._batched(self._get_calls)
        texts = self._texts
        if texts is not None:
            for i in range(len(texts)):
                texts[i] = texts[i]  # reading copies the FMU's bytes; the array then holds the copy

    def set_rates(self) -> None:
        """fmi2SetRealInputDerivatives (order 1) of the rates buffer: each input then moves along its
        ramp over the next step."""
        self._batched(self._rate_calls)

    def get_derivatives(self) -> None:
        """fmi2GetRealOutputDerivatives (order 1) into the derivatives buffer."""
        self._batched(self._derivative_calls)

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep from t over h seconds; `time` becomes t + h when it succeeds."""
        self.time = t
        t0 = perf_counter_ns()
        status = self._do_step_fn(self._component, t, h, 1)
        self.time_ns += perf_counter_ns() - t0
        if status > 1:
            self.failed("fmi2DoStep", status)
        self.time = t + h

    def failed(self, function: str, status: int):
        """A hot-path call answered `status` (worse than fmi2Warning): raises Terminated when a
        discarded step ended the simulation, else SlaveError."""
        ended = self._terminated_at() if function == "fmi2DoStep" and status == DISCARD else None
        if ended is not None:
            self.time = ended
            raise Terminated(self, ended)
        self._fail(function, status)

    # -- for the compiled loop (kernel.py) ---------------------------------------------------
    @property
    def component(self) -> int | None:
        """The fmi2Component of the instance (an address)."""
        return self._component

    def function(self, name: str):
        """The FMU's C function `name` (a ctypes function)."""
        return getattr(self._fmu.dll, name)

    def batched_calls(self, kind: str) -> list[tuple[Batch, str]]:
        """The batches of `set_inputs` (kind "set") or `get_outputs` ("get"), with the FMI function
        each is passed to, in the order they are called."""
        return [
            (b, (_SETTER if kind == "set" else _GETTER)[b.type])
            for b in (self.inputs if kind == "set" else self.outputs)
        ]

    def ordered_calls(self, kind: str) -> tuple:
        """The call of `set_rates` (kind "rates") or `get_derivatives` ("derivatives"): (batch, the
        orders array, the FMI function's name), or none."""
        calls, batch = (
            (self._rate_calls, self.rates) if kind == "rates" else (self._derivative_calls, self.derivatives)
        )
        return tuple((batch, orders, name) for _, (_, _, orders, _), name in calls)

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
            dll = self._fmu.dll
            if dll.fmi2GetBooleanStatus(self._component, TERMINATED, ctypes.byref(flag)) != 0 or not flag:
                return None
            if dll.fmi2GetRealStatus(self._component, LAST_SUCCESSFUL_TIME, ctypes.byref(last)) != 0:
                return self.time  # it wants to end, and says no more: at the step's start
            return last.value
        finally:
            self.messages.clear()
            self.messages.extend(kept)

    # -- FMU state (for rollback) -------------------------------------------------------------
    def get_state(self, state: fmi2FMUstate | None = None) -> fmi2FMUstate:
        """fmi2GetFMUstate, reusing `state` when given (as FMI 2.0 allows)."""
        state = fmi2FMUstate() if state is None else state
        self._call("fmi2GetFMUstate", ctypes.byref(state))
        return state

    def set_state(self, state: fmi2FMUstate, time: float) -> None:
        """fmi2SetFMUstate: back to the state saved at `time`."""
        self._call("fmi2SetFMUstate", state)
        self.time = time

    def free_state(self, state: fmi2FMUstate) -> None:
        """fmi2FreeFMUstate; nothing when the instance or its FMU can take no more calls."""
        alive = self._component is not None and not self.dead and self._fmu.unzipDirectory not in _FATAL
        if alive and state:
            self._call("fmi2FreeFMUstate", ctypes.byref(state))


def _batches(variables: list[Variable]) -> tuple[Batch, ...]:
    groups: dict[str, list[Variable]] = {}
    for v in variables:
        kind = "Integer" if v.type == "Enumeration" else v.type
        if kind in _CTYPE:
            groups.setdefault(kind, []).append(v)
    return tuple(Batch(vs) for vs in groups.values())
