"""One FMI 3.0 co-simulation instance through fmpy's fmi3 bindings, with the interface of `Slave`.

`open_slave(name, info)` gives the slave of either version. What differs from FMI 2.0
(quadcosim/orchestrator/fmi/slave.py, whose notes on errors and fatal FMUs hold here too):

- Values: a batch per FMI 3.0 type (Float32, Float64, Int8 .. UInt64, Boolean, String, Binary;
  Enumerations with the Int64s), its C type's array holding every element, an array variable's
  elements in row-major order under the names `x[1]`, `x[2]`, ... (fmu3.py). A batch's `type` is
  its kind (Real, Integer, Boolean, String, Binary), which the coupling and the recorder know.
  Strings are copied out of the FMU's memory at once; Binary values are kept as hexadecimal text
  (what a CSV holds), copied out at once and turned back into bytes when set.
- Life: fmi3InstantiateCoSimulation with logging on, without event mode and without early return
  (this master steps every instance to the same communication point); the start and stop time go
  to fmi3EnterInitializationMode (FMI 3.0 has no fmi3SetupExperiment).
- Steps: fmi3DoStep tells in its arguments what FMI 2.0 asked by status functions. An FMU that
  sets terminateSimulation ends the run at its lastSuccessfulTime (its status fmi3OK, fmi3Warning
  or fmi3Discard); so does one that returns early although it was not allowed to, since it stopped
  at lastSuccessfulTime. A discarded step without terminateSimulation is a failure.
- Messages: fmi3LogMessageCallback's instanceEnvironment is the instance's own handle, a number
  never used again, so no callback struct is kept or pooled; an FMI 3.0 message is plain text.
"""

from __future__ import annotations

import ctypes
import itertools
import weakref
from collections import deque
from pathlib import Path
from time import perf_counter_ns

from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Binary,
    fmi3Boolean,
    fmi3Float64,
    fmi3FMUState,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3String,
    fmi3ValueReference,
)

from ..errors import RunError
from .fmu import FmuInfo, Variable, extract_fmu
from .fmu3 import FMI2_AS_FMI3, TYPES, element_names
from .slave import _ABANDONED, _FATAL, Slave, SlaveError, Terminated

STATUS = ("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal")
DISCARD = 2

_LIVE: weakref.WeakValueDictionary[int, Slave3] = weakref.WeakValueDictionary()
_HANDLES = itertools.count(1)


def _route(environment, status, category, message) -> None:
    """The one logger of every FMI 3.0 instance: the message goes to the live instance of its handle."""
    slave = _LIVE.get(environment) if environment else None
    if slave is not None:
        text = message.decode("utf-8", "replace") if message else ""
        slave.messages.append((status, " ".join(text.split())))


_LOGGER = fmi3LogMessageCallback(_route)
_NO_INTERMEDIATE_UPDATE = fmi3IntermediateUpdateCallback()


def open_slave(name: str, info: FmuInfo):
    """A Slave of the FMU's version: FMI 2.0 (quadcosim/orchestrator/fmi/slave.py) or FMI 3.0 (Slave3)."""
    return Slave3(name, info) if info.fmi_version.startswith("3.") else Slave(name, info)


class Error3(SlaveError):
    """SlaveError of an FMI 3.0 call, with FMI 3.0's status names."""

    def __init__(self, slave: Slave3, function: str, status: int | None):
        what = "failed" if status is None else f"returned {STATUS[status] if 0 <= status < 5 else status}"
        RunError.__init__(
            self, f"{slave.name}: {function} at t = {slave.time:.9g} s {what}: {slave.last_message()}"
        )
        self.instance, self.function, self.status, self.time = slave.name, function, status, slave.time


class Ended3(Terminated):
    """An FMI 3.0 FMU ended the simulation at `time` [s]: terminateSimulation, or an early return."""

    def __init__(self, slave: Slave3, time: float, why: str):
        super().__init__(slave, time)
        self.args = (f"{slave.name} ended the simulation at t = {time:.9g} s ({why})",)


