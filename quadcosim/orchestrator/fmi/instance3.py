"""An FMI 3.0 co-simulation instance through fmpy's fmi3 bindings: what FMI 3.0 does its own way.

The interface and every call both versions make alike are `Instance`'s
(quadcosim/orchestrator/fmi/instance.py); here:

- Values: a batch per FMI 3.0 type (Float32, Float64, Int8 .. UInt64, Boolean, String, Binary;
  Enumerations with the Int64s), its C type's array holding every element, an array variable's
  elements in row-major order under the names `x[1]`, `x[2]`, ... (fmu3.py). A batch's `type` is
  its kind (Real, Integer, Boolean, String, Binary), which the coupling and the recorder know.
  Binary values are kept as hexadecimal text (what a CSV holds), copied out at once and turned
  back into bytes when set.
- Life: fmi3InstantiateCoSimulation with logging on, without event mode and without early return
  (this master steps every instance to the same communication point); the start and stop time go
  to fmi3EnterInitializationMode (FMI 3.0 has no fmi3SetupExperiment).
- Steps: fmi3DoStep tells in its arguments what FMI 2.0 asked by status functions. An FMU that
  sets terminateSimulation ends the run at its lastSuccessfulTime (its status fmi3OK, fmi3Warning
  or fmi3Discard); so does one that returns early although it was not allowed to, since it stopped
  at lastSuccessfulTime. A discarded step without terminateSimulation is a failure.
- Derivatives: fmi3GetOutputDerivatives where the FMU declares maxOutputDerivativeOrder >= 1.
  FMI 3.0 co-simulation has no input derivatives (what fmi2SetRealInputDerivatives did is left to
  intermediate update, which this master does not offer): an FMI 3.0 input is always held.
- Messages: fmi3LogMessageCallback's instanceEnvironment is the instance's own handle, a number
  never used again, so no callback struct is kept or pooled; an FMI 3.0 message is plain text.
"""

from __future__ import annotations

import ctypes
import itertools
import weakref
from pathlib import Path
from time import perf_counter_ns

from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Binary,
    fmi3Boolean,
    fmi3Float64,
    fmi3FMUState,
    fmi3Int32,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3String,
)

from .fmu import Variable
from .fmu3 import TYPES, Type
from .instance import DISCARD, Batch, Instance, InstanceError, Terminated, Version

FMI3 = Version(
    fmi=3,
    statuses=("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal"),
    fmu=FMU3Slave,
    state=fmi3FMUState,
    state_name="FMUState",
    real=fmi3Float64,
    order=fmi3Int32,
    output_derivatives="fmi3GetOutputDerivatives",
    input_derivatives=None,
    sizes=True,
)

_LIVE: weakref.WeakValueDictionary[int, Fmi3Instance] = weakref.WeakValueDictionary()
_HANDLES = itertools.count(1)


def _route(environment, status, category, message) -> None:
    """The one logger of every FMI 3.0 instance: the message goes to the live instance of its handle."""
    slave = _LIVE.get(environment) if environment else None
    if slave is not None:
        slave.log(status, message.decode("utf-8", "replace") if message else "")


_LOGGER = fmi3LogMessageCallback(_route)
_NO_INTERMEDIATE_UPDATE = fmi3IntermediateUpdateCallback()


class Fmi3Instance(Instance):
    """An instance of an FMI 3.0 co-simulation FMU."""

    VERSION = FMI3

    def __init__(self, name, info, keep_messages: int = 20):
        super().__init__(name, info, keep_messages)
        self._handle = 0
        self._flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())  # of fmi3DoStep

    def _value_type(self, variable: Variable) -> tuple[Type, str, type]:
        kind = TYPES[variable.type]
        return kind, kind.access, fmi3String if kind.kind == "Binary" else kind.ctype

    def _instantiate(self) -> None:
        """fmi3InstantiateCoSimulation (logging on, no event mode, no early return)."""
        self._handle = next(_HANDLES)
        _LIVE[self._handle] = self  # before the call: instantiation may log
        resources = str(Path(self._fmu.unzipDirectory, "resources")) + "/"
        self._component = self._dll.fmi3InstantiateCoSimulation(
            self.name.encode(), self.info.guid.encode(), resources.encode(), False, True, False, False,
            None, 0, self._handle, _LOGGER, _NO_INTERMEDIATE_UPDATE,
        )  # fmt: skip
        if not self._component:
            self._component = None
            raise InstanceError(self, "fmi3InstantiateCoSimulation", None)

    def _release(self) -> None:
        _LIVE.pop(self._handle, None)

    def _initialization_arguments(self) -> tuple:
        start, stop = self._experiment
        return False, 0.0, start, stop is not None, stop or 0.0

    def do_step(self, t: float, h: float) -> None:
        """fmi3DoStep from t over h seconds; `time` becomes t + h when it succeeds.

        Parameters:
            t: the current communication point [s].
            h: the step [s].
        """
        self.time = t
        event, terminate, early, last = self._flags
        terminate.value = early.value = False
        last.value = t + h  # an FMU that leaves it unset reached the step's end
        t0 = perf_counter_ns()
        status = self._do_step_fn(
            self._component, t, h, False, ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early),
            ctypes.byref(last),
        )  # fmt: skip
        self.time_ns += perf_counter_ns() - t0
        if status > DISCARD or (status == DISCARD and not terminate.value):
            self._fail("fmi3DoStep", status)
        if terminate.value or early.value:
            self.time = min(max(last.value, t), t + h)
            why = "terminateSimulation" if terminate.value else "earlyReturn, which it was not allowed"
            raise Terminated(self, self.time, f"{why}, lastSuccessfulTime = {last.value:.9g} s")
        self.time = t + h

    def _exchange(self, batch: Batch, verb: str) -> tuple:
        """A Binary batch's call through Python (hexadecimal text in the buffer); the others as Instance's."""
        if batch.type != "Binary":
            return super()._exchange(batch, verb)
        fn, name = getattr(self._dll, f"fmi3{verb}Binary"), f"fmi3{verb}Binary"
        vr, nvr, values, n = batch.vr, batch.nvr, batch.values, batch.n
        if verb == "Get":
            sizes, data = (ctypes.c_size_t * n)(), (fmi3Binary * n)()

            def get(instance) -> int:
                status = fn(instance, vr, nvr, sizes, data, n)
                if status <= 1:  # the bytes stay valid only until the FMU's next call: copied as text now
                    for k in range(n):
                        values[k] = ctypes.string_at(data[k], sizes[k]).hex().encode() if data[k] else b""
                return status

            return get, (), name

        def set_(instance) -> int:
            data = [bytes.fromhex((text or b"").decode()) for text in values]
            sizes = (ctypes.c_size_t * n)(*map(len, data))
            buffers = [(ctypes.c_uint8 * len(d)).from_buffer_copy(d) for d in data]
            return fn(
                instance, vr, nvr, sizes, (fmi3Binary * n)(*(ctypes.cast(b, fmi3Binary) for b in buffers)), n
            )

        return set_, (), name
