"""One FMU instance of either FMI version: the interface the master drives, and what both versions share.

`open_instance(name, info)` gives the instance of the FMU's version, an `Fmi2Instance`
(quadcosim/orchestrator/fmi/instance2.py, through fmpy's fmi2 bindings) or an `Fmi3Instance`
(instance3.py, fmpy's fmi3). Both are an `Instance`, which makes every call the two versions make
alike through its version's table (`Version`: the functions' names, the status names, the FMU
state's handle, the argument layout of a batched call); a subclass holds only what its standard
does its own way: instantiation and the routing of messages, the experiment's times, a step and
how it ends the simulation, and (FMI 3.0) the Binary values. An `IsolatedInstance` (isolated.py)
is an `Instance` too, whose FMU runs in a process of its own.

The hot path (`set_inputs`, `get_outputs`, `do_step`) calls the FMU's C functions directly with
ctypes arrays built once by `configure`: one batched set per type and step over the connected
inputs, one batched get per type over every output, no per-step allocation. Strings read are
copied out of the FMU's memory at once (it keeps them valid only until its next call). With the
derivative coupling (`configure_derivatives`), `set_rates` sets the rates of the inputs passed as
ramps (fmi2SetRealInputDerivatives; FMI 3.0 co-simulation has no such call, its inputs are held)
and `get_derivatives` gets the derivatives of the outputs that feed them
(fmi2GetRealOutputDerivatives, fmi3GetOutputDerivatives), both of order 1. Time spent inside the
FMU's calls is summed in `time_ns`. `call_specs` describes each of these calls (`CallSpec`) for a
caller that makes them in C, the compiled kernel (quadcosim/orchestrator/engine/kernel.py).

The FMU is instantiated with logging on, so that an error quotes the FMU's own words: its messages
are kept, by the handle of the instance and never by its name, which two runs in one process
(threads of a Dask worker) may share. Any status worse than Warning raises InstanceError, with the
version's status names. After Error the instance is only freed, never called again. After Fatal,
both standards forbid any further call to any instance of that FMU: they are abandoned, not freed
(pythonfmu has already released a fatal instance, and freeing it again corrupts the host's memory).
"""

from __future__ import annotations

import ctypes
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from time import perf_counter_ns

from ..errors import RunError
from .fmu import FmuInfo, Variable, extract_fmu
from .fmu3 import FMI2_AS_FMI3, TYPES, Type, element_names

#: Extraction folders of FMUs that answered Fatal, and the abandoned instances of them.
_FATAL: set[str] = set()
_ABANDONED: list = []
DISCARD = 2  # fmi2Discard, fmi3Discard


def any_fatal() -> bool:
    """True once an FMU in this process answered fmi2Fatal or fmi3Fatal.

    Such a process should end with os._exit: pythonfmu 0.7.0's library, at the process's exit,
    uses freed memory, and glibc then aborts the process now and then ("corrupted double-linked
    list", seen about once in 50 runs), after all results were written, turning exit status 1
    into SIGABRT. Our FMUs' shim prevents it (docs/fmus.md, "At the host's exit"); pythonfmu FMUs
    without it still do it.
    """
    return bool(_FATAL)


def open_instance(name: str, info: FmuInfo) -> Instance:
    """An instance of the FMU, of its FMI version (not instantiated yet).

    Parameters:
        name: the instance's name.
        info: the FMU's description.

    Returns:
        The Instance (an Fmi2Instance or an Fmi3Instance).
    """
    # the versions build on this module, so they are imported when an instance is asked for
    from .instance2 import Fmi2Instance
    from .instance3 import Fmi3Instance

    return (Fmi3Instance if info.fmi_version.startswith("3.") else Fmi2Instance)(name, info)


