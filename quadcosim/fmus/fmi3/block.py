"""Block: an FMU's FMI 2.0 slave behind pythonfmu3's FMI 3.0 interface.

pythonfmu3's library calls a Python object's get_float64, set_int32, do_step, ... A Block holds
one instance of the FMU's FMI 2.0 slave class (`slave`, quadcosim/fmus/slaves/) and answers each call with
the slave's own: Float64 is its Real, Int32 its Integer, Boolean and String are themselves, so
values, checks, refusals, the FMU state and the messages are the FMI 2.0 FMU's. What pythonfmu3
does not pass on, Block makes up for:

- fmi3EnterInitializationMode's start time never reaches Python (pythonfmu3 0.3.4 drops it and has
  no setup_experiment call): the slave takes the first doStep's communication point as its start;
- the slave's messages (pythonfmu 0.7.0's LogMsg, which pythonfmu3's library cannot read) are
  handed on as pythonfmu3's after every call;
- `time`, the independent variable FMI 3.0 requires, is read as the slave's time and cannot be set;
- the FMU state is the slave's, serialized by the slave's class (pythonfmu3's would dump it all).

A script makes the FMU's class `class Propulsion(Block, Fmi3Slave): slave = ...`, with Fmi3Slave
written among the bases: pythonfmu3 finds the class by that text (docs/fmus.md).
"""

from __future__ import annotations

from pythonfmu import __version__ as PYTHONFMU_VERSION
from pythonfmu3 import Fmi3Status
from pythonfmu3 import __version__ as PYTHONFMU3_VERSION

from .description import fmi3_description

try:  # written by quadcosim/fmus/build.py into the package an FMU carries (it stands in for quadcosim)
    from ... import VERSION
except ImportError:  # imported from the source tree, not from a built FMU
    VERSION = "0+unbuilt"


#: What pythonfmu3 passes a slave that pythonfmu 0.7.0's Fmi2Slave takes too.
SLAVE_ARGUMENTS = ("instance_name", "resources", "visible")


class Block:
    """A pythonfmu3 slave that is an FMI 2.0 slave of ours (`slave`, the class) underneath."""

    slave: type

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.inner = self.slave(**{k: kwargs[k] for k in SLAVE_ARGUMENTS if k in kwargs})
        self.modelName = self.inner.modelName
        self.time_reference = len(self.inner.vars)  # after every value reference the slave uses
        self.started = False

    def to_xml(self, model_options: dict | None = None):
        tool = f"quadcosim {VERSION} (PythonFMU3 {PYTHONFMU3_VERSION} over PythonFMU {PYTHONFMU_VERSION})"
        return fmi3_description(self.inner.to_xml(), self.time_reference, tool)

    def _passed(self, result=None):
        """`result`, after the slave's messages were handed on to pythonfmu3."""
        queue = self.inner.log_queue
        for message in queue:
            self.log(message.msg, Fmi3Status(int(message.status)), message.category)
        queue.clear()
        return result

    # -- lifecycle ---------------------------------------------------------------------------
    def enter_initialization_mode(self):
        return self._passed(self.inner.enter_initialization_mode())

    def exit_initialization_mode(self):
        return self._passed(self.inner.exit_initialization_mode())

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not self.started:
            self.started = True
            self.inner.setup_experiment(current_time)
        return self._passed(self.inner.do_step(current_time, step_size))

    def terminate(self):
        return self._passed(self.inner.terminate())

    def _get_fmu_state(self) -> dict:
        return self._passed(self.inner._get_fmu_state())

    def _set_fmu_state(self, state: dict) -> None:
        self.started = True
        return self._passed(self.inner._set_fmu_state(state))

    @classmethod
    def _fmu_state_to_bytes(cls, state: dict) -> bytes:
        return cls.slave._fmu_state_to_bytes(state)  # the slave's state is its own to serialize

    @classmethod
    def _fmu_state_from_bytes(cls, state: bytes) -> dict:
        return cls.slave._fmu_state_from_bytes(state)

    # -- values --------------------------------------------------------------------------------
    def get_float64(self, vrs: list[int]) -> list[float]:
        if self.time_reference in vrs:
            return [self.inner.time if vr == self.time_reference else self.get_float64([vr])[0] for vr in vrs]
        return self._passed(self.inner.get_real(vrs))

    def set_float64(self, vrs: list[int], values: list[float]) -> None:
        kept = [(vr, value) for vr, value in zip(vrs, values) if vr != self.time_reference]
        if len(kept) < len(vrs):
            self.inner.report("time is the independent variable and cannot be set")
        return self._passed(self.inner.set_real([vr for vr, _ in kept], [value for _, value in kept]))

    def get_int32(self, vrs: list[int]) -> list[int]:
        return self._passed(self.inner.get_integer(vrs))

    def set_int32(self, vrs: list[int], values: list[int]) -> None:
        return self._passed(self.inner.set_integer(vrs, values))

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._passed(self.inner.get_boolean(vrs))

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        return self._passed(self.inner.set_boolean(vrs, values))

    def get_string(self, vrs: list[int]) -> list[str]:
        return self._passed(self.inner.get_string(vrs))

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        return self._passed(self.inner.set_string(vrs, values))