class Batch3:
    """The value references and values of one FMI 3.0 type, as ctypes arrays for one batched call."""

    def __init__(self, variables: list[Variable]):
        self.value_type = TYPES[variables[0].type]
        self.type = self.value_type.kind
        self.names = tuple(name for v in variables for name in element_names(v.name, v.shape))
        self.n = len(self.names)  # values (elements), nValues
        self.nvr = len(variables)
        self.vr = (fmi3ValueReference * self.nvr)(*(v.value_reference for v in variables))
        if self.type in ("String", "Binary"):
            self.values = (fmi3String * self.n)(*((b"",) * self.n))  # Binary: hexadecimal text
        else:
            self.values = (self.value_type.ctype * self.n)()


class Slave3:
    """An instance of an FMI 3.0 FMU: lifecycle, batched exchange, state, and values by name."""

    def __init__(self, name: str, info: FmuInfo, keep_messages: int = 20):
        self.name = name
        self.info = info
        self.time = 0.0  # current communication point [s]
        self.time_ns = 0  # time spent inside this FMU's calls [ns]
        self.messages: deque[tuple[int, str]] = deque(maxlen=keep_messages)
        self.dead = False  # after fmi3Error or fmi3Fatal: no call but fmi3FreeInstance (Error only)
        self.inputs: tuple[Batch3, ...] = ()
        self.outputs: tuple[Batch3, ...] = ()
        self._component = None
        self._handle = 0
        self._initialized = False
        self._experiment = (0.0, None)  # (start, stop) [s] for fmi3EnterInitializationMode
        self._fmu = FMU3Slave(
            guid=info.guid, unzipDirectory=str(extract_fmu(info)), modelIdentifier=info.model_identifier,
            instanceName=name,
        )  # fmt: skip
        self._dll = self._fmu.dll
        self._set_calls: tuple = ()
        self._get_calls: tuple = ()
        self._flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())  # of fmi3DoStep

    last_message = Slave.last_message
    _call = Slave._call  # an FMI call by name on self._fmu.dll: raises through `_fail` on Discard or worse

    # -- lifecycle ------------------------------------------------------------------------

    def _fail(self, function: str, status: int):
        if status >= 3:
            self.dead = True
        if status == 4:
            _FATAL.add(self._fmu.unzipDirectory)
        raise Error3(self, function, status)

    def instantiate(self, start_time: float, stop_time: float | None) -> None:
        """fmi3InstantiateCoSimulation (logging on, no event mode, no early return)."""
        self.time, self._experiment = start_time, (start_time, stop_time)
        self._handle = next(_HANDLES)
        _LIVE[self._handle] = self  # before the call: instantiation may log
        resources = str(Path(self._fmu.unzipDirectory, "resources")) + "/"
        self._component = self._dll.fmi3InstantiateCoSimulation(
            self.name.encode(), self.info.guid.encode(), resources.encode(), False, True, False, False,
            None, 0, self._handle, _LOGGER, _NO_INTERMEDIATE_UPDATE,
        )  # fmt: skip
        if not self._component:
            self._component = None
            raise Error3(self, "fmi3InstantiateCoSimulation", None)

    def reset(self, start_time: float, stop_time: float | None) -> bool:
        """fmi3Reset: ready for another run, the instance kept; False (and nothing done) when the
        instance died, its FMU answered fmi3Fatal, or it refuses the reset."""
        if self._component is None or self.dead or self._fmu.unzipDirectory in _FATAL:
            return False
        if self._dll.fmi3Reset(self._component) > 1:
            return False
        self.messages.clear()
        self._initialized = False
        self.time, self._experiment = start_time, (start_time, stop_time)
        return True

    def terminate(self) -> None:
        """fmi3Terminate when initialised and healthy; the instance stays, for `reset` or `free`."""
        if self._component is not None and self._initialized and not self.dead:
            self._initialized = False
            if self._dll.fmi3Terminate(self._component) >= 3:
                self.dead = True

    def enter_initialization_mode(self) -> None:
        start, stop = self._experiment
        self._call("fmi3EnterInitializationMode", False, 0.0, start, stop is not None, stop or 0.0)

    def exit_initialization_mode(self) -> None:
        self._call("fmi3ExitInitializationMode")
        self._initialized = True

    def free(self) -> None:
        """fmi3Terminate (when healthy), fmi3FreeInstance, unload the library; safe to call twice.
        An instance of an FMU that answered fmi3Fatal is abandoned instead."""
        if self._fmu is None:
            return
        if self._fmu.unzipDirectory in _FATAL:
            _ABANDONED.append(self._fmu)
            self._component = self._fmu = None
            return
        try:
            if self._component is not None:
                self.terminate()
                self._dll.fmi3FreeInstance(self._component)
        finally:
            _LIVE.pop(self._handle, None)
            self._component = None
            self._fmu.freeLibrary()
            self._fmu = None

    # -- values by name (setup, events, tests) ---------------------------------------------
    def set_value(self, name: str, value) -> None:
        """Set one scalar variable by name; `value` of its Python type (bytes for a Binary)."""
        batch = Batch3([self.info.variables[name]])
        if batch.type == "Binary":
            batch.values[0] = value.hex().encode()
        else:
            batch.values[0] = value.encode("utf-8") if batch.type == "String" else value
        status = _setter(self._dll, batch)(self._component)
        if status > 1:
            self._fail(f"fmi3Set{batch.value_type.access}", status)

    def get_value(self, name: str):
        """One variable's current value by name (float, int, bool, str or bytes; a list for an array)."""
        batch = Batch3([self.info.variables[name]])
        status = _getter(self._dll, batch)(self._component)
        if status > 1:
            self._fail(f"fmi3Get{batch.value_type.access}", status)
        values = [_python(batch, value) for value in batch.values]
        return values if self.info.variables[name].shape else values[0]

    # -- the hot path -----------------------------------------------------------------------
    def configure(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        """Build the batches: `inputs` are set by `set_inputs`, `outputs` read by `get_outputs`."""
        self.inputs, self.outputs = _batches(inputs), _batches(outputs)
        self._set_calls = tuple((_setter(self._dll, b), f"fmi3Set{b.value_type.access}") for b in self.inputs)
        self._get_calls = tuple(
            (_getter(self._dll, b), f"fmi3Get{b.value_type.access}") for b in self.outputs
        )

    def input_batch(self, kind: str) -> Batch3 | None:
        return _of_kind(self.inputs, kind)

    def output_batch(self, kind: str) -> Batch3 | None:
        return _of_kind(self.outputs, kind)

    def _batched(self, calls: tuple) -> None:
        instance = self._component
        for call, name in calls:
            t0 = perf_counter_ns()
            status = call(instance)
            self.time_ns += perf_counter_ns() - t0
            if status > 1:
                self._fail(name, status)

    def set_inputs(self) -> None:
        """One batched fmi3Set<Type> per type over the configured inputs' current buffer values."""
        self._batched(self._set_calls)

    def get_outputs(self) -> None:
        """One batched fmi3Get<Type> per type into the output buffers (Strings and Binaries copied out)."""
        self._batched(self._get_calls)

    def do_step(self, t: float, h: float) -> None:
        """fmi3DoStep from t over h seconds; `time` becomes t + h when it succeeds."""
        self.time = t
        event, terminate, early, last = self._flags
        terminate.value = early.value = False
        last.value = t + h  # an FMU that leaves it unset reached the step's end
        t0 = perf_counter_ns()
        status = self._dll.fmi3DoStep(
            self._component, t, h, False, ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early),
            ctypes.byref(last),
        )  # fmt: skip
        self.time_ns += perf_counter_ns() - t0
        if status > DISCARD or (status == DISCARD and not terminate.value):
            self._fail("fmi3DoStep", status)
        if terminate.value or early.value:
            self.time = min(max(last.value, t), t + h)
            why = "terminateSimulation" if terminate.value else "earlyReturn, which it was not allowed"
            raise Ended3(self, self.time, f"{why}, lastSuccessfulTime = {last.value:.9g} s")
        self.time = t + h

    # -- FMU state (for rollback) -------------------------------------------------------------
    def get_state(self, state: fmi3FMUState | None = None) -> fmi3FMUState:
        """fmi3GetFMUState, reusing `state` when given."""
        state = fmi3FMUState() if state is None else state
        self._call("fmi3GetFMUState", ctypes.byref(state))
        return state

    def set_state(self, state: fmi3FMUState, time: float) -> None:
        """fmi3SetFMUState: back to the state saved at `time`."""
        self._call("fmi3SetFMUState", state)
        self.time = time

    def free_state(self, state: fmi3FMUState) -> None:
        """fmi3FreeFMUState; nothing when the instance or its FMU can take no more calls."""
        alive = self._component is not None and not self.dead and self._fmu.unzipDirectory not in _FATAL
        if alive and state:
            self._call("fmi3FreeFMUState", ctypes.byref(state))


