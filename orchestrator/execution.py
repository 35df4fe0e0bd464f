"""An execution owns the slaves and the clock; it runs an algorithm, observers and manipulators.

Lifecycle (FMI 2.0): instantiate every FMU (logging on), set up the experiment, set the start
values, enter and exit initialisation mode, let the algorithm make the outputs consistent, then
step to the stop time: at each communication point the due events are applied, the observers
record, and the algorithm steps. On any status worse than fmi2Warning the run stops with one
line naming the instance, the time and the FMU's message; what was recorded stays, marked
incomplete; every instance is freed whatever happens.
"""

from __future__ import annotations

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

    def run(self) -> Outcome:
        """Run to the stop time (or the first failure); always frees every instance."""
        outcome = Outcome()
        try:
            self._initialize(outcome)
            for observer in self.observers:
                observer.start(list(self.slaves.values()), self.start)
            self._loop(outcome)
            outcome.complete = True
        except RunError as error:
            outcome.error = str(error)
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
        stop, end = self.stop, self.stop - 1e-9 * self.step
        for slave in self.slaves.values():
            slave.time_ns = 0
        t = self.start
        began = perf_counter()
        try:
            while True:
                if manager.due(t):
                    manager.apply(t)
                    algorithm.communicate()
                for observer in observers:
                    observer.observe(t)
                outcome.end_time = t
                if t >= end:
                    break
                t = algorithm.do_step(t, min(stop, manager.next_time) if manager.next_time > t else stop)
        finally:
            outcome.wall_time_s = perf_counter() - began
            outcome.steps = algorithm.steps
            outcome.rejected_steps = algorithm.rejected_steps
            outcome.time_per_fmu_s = {name: s.time_ns * 1e-9 for name, s in self.slaves.items()}
