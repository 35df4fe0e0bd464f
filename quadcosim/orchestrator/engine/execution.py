"""An execution owns the slaves and the clock; it runs an algorithm, observers and manipulators.

Lifecycle (FMI 2.0), `initialize`: instantiate every FMU (logging on), set up the experiment,
set the start values, enter and exit initialisation mode, let the algorithm make the outputs
consistent, apply the events due at the start and let the observers see it. `advance(until)`:
step, and at each communication point reached apply the due events and let the observers see
it. `close`: free every instance. `run` does all three, to the stop time. On any status worse
than fmi2Warning the run stops with one line naming the instance, the time and the FMU's
message; what was recorded stays, marked incomplete; every instance is freed whatever happens.
So too on Ctrl-C (SIGINT): the run stops at the next communication point, marked incomplete and
`interrupted`. The signal only sets a flag, because a KeyboardInterrupt raised inside a pythonfmu
FMU's Python code would be its fmi2Fatal; a second Ctrl-C raises KeyboardInterrupt at once.
A fixed-step run steps in the compiled kernel (kernel.py) when it is there and can run the plan,
else in Python; both give the same results bit for bit. A run with input tables steps in Python:
its manager works at every point (manipulator.py).
"""

from __future__ import annotations

import ctypes
import math
import signal
import threading
from time import perf_counter

from ..errors import RunError, UserError
from ..fmi.fmu import FmuInfo
from ..fmi.instance import Instance, InstanceError, Terminated, open_instance
from ..fmi.isolated import IsolatedInstance
from ..results.outcome import Outcome
from ..systems.coupling import couple
from ..systems.system import CheckedSystem, Endpoint
from .algorithm import Algorithm
from .defects import verdict
from .kernel import Kernel
from .manipulator import ScenarioManager
from .observer import Observer


class Interrupted(RunError):
    """The user interrupted the run (SIGINT, Ctrl-C); it stopped at a communication point."""