@dataclass(frozen=True)
class Version:
    """What an FMI version names or types differently in the calls every instance makes."""

    fmi: int  # 2 or 3: the prefix of every function's name, and the layout of its calls (CallSpec)
    statuses: tuple[str, ...]  # the status names, by value
    fmu: type  # fmpy's class that loads the FMU's library (FMU2Slave, FMU3Slave)
    state: type  # the handle of an FMU state (fmi2FMUstate, fmi3FMUState)
    state_name: str  # of fmi<n>Get<state_name>, fmi<n>Set.., fmi<n>Free..: FMUstate, FMUState
    real: type  # the C type of a derivative (fmi2Real, fmi3Float64)
    order: type  # the C type of a derivative's order (fmi2Integer, fmi3Int32)
    output_derivatives: str  # the function that gets output derivatives
    input_derivatives: str | None  # the one that sets input derivatives; None: the version has none
    sizes: bool  # a batched call passes the number of values after the values (FMI 3.0's nValues)

    def name(self, function: str) -> str:
        """The version's name of a function both have: "DoStep" -> "fmi2DoStep".

        Parameters:
            function: the function's name without its prefix.

        Returns:
            The version's name of it.
        """
        return f"fmi{self.fmi}{function}"

    def status(self, status: int) -> str:
        """The name of a status value.

        Parameters:
            status: the status value.

        Returns:
            Its name, or the number itself when it is none of the standard's.
        """
        return self.statuses[status] if 0 <= status < len(self.statuses) else str(status)


@dataclass(frozen=True, eq=False)
class CallSpec:
    """One batched FMI call as C makes it: FMI 2.0 `function(component, vr, count, buffer)`, a
    derivative call `function(component, vr, count, orders, buffer)`; FMI 3.0 the same with `size`
    after the buffer; a step (`vr` None) the version's DoStep."""

    fmi: int  # 2 or 3: the argument layout above
    name: str  # the FMI function's name (what a failure names)
    function: int  # its C address
    component: int  # the instance (fmi2Component, fmi3Instance)
    vr: object = None  # the value references (a ctypes array)
    count: int = 0  # their number
    buffer: object = None  # the values (a ctypes array, its element type that of the call)
    size: int = 0  # the number of values, an array's elements each (FMI 3.0's nValues)
    orders: object = None  # a derivative call's orders, one per value reference (a ctypes array)


class Batch:
    """The value references and values of one value type, as ctypes arrays for one batched call."""

    def __init__(self, variables: list[Variable], value_type: Type, access: str, ctype):
        """`value_type`: the variables' FMI 3.0 type (an FMI 2.0 Real is a Float64, an Integer an
        Int32); `access`: the <Type> of the version's get and set (fmi2GetReal, fmi3GetFloat64);
        `ctype`: the C type of a value."""
        self.value_type = value_type
        self.type = value_type.kind  # Real, Integer, Boolean, String or Binary (what coupling, recorder know)
        self.access = access
        self.names = tuple(name for v in variables for name in element_names(v.name, v.shape))
        self.n = len(self.names)  # values: an array's elements in row-major order
        self.nvr = len(variables)
        self.vr = (ctypes.c_uint32 * self.nvr)(*(v.value_reference for v in variables))
        texts = self.type in ("String", "Binary")  # an FMI 3.0 Binary is held as hexadecimal text
        self.values = (ctype * self.n)(*((b"",) * self.n if texts else ()))


class Terminated(Exception):
    """An FMU ended the simulation on its own at `time` [s]; `why` says how."""

    def __init__(self, slave: Instance, time: float, why: str):
        super().__init__(f"{slave.name} ended the simulation at t = {time:.9g} s ({why})")
        self.slave = slave
        self.time = time
        self.why = why


class InstanceError(RunError):
    """An FMU call answered Discard, Error or Fatal (or instantiation failed: status None)."""

    def __init__(self, slave: Instance, function: str, status: int | None):
        what = "failed" if status is None else f"returned {slave.VERSION.status(status)}"
        super().__init__(f"{slave.name}: {function} at t = {slave.time:.9g} s {what}: {slave.last_message()}")
        self.instance = slave.name
        self.function = function
        self.status = status
        self.time = slave.time


