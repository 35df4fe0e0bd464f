"""An execution owns the slaves and the clock; it runs an algorithm, observers and manipulators.

Lifecycle (FMI 2.0): instantiate every FMU (logging on), set up the experiment, set the start
values, enter and exit initialisation mode, let the algorithm make the outputs consistent, then
step to the stop time: at each communication point the due events are applied, the observers
record, and the algorithm steps. On any status worse than fmi2Warning the run stops with one
line naming the instance, the time and the FMU's message; what was recorded stays, marked
incomplete; every instance is freed whatever happens. So too on Ctrl-C (SIGINT): the run stops at
the next communication point, marked incomplete and `interrupted`. The signal only sets a flag,
because a KeyboardInterrupt raised inside a pythonfmu FMU's Python code would be its fmi2Fatal;
a second Ctrl-C raises KeyboardInterrupt at once.
"""

from __future__ import annotations

import signal
import threading
from dataclasses import dataclass, field
from time import perf_counter

from .algorithm import Algorithm
from .coupling import couple
from .errors import RunError, UserError
from .fmu import FmuInfo
from .manipulator import ScenarioManager
from .observer import Observer
from .slave import Slave
from .system import CheckedSystem, Endpoint


@dataclass
class Outcome:
    """What a run did: the figures of the result JSON."""

    complete: bool = False
    error: str | None = None
    end_time: float | None = None  # last communication point reached [s]
    wall_time_s: float = 0.0  # the stepping loop alone
    steps: int = 0
    rejected_steps: int = 0
    time_per_fmu_s: dict[str, float] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)
    interrupted: bool = False  # stopped by Ctrl-C (SIGINT)


class Interrupted(RunError):
    """The user interrupted the run (SIGINT, Ctrl-C); it stopped at a communication point."""


class StopOnSigint:
    """While active, the first SIGINT sets `requested`; a second raises KeyboardInterrupt.

    Active only in the main thread and when SIGINT has Python's default handler (a program that
    installed its own, or ignores SIGINT, keeps it).
    """

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self) -> StopOnSigint:
        main = threading.current_thread() is threading.main_thread()
        if main and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


class Instances:
    """Where an execution gets its slaves and gives them back: here a new instance of every FMU
    for each run, freed at its end (sweep/worker.py keeps them loaded across runs instead)."""

    def acquire(self, name: str, info: FmuInfo, start: float, stop: float) -> Slave:
        """A slave instantiated, with its experiment set up; RunError when it does not load."""
        try:
            slave = Slave(name, info)
        except Exception as error:  # fmpy raises plain Exceptions when the binary does not load
            raise RunError(f"{name}: cannot load {info.label()}: {' '.join(str(error).split())}") from None
        try:
            slave.instantiate(start, stop)
        except BaseException:
            slave.free()
            raise
        return slave

    def release(self, slave: Slave) -> None:
        slave.free()


class Execution:
    """One run of a checked system from `start` to `stop`."""

    def __init__(
        self,
        checked: CheckedSystem,
        algorithm: Algorithm,
        start: float,
        stop: float,
        step: float,
        start_values: dict[Endpoint, object] | None = None,
        multiples: dict[str, int] | None = None,
        observers: list[Observer] = (),
        manager: ScenarioManager | None = None,
        instances: Instances | None = None,
    ):
        if not step > 0 or not stop > start:
            raise UserError(
                f"need step > 0 and stop > start (step {step:g} s, start {start:g} s, stop {stop:g} s)"
            )
        for name, m in (multiples or {}).items():
            if name not in checked.infos:
                raise UserError(
                    f"step multiple for {name!r}: no such instance (instances: {', '.join(checked.infos)})"
                )
            if not (isinstance(m, int) and m >= 1):
                raise UserError(f"step multiple of {name} = {m!r}: must be a whole number >= 1")
        self.checked = checked
        self.algorithm = algorithm
        self.start, self.stop, self.step = start, stop, step
        self.start_values = start_values or {}
        self.multiples = multiples or {}
        self.observers = list(observers)
        self.manager = manager or ScenarioManager([])
        self.instances = instances or Instances()
        self.slaves: dict[str, Slave] = {}
        self.sigint = StopOnSigint()

    def run(self) -> Outcome:
        """Run to the stop time (or the first failure, or Ctrl-C); always frees every instance."""
        outcome = Outcome()
        try:
            with self.sigint:
                self._initialize(outcome)
                for observer in self.observers:
                    observer.start(list(self.slaves.values()), self.start)
                self._loop(outcome)
            outcome.complete = True
        except RunError as error:
            outcome.error = str(error)
            outcome.interrupted = isinstance(error, Interrupted)
        finally:
            for slave in self.slaves.values():
                self.instances.release(slave)
            for observer in self.observers:
                observer.finish()
        return outcome

    def _initialize(self, outcome: Outcome) -> None:
        for name, info in self.checked.infos.items():
            self.slaves[name] = self.instances.acquire(name, info, self.start, self.stop)
        for end, value in self.start_values.items():
            self.slaves[end.instance].set_value(end.variable, value)
        nodes, outcome.order = couple(self.checked, self.slaves)
        for slave in self.slaves.values():
            slave.enter_initialization_mode()
        # Initial values through the connections: every instance's initial outputs, then one pass in
        # stepping order per instance (enough for any chain), so that an FMU computing something from
        # its inputs at exitInitializationMode (the body's rotor speeds of the reaction torque) sees
        # the connected values, not its own start values.
        for node in nodes:
            node.slave.get_outputs()
        for _ in nodes:
            for node in nodes:
                node.pull()
                node.slave.set_inputs()
                node.slave.get_outputs()
        for slave in self.slaves.values():
            slave.exit_initialization_mode()
        index = {node.slave.name: node.index for node in nodes}
        self.algorithm.setup(
            nodes, self.start, self.stop, self.step, {index[name]: m for name, m in self.multiples.items()}
        )
        self.manager.start(self.slaves, self.step)
        self.algorithm.initialize()
        outcome.end_time = self.start

    def _loop(self, outcome: Outcome) -> None:
        algorithm, manager, observers = self.algorithm, self.manager, tuple(self.observers)
        sigint = self.sigint
        stop, end = self.stop, self.stop - 1e-9 * self.step
        for slave in self.slaves.values():
            slave.time_ns = 0
        t = self.start
        began = perf_counter()
        try:
            while True:
                if manager.due(t):
                    try:
                        manager.apply(t)
                    except RunError:  # the point is still the last good step's: keep it
                        _record(observers, outcome, t)
                        raise
                    algorithm.communicate()
                _record(observers, outcome, t)
                if t >= end:
                    break
                if sigint.requested:
                    raise Interrupted("interrupted by SIGINT (Ctrl-C); the results up to here are kept")
                t = algorithm.do_step(t, min(stop, manager.next_time) if manager.next_time > t else stop)
        finally:
            outcome.wall_time_s = perf_counter() - began
            outcome.steps = algorithm.steps
            outcome.rejected_steps = algorithm.rejected_steps
            outcome.time_per_fmu_s = {name: s.time_ns * 1e-9 for name, s in self.slaves.items()}


def _record(observers: tuple[Observer, ...], outcome: Outcome, t: float) -> None:
    """Let the observers see communication point t, the last one reached."""
    for observer in observers:
        observer.observe(t)
    outcome.end_time = t