class StopOnSigint:
    """While active, the first SIGINT sets `requested`; a second raises KeyboardInterrupt.

    Active only in the main thread and when SIGINT has Python's default handler (a program that
    installed its own, or ignores SIGINT, keeps it). `requested` is the C int `flag`, which the
    compiled kernel reads before every step.
    """

    def __init__(self):
        self.flag = ctypes.c_int(0)
        self._previous = None

    @property
    def requested(self) -> bool:
        return bool(self.flag.value)

    @requested.setter
    def requested(self, value: bool) -> None:
        self.flag.value = int(value)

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
    for each run, freed at its end (quadcosim/sweep/worker.py keeps them loaded across runs instead)."""

    def acquire(
        self, name: str, info: FmuInfo, start: float, stop: float, isolated: bool = False
    ) -> Instance:
        """A slave instantiated, with its experiment set up.

        Parameters:
            name: the instance's name.
            info: its FMU's description.
            start: the experiment's start [s].
            stop: its stop [s].
            isolated: in a process of its own (fmi/isolated.py).

        Returns:
            The Instance.

        Raises:
            RunError: it does not load, or its process dies.
            UserError: its archive is damaged and cannot be unpacked.
        """
        try:
            slave = (IsolatedInstance if isolated else open_instance)(name, info)
        except (RunError, UserError):  # a damaged archive is the user's (fmi/fmu.py, safe_extract)
            raise
        except Exception as error:  # fmpy raises plain Exceptions when the binary does not load
            raise RunError(f"{name}: cannot load {info.label()}: {' '.join(str(error).split())}") from None
        try:
            slave.instantiate(start, stop)
        except BaseException:
            slave.free()
            raise
        return slave

    def release(self, slave: Instance) -> None:
        """Free a slave that `acquire` handed out.

        Parameters:
            slave: the Instance.
        """
        slave.free()


class Execution:
    """One run of a checked system from `start` to `stop` (None: no stop time, step as you go)."""

    def __init__(
        self,
        checked: CheckedSystem,
        algorithm: Algorithm,
        start: float,
        stop: float | None,
        step: float,
        start_values: dict[Endpoint, object] | None = None,
        multiples: dict[str, int] | None = None,
        observers: list[Observer] = (),
        manager: ScenarioManager | None = None,
        instances: Instances | None = None,
        output_interval: float | None = None,
        isolate: frozenset[str] = frozenset(),
    ):
        if not step > 0:
            raise UserError(f"step = {step:g} s: the communication step must be > 0")
        if stop is not None and not stop > start:
            raise UserError(f"stop = {stop:g} s: the stop time must be after the start, {start:g} s")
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
        self.output_interval = output_interval  # [s] a variable-step master lands on its points
        self.isolate = isolate  # the instances run in a process of their own
        self.slaves: dict[str, Instance] = {}
        self.sigint = StopOnSigint()
        self.outcome = Outcome()
        self.time = start  # the last communication point reached [s]
        self.nodes: list = []
        self.kernel: Kernel | None = None  # the compiled stepping loop, when it runs this plan
        self.closed = False  # every instance freed

    def run(self) -> Outcome:
        """Run to the stop time (or the first failure, or Ctrl-C); always frees every instance."""
        try:
            with self.sigint:
                self.initialize()
                self.advance(self.stop)
            self.outcome.complete = True
        except RunError as error:
            self.fail(error)
        finally:
            self.close()
        return self.outcome

    def fail(self, error: RunError) -> None:
        """Note why the run stopped.

        Parameters:
            error: why.
        """
        self.outcome.error = str(error)
        self.outcome.interrupted = isinstance(error, Interrupted)

    def initialize(self) -> None:
        """Instantiate, initialise and couple every FMU; the start is the first point observed."""
        outcome = self.outcome
        for name, info in self.checked.infos.items():
            self.slaves[name] = self.instances.acquire(
                name, info, self.start, self.stop, name in self.isolate
            )
        self._set_start_values()
        nodes, outcome.order = couple(self.checked, self.slaves)
        self.nodes = nodes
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
        stop = math.inf if self.stop is None else self.stop
        self.algorithm.setup(
            nodes, self.start, stop, self.step, {index[name]: m for name, m in self.multiples.items()}
        )
        outcome.ramps = list(self.algorithm.interpolated)
        self.manager.start(self.slaves, self.step)
        self.algorithm.initialize()
        for observer in self.observers:
            observer.start(list(self.slaves.values()), self.start)
        # an input table is applied in Python at every step: the Python path is then the faster
        # one (benchmarks/input_tables.py)
        if not self.manager.every_point:
            self.kernel = Kernel.bind(self.algorithm, self.observers, self.sigint)
        for slave in self.slaves.values():
            slave.time_ns = 0
        self._point(self.start)

    def _set_start_values(self) -> None:
        """Set the start values. A value an FMU refuses (the call fails, or the FMU logs an error
        and keeps its old value) is the user's mistake, found before the first step: UserError."""
        for end, value in self.start_values.items():
            slave = self.slaves[end.instance]
            last = slave.messages[-1] if slave.messages else None
            try:
                slave.set_value(end.variable, value)
            except InstanceError:
                refusal = slave.last_message()
            else:
                logged = slave.messages[-1] if slave.messages else last
                if logged is last or logged[0] < 2:  # nothing of status fmi2Discard or worse
                    continue
                refusal = logged[1]
            raise UserError(
                f"{end} = {value!r}: {slave.info.label()} ({end.instance}) refuses it, so the run did "
                f"not start; its message: {refusal}"
            )

    def advance(self, until: float | None) -> float:
        """Step to the communication point at or just past `until`, never beyond the stop time.

        Parameters:
            until: the time to reach [s] (None: the stop time).

        Returns:
            The time reached [s].

        Raises:
            RunError: an FMU fails.
            Interrupted: on Ctrl-C (the points reached so far are observed).
        """
        algorithm, manager, sigint, outcome = self.algorithm, self.manager, self.sigint, self.outcome
        observers, due, do_step, kernel = tuple(self.observers), manager.due, algorithm.do_step, self.kernel
        stop = math.inf if self.stop is None else self.stop
        until = stop if until is None else min(until, stop)
        end = until - 1e-9 * self.step
        t = self.time
        began = perf_counter()
        try:
            while t < end and outcome.ended is None:
                if sigint.requested:
                    raise Interrupted("interrupted by SIGINT (Ctrl-C); the results up to here are kept")
                try:
                    limit = min(until, manager.next_time) if manager.next_time > t else until
                    if self.output_interval is not None:
                        limit = min(limit, self._next_output(t))
                    if kernel is not None:  # many steps, to the next point Python has work at
                        points = (
                            min(observer.next_point() for observer in observers) if observers else math.inf
                        )
                        reached = kernel.advance(t, end, manager.next_time - manager.slack, points, limit)
                        if reached is None:  # Ctrl-C before a step
                            continue
                    else:
                        reached = do_step(t, limit)
                except Terminated as ended:
                    reached = self._terminated(ended)
                if due(reached) and outcome.ended is None:
                    t = reached  # a failing event leaves the point the last good step's: it is kept
                    self._apply_events(reached)
                for observer in observers:
                    observer.observe(reached)
                t = reached
        finally:
            self.time = outcome.end_time = t
            outcome.wall_time_s += perf_counter() - began
            outcome.steps = algorithm.steps
            outcome.rejected_steps = algorithm.rejected_steps
            outcome.time_per_fmu_s = {name: s.time_ns * 1e-9 for name, s in self.slaves.items()}
            outcome.defects = algorithm.defects()
            outcome.step_control, outcome.step_history, outcome.over_tolerance = algorithm.step_control()
            outcome.unreliable = verdict(outcome.defects)
        return t

    def _next_output(self, t: float) -> float:
        """The first output point start + k interval after t [s]."""
        interval = self.output_interval
        return self.start + (math.floor((t - self.start) / interval + 1e-9) + 1) * interval

    def _terminated(self, ended: Terminated) -> float:
        """An FMU ended the simulation: its outputs at its last successful time are read, and
        that time is the run's last point; no instance is stepped again (FMI 2.0, 4.2.3)."""
        ended.slave.get_outputs()
        self.outcome.ended = str(ended)
        return ended.time

    def _apply_events(self, t: float) -> None:
        """Apply the events due at t; when one fails, the point is observed before RunError."""
        try:
            self.manager.apply(t)
        except RunError:
            for observer in self.observers:
                observer.observe(t)
            raise
        self.algorithm.communicate()

    def _point(self, t: float) -> None:
        """The start reached: apply the events due, then let the observers see it."""
        self.time = self.outcome.end_time = t
        if self.manager.due(t):
            self._apply_events(t)
        for observer in self.observers:
            observer.observe(t)

    def close(self) -> None:
        """Free every instance (and what the algorithm holds in them); the observers finish."""
        if self.closed:
            return
        self.closed = True
        try:
            self.algorithm.close()
        finally:
            for slave in self.slaves.values():
                self.instances.release(slave)
            for observer in self.observers:
                observer.finish()