class Instance:
    """An instance of an FMU: lifecycle, values by type and by name, messages, FMU state, derivatives."""

    VERSION: Version  # the subclass's

    def __init__(self, name: str, info: FmuInfo, keep_messages: int = 20):
        self._fields(name, info, keep_messages)
        self._fmu = self.VERSION.fmu(
            guid=info.guid, unzipDirectory=str(extract_fmu(info)), modelIdentifier=info.model_identifier,
            instanceName=name,
        )  # fmt: skip
        self._dll = self._fmu.dll
        self._do_step_fn = getattr(self._dll, self.VERSION.name("DoStep"))

    def _fields(self, name: str, info: FmuInfo, keep_messages: int) -> None:
        """What every instance holds before its FMU is loaded (an isolated one never loads it here)."""
        self.name = name
        self.info = info
        self.time = 0.0  # current communication point [s]
        self.time_ns = 0  # time spent inside this FMU's calls [ns]
        self.messages: deque[tuple[int, str]] = deque(maxlen=keep_messages)
        self.dead = False  # after Error or Fatal: no call but the freeing of the instance (Error only)
        self.inputs: tuple[Batch, ...] = ()
        self.outputs: tuple[Batch, ...] = ()
        self.rates: Batch | None = None  # the inputs passed as ramps: their rates [unit/s]
        self.derivatives: Batch | None = None  # the outputs that feed ramps: their derivatives [unit/s]
        self._component = None
        self._initialized = False
        self._experiment: tuple[float, float | None] = (0.0, None)  # (start, stop) [s]
        #: per kind of batched call: (batch, function name, orders or None) of each, in order
        self._calls: dict[str, tuple] = {"set": (), "get": (), "rates": (), "derivatives": ()}
        self._set_calls: tuple = ()  # (FMI function, its arguments after the component, its name)
        self._get_calls: tuple = ()
        self._rate_calls: tuple = ()
        self._derivative_calls: tuple = ()
        self._texts: tuple = ()  # the String outputs' buffers
        self._state_functions: dict[str, tuple] = {}  # "Get", "Set", "Free" -> (FMU state function, name)

    # -- what a version does its own way --------------------------------------------------------
    def _instantiate(self) -> None:
        """Instantiate with logging on (`_component`); InstanceError with status None when it fails."""
        raise NotImplementedError

    def _release(self) -> None:
        """After the instance was freed: its handle routes no more messages."""
        raise NotImplementedError

    def do_step(self, t: float, h: float) -> None:
        """One step from t over h seconds; `time` becomes t + h when it succeeds.

        Parameters:
            t: the current communication point [s].
            h: the step [s].

        Raises:
            Terminated: the FMU ended the simulation.
            InstanceError: the step failed.
        """
        raise NotImplementedError

    def _value_type(self, variable: Variable) -> tuple[Type, str, type]:
        """(FMI 3.0 type, <Type> of the get and set functions, C type of a value) of a variable."""
        raise NotImplementedError

    def _setup_experiment(self) -> None:
        """After instantiation and reset: the experiment's times to the FMU (FMI 2.0's
        fmi2SetupExperiment; FMI 3.0 gives them to fmi3EnterInitializationMode)."""

    def _initialization_arguments(self) -> tuple:
        """The arguments of EnterInitializationMode after the instance."""
        return ()

    def _exchange(self, batch: Batch, verb: str) -> tuple:
        """(function, its arguments after the instance, its name) of the batched Get or Set (`verb`)."""
        name = f"fmi{self.VERSION.fmi}{verb}{batch.access}"
        return getattr(self._dll, name), self._arguments(batch), name

    def _arguments(self, batch: Batch, *orders) -> tuple:
        """The arguments of a batched call after the instance, the orders of a derivative call too."""
        return (batch.vr, batch.nvr, *orders, batch.values, *((batch.n,) if self.VERSION.sizes else ()))

    # -- messages -------------------------------------------------------------------------
    def log(self, status: int, text: str) -> None:
        """Keep one message of the FMU (its white space folded).

        Parameters:
            status: the message's status value.
            text: the message.
        """
        self.messages.append((status, " ".join(text.split())))

    def last_message(self) -> str:
        """The FMU's last logged messages of status Discard or worse (else its last message), each
        reason once: a message that a later one repeats (but for a closing remark in parentheses)
        is left out."""
        bad = [text for status, text in self.messages if status >= DISCARD][-3:]
        chosen = [
            text
            for k, text in enumerate(bad)
            if not any(text.split(" (")[0] and text.split(" (")[0] in later for later in bad[k + 1 :])
        ] or [text for _, text in self.messages][-1:]
        return " | ".join(chosen) if chosen else "(the FMU logged no message)"

    # -- lifecycle ------------------------------------------------------------------------
    def _call(self, function: str, *args) -> None:
        """A call off the hot path, by name; raises InstanceError on Discard, Error or Fatal."""
        self._checked(getattr(self._dll, function), args, function)

    def _checked(self, fn, args: tuple, function: str) -> None:
        """`fn(instance, *args)`, the FMI function `function`, unless the instance is dead."""
        if self.dead:
            raise RuntimeError(f"{self.name}: {function} called after a fatal error")
        self._batched(((fn, args, function),))

    def _fail(self, function: str, status: int):
        if status >= 3:
            self.dead = True
        if status == 4:
            _FATAL.add(self._fmu.unzipDirectory)
        raise InstanceError(self, function, status)

    def failed(self, function: str, status: int):
        """A hot-path call answered `status` (worse than Warning).

        Parameters:
            function: the function called.
            status: its status value.

        Raises:
            InstanceError: the call failed.
            Terminated: where the version says the FMU ended the simulation.
        """
        self._fail(function, status)

    def instantiate(self, start_time: float, stop_time: float | None) -> None:
        """Instantiate (logging on) for an experiment from start_time to stop_time.

        Parameters:
            start_time: the experiment's start [s].
            stop_time: its stop [s] (None: open).
        """
        self.time, self._experiment = start_time, (start_time, stop_time)
        self._instantiate()
        self._setup_experiment()

    def reset(self, start_time: float, stop_time: float | None) -> bool:
        """Reset: ready for another run, the instance kept.

        Parameters:
            start_time: the next experiment's start [s].
            stop_time: its stop [s] (None: open).

        Returns:
            True when reset; False (and nothing done) when the instance died, its FMU answered Fatal,
            or it refuses the reset.
        """
        if self._component is None or self.dead or self._fmu.unzipDirectory in _FATAL:
            return False
        if getattr(self._dll, self.VERSION.name("Reset"))(self._component) > 1:
            return False
        self.messages.clear()
        self._initialized = False
        self.time, self._experiment = start_time, (start_time, stop_time)
        self._setup_experiment()
        return True

    def enter_initialization_mode(self) -> None:
        self._call(self.VERSION.name("EnterInitializationMode"), *self._initialization_arguments())

    def exit_initialization_mode(self) -> None:
        self._call(self.VERSION.name("ExitInitializationMode"))
        self._initialized = True

    def terminate(self) -> None:
        """Terminate when initialised and healthy; the instance stays, for `reset` or `free`."""
        if self._component is not None and self._initialized and not self.dead:
            self._initialized = False
            if getattr(self._dll, self.VERSION.name("Terminate"))(self._component) >= 3:
                self.dead = True

    def free(self) -> None:
        """Terminate (when healthy), free the instance, unload the library; safe to call twice.

        An instance of an FMU that answered Fatal is abandoned instead (see the module's notes).
        """
        if self._fmu is None:
            return
        if self._fmu.unzipDirectory in _FATAL:
            _ABANDONED.append(self._fmu)  # its message handle stays taken: it may still log
            self._component = self._fmu = None
            return
        try:
            if self._component is not None:
                self.terminate()
                getattr(self._dll, self.VERSION.name("FreeInstance"))(self._component)
        finally:
            self._release()
            self._component = None
            self._fmu.freeLibrary()
            self._fmu = None

    # -- values by name (setup, events, tests) ---------------------------------------------
    def set_value(self, name: str, value) -> None:
        """Set one scalar variable by name.

        Parameters:
            name: the variable's name.
            value: its value, of its Python type (bytes for a Binary).
        """
        batch = self._batch([self.info.variables[name]])
        batch.values[0] = _encoded(batch.type, value)
        self._checked(*self._exchange(batch, "Set"))

    def setter(self, names: list[str]) -> Callable[[list], None]:
        """A set of these scalar variables by name, its batched calls made once: for values set
        at every communication point (an input table's).

        Parameters:
            names: the variables' names.

        Returns:
            A function of their values, in the order of `names`, that sets them all.
        """
        batches = self._batches([self.info.variables[name] for name in names])
        slots = [next((b, b.names.index(name)) for b in batches if name in b.names) for name in names]
        calls = tuple(self._exchange(batch, "Set") for batch in batches)

        def set_values(values: list) -> None:
            for (batch, i), value in zip(slots, values):
                batch.values[i] = _encoded(batch.type, value)
            if self.dead:
                raise RuntimeError(f"{self.name}: {calls[0][2]} called after a fatal error")
            self._batched(calls)

        return set_values

    def get_value(self, name: str):
        """One variable's current value by name.

        Parameters:
            name: the variable's name.

        Returns:
            Its value: float, int, bool, str or bytes; a list for an array.
        """
        variable = self.info.variables[name]
        batch = self._batch([variable])
        self._checked(*self._exchange(batch, "Get"))
        values = [_python(batch, value) for value in batch.values]
        return values if variable.shape else values[0]

    # -- the hot path -----------------------------------------------------------------------
    def configure(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        """Build the batches: `inputs` are set by `set_inputs`, `outputs` read by `get_outputs`.

        Parameters:
            inputs: the variables `set_inputs` sets.
            outputs: the variables `get_outputs` reads.
        """
        self.inputs, self.outputs = self._batches(inputs), self._batches(outputs)
        self._set_calls = tuple(self._exchange(b, "Set") for b in self.inputs)
        self._get_calls = tuple(self._exchange(b, "Get") for b in self.outputs)
        self._calls["set"] = tuple((b, name, None) for b, (_, _, name) in zip(self.inputs, self._set_calls))
        self._calls["get"] = tuple((b, name, None) for b, (_, _, name) in zip(self.outputs, self._get_calls))
        self._texts = tuple(b.values for b in self.outputs if b.type == "String")

    def configure_derivatives(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        """The batches of `set_rates` and `get_derivatives`, both of order 1.

        Parameters:
            inputs: the continuous Real inputs `set_rates` sets (FMI 2.0 only).
            outputs: the continuous Real outputs `get_derivatives` reads.
        """
        version = self.VERSION
        self._derivative_batches(inputs, outputs)
        self._calls["rates"] = self._order_one(self.rates, version.input_derivatives)
        self._calls["derivatives"] = self._order_one(self.derivatives, version.output_derivatives)
        self._rate_calls, self._derivative_calls = (
            tuple((getattr(self._dll, name), self._arguments(b, orders), name) for b, name, orders in calls)
            for calls in (self._calls["rates"], self._calls["derivatives"])
        )

    def _derivative_batches(self, inputs: list[Variable], outputs: list[Variable]) -> None:
        """The `rates` batch of `inputs` and the `derivatives` batch of `outputs` (None: none)."""
        version = self.VERSION
        if inputs and version.input_derivatives is None:
            raise ValueError(f"{self.name}: FMI {version.fmi}.0 co-simulation sets no input derivatives")
        self.rates = Batch(inputs, TYPES["Float64"], "", version.real) if inputs else None
        self.derivatives = Batch(outputs, TYPES["Float64"], "", version.real) if outputs else None

    def _order_one(self, batch: Batch | None, name: str | None) -> tuple:
        if batch is None:
            return ()
        return ((batch, name, (self.VERSION.order * batch.nvr)(*(1,) * batch.nvr)),)

    def output_batch(self, kind: str) -> Batch | None:
        """The output batch of a type by its FMI 2.0 name.

        Parameters:
            kind: the type's name (Real: Float64, Integer: Int32, ...).

        Returns:
            The Batch, or None when no output is of that type.
        """
        return next((b for b in self.outputs if b.value_type.name == FMI2_AS_FMI3.get(kind, kind)), None)

    def _batch(self, variables: list[Variable]) -> Batch:
        return Batch(variables, *self._value_type(variables[0]))

    def _batches(self, variables: list[Variable]) -> tuple[Batch, ...]:
        """One batch per get and set function, in the order of the variables' first of each."""
        groups: dict[str, list[Variable]] = {}
        for v in variables:
            groups.setdefault(self._value_type(v)[1], []).append(v)
        return tuple(self._batch(vs) for vs in groups.values())

    def _batched(self, calls: tuple) -> None:
        """Each (FMI function, its arguments after the instance, its name) of `calls`."""
        c = self._component
        for fn, args, name in calls:
            t0 = perf_counter_ns()
            status = fn(c, *args)
            self.time_ns += perf_counter_ns() - t0
            if status > 1:
                self._fail(name, status)

    def set_inputs(self) -> None:
        """One batched set per type over the configured inputs' current buffer values."""
        self._batched(self._set_calls)

    def get_outputs(self) -> None:
        """One batched get per type into the output buffers; Strings copied out of the FMU at once."""
        self._batched(self._get_calls)
        for texts in self._texts:
            for i in range(len(texts)):
                texts[i] = texts[i]  # reading copies the FMU's bytes; the array then holds the copy

    def set_rates(self) -> None:
        """The input derivatives (order 1) of the rates buffer: each input then moves along its
        ramp over the next step."""
        self._batched(self._rate_calls)

    def get_derivatives(self) -> None:
        """The output derivatives (order 1) into the derivatives buffer."""
        self._batched(self._derivative_calls)

    def call_specs(self, kind: str) -> tuple[CallSpec, ...] | None:
        """The C calls of one method, in the order they are made.

        Parameters:
            kind: the method: `set_inputs` ("set"), `get_outputs` ("get"), `set_rates` ("rates"),
                `get_derivatives` ("derivatives"), `do_step` ("step"), or one of `free_state`,
                `get_state` and `set_state` ("free_state", "get_state", "set_state": the call on a
                state's handle).

        Returns:
            Its CallSpecs; None when one of them is no single C call over its buffers (a Binary,
            converted in Python).
        """
        version, component = self.VERSION, self._component
        if kind == "step":
            return (CallSpec(version.fmi, version.name("DoStep"), _address(self._do_step_fn), component),)
        if kind in _STATE_CALLS:
            function, name = self._state_function(_STATE_CALLS[kind])
            return (CallSpec(version.fmi, name, _address(function), component),)
        calls = self._calls[kind]
        if any(batch.type == "Binary" for batch, _, _ in calls):
            return None
        return tuple(
            CallSpec(version.fmi, name, _address(getattr(self._dll, name)), component, batch.vr, batch.nvr,
                     batch.values, batch.n, orders)
            for batch, name, orders in calls
        )  # fmt: skip

    # -- FMU state (for rollback) -------------------------------------------------------------
    def get_state(self, state=None):
        """The FMU state now (GetFMUState).

        Parameters:
            state: a handle to reuse (default: a new one).

        Returns:
            The state's handle.
        """
        state = self.VERSION.state() if state is None else state
        self._state_call("Get", (ctypes.byref(state),))
        return state

    def set_state(self, state, time: float) -> None:
        """Back to the state saved at `time` (SetFMUState).

        Parameters:
            state: the state's handle.
            time: the time it was saved at [s].
        """
        self._state_call("Set", (state,))
        self.time = time

    def free_state(self, state) -> None:
        """FreeFMUState; nothing when the instance or its FMU can take no more calls.

        Parameters:
            state: the state's handle.
        """
        alive = self._component is not None and not self.dead and self._fmu.unzipDirectory not in _FATAL
        if alive and state:
            self._state_call("Free", (ctypes.byref(state),))

    def _state_function(self, verb: str) -> tuple:
        """fmi<n><verb>FMUstate (FMUState), Get, Set or Free: (the function, its name), looked up at
        its first use (a rollback calls them at every step; an FMU without them is never asked)."""
        found = self._state_functions.get(verb)
        if found is None:
            name = self.VERSION.name(f"{verb}{self.VERSION.state_name}")
            found = self._state_functions[verb] = (getattr(self._dll, name), name)
        return found

    def _state_call(self, verb: str, args: tuple) -> None:
        """fmi<n><verb>FMUstate with `args` (`_state_function`)."""
        function, name = self._state_function(verb)
        self._checked(function, args, name)


#: The kinds of call specs on a state's handle, and their functions' names (less prefix and suffix).
_STATE_CALLS = {"free_state": "Free", "get_state": "Get", "set_state": "Set"}


def _python(batch: Batch, value):
    """A value of the batch's buffer as Python's: float, int, bool, str (a Binary: bytes)."""
    if batch.type == "Binary":
        return bytes.fromhex((value or b"").decode())
    if batch.type == "String":
        return (value or b"").decode("utf-8")
    return bool(value) if batch.type == "Boolean" else value


def _address(function) -> int:
    """The C address of a ctypes function."""
    return ctypes.cast(function, ctypes.c_void_p).value


def _encoded(kind: str, value):
    """A value as a batch of type `kind` holds it: a String as UTF-8 bytes, a Binary as hexadecimal."""
    if kind == "Binary":
        return value.hex().encode()
    return str(value).encode("utf-8") if kind == "String" else value