def _batches(variables: list[Variable]) -> tuple[Batch3, ...]:
    groups: dict[str, list[Variable]] = {}
    for v in variables:
        groups.setdefault(TYPES[v.type].access, []).append(v)
    return tuple(Batch3(vs) for vs in groups.values())


def _of_kind(batches: tuple[Batch3, ...], kind: str) -> Batch3 | None:
    """The batch of the FMI 3.0 type an FMI 2.0 kind is (Real: Float64, Integer: Int32, ...)."""
    return next((b for b in batches if b.value_type.name == FMI2_AS_FMI3.get(kind, kind)), None)


def _python(batch: Batch3, value):
    if batch.type == "Binary":
        return bytes.fromhex((value or b"").decode())
    if batch.type == "String":
        return (value or b"").decode("utf-8")
    return bool(value) if batch.type == "Boolean" else value


def _arguments(dll, batch: Batch3, verb: str) -> tuple:
    """(fmi3<verb><Type>, the value references, their number, the values, their number)."""
    return getattr(dll, f"fmi3{verb}{batch.value_type.access}"), batch.vr, batch.nvr, batch.values, batch.n


def _getter(dll, batch: Batch3):
    """A function of the instance: fmi3Get<Type> of the batch into its values, its status."""
    fn, vr, nvr, values, n = _arguments(dll, batch, "Get")
    if batch.type == "Binary":
        sizes, data = (ctypes.c_size_t * n)(), (fmi3Binary * n)()

        def get(instance) -> int:
            status = fn(instance, vr, nvr, sizes, data, n)
            if status <= 1:  # the bytes stay valid only until the FMU's next call: copied as text now
                for k in range(n):
                    values[k] = ctypes.string_at(data[k], sizes[k]).hex().encode() if data[k] else b""
            return status

        return get
    if batch.type == "String":

        def get(instance) -> int:
            status = fn(instance, vr, nvr, values, n)
            for k in range(n):
                values[k] = values[k]  # reading copies the FMU's bytes; the array then holds the copy
            return status

        return get
    return lambda instance: fn(instance, vr, nvr, values, n)


def _setter(dll, batch: Batch3):
    """A function of the instance: fmi3Set<Type> of the batch's values, its status."""
    fn, vr, nvr, values, n = _arguments(dll, batch, "Set")
    if batch.type == "Binary":

        def set_(instance) -> int:
            data = [bytes.fromhex((text or b"").decode()) for text in values]
            sizes = (ctypes.c_size_t * n)(*map(len, data))
            buffers = [(ctypes.c_uint8 * len(d)).from_buffer_copy(d) for d in data]
            return fn(
                instance, vr, nvr, sizes, (fmi3Binary * n)(*(ctypes.cast(b, fmi3Binary) for b in buffers)), n
            )

        return set_
    return lambda instance: fn(instance, vr, nvr, values, n)
