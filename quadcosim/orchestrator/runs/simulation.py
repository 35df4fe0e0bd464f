"""A co-simulation you step yourself: from a notebook, a learning loop, a test.

    with Simulation("system.ssp", step=1e-3, start_values={"body.z0": 1.0}) as sim:
        sim.advance(0.5)                      # to t = 0.5 s
        sim.set("controller.phi_ref", 0.1)    # an input or a tunable parameter, now
        saved = sim.get_state()
        sim.step(100)                         # 100 communication steps
        print(sim.time, sim.get("body.phi"))
        sim.set_state(saved)                  # back to t = 0.5 s, the later points forgotten
        result = sim.result()                 # what was recorded so far, as a Result

A Simulation runs what `prepare` (prepare.py) made, and is the only one that drives the engine's
Execution: `Simulation.from_prepared(p)` is ready to step, `Simulation.run_to_stop(p)` is a whole
run (quadcosim.run's, run.py). Its keyword form, above, is prepared as a scenario of its own, so
that its start values and events are checked as a scenario's.

The FMUs are instantiated and initialised when the Simulation is made, and freed by `close`
(or at the end of the `with` block). A failing FMU raises RunError; the Simulation then takes
no more steps. Ctrl-C during `advance` stops at the next communication point and raises
`Interrupted` (a RunError), after which stepping may go on.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from pathlib import Path

import numpy as np

from ..engine.algorithm import make_algorithm
from ..engine.defects import verdict
from ..engine.execution import Execution, Instances, Interrupted
from ..engine.manipulator import Event, ScenarioManager
from ..engine.observer import Observer, Pacer, Progress, Recorder
from ..engine.snapshot import Snapshot
from ..errors import RunError, UserError, warn
from ..results.result import Result
from ..systems.ssp import fmu_experiment
from ..systems.system import CheckedSystem, System, check_system, check_values, lookup, resolve
from .library import NONE, Library
from .prepare import Prepared, RunOptions, prepare, read_any_system, settings
from .scenario import Scenario


def _judge(p: Prepared) -> Recorder | None:
    """A Recorder of the checks' variables at every point, when the run's own recorder does not keep
    them all there (an output interval, or `record` patterns that leave one out); else None."""
    judged = frozenset(check.variable for check in p.scenario.checks)
    if not judged:
        return None
    if p.options.output_interval is None and (p.recorded is None or all(map(p.recorded, judged))):
        return None
    return Recorder(record=judged.__contains__)


class State:
    """A saved state of a Simulation: the FMU states, the exchange buffers, the master's counters,
    the recorders' rows and the events applied."""

    def __init__(self, snapshot: Snapshot, time: float, position: dict, rows: tuple[int, ...], events: int):
        self.snapshot, self.time, self.position, self.rows = snapshot, time, position, rows
        self.events = events


def checked_system(
    system: CheckedSystem | System | str | Path, replace: dict | None = None, library: Library = NONE
) -> CheckedSystem:
    """A checked system, with replacements.

    Parameters:
        system: a checked one, a System, or the path of a TOML system file or an SSP archive.
        replace: instance -> another FMU file for it (default: none).
        library: resolves a system file's `quadcosim:NAME` FMUs (default: none).

    Returns:
        The CheckedSystem.
    """
    if isinstance(system, CheckedSystem) and not replace:
        return system
    if isinstance(system, CheckedSystem):
        system = system.system
    if isinstance(system, (str, Path)):
        system = read_any_system(system, library)
    for instance, fmu in (replace or {}).items():
        system = system.replace(instance, fmu)
    return check_system(system)


#: The communication step of a Simulation whose system and FMUs give none [s].
DEFAULT_STEP = 1e-3


def default_step(checked: CheckedSystem) -> float:
    """The step a Simulation takes when it is given none.

    Parameters:
        checked: the system.

    Returns:
        Its DefaultExperiment's step, else the smallest stepSize its FMUs declare, else
        DEFAULT_STEP [s].
    """
    own = checked.system.experiment.step if checked.system.experiment is not None else None
    return own or fmu_experiment(checked).step or DEFAULT_STEP


class Simulation:
    """A prepared run instantiated and initialised, stepped on request; every output recorded.

    Attributes:
        checked: the CheckedSystem it runs (instances, connections, each FMU's description).
        name: the name its Result gets.
        prepared: the Prepared run it steps (quadcosim/orchestrator/runs/prepare.py).
        library: resolves a system file's `quadcosim:NAME` FMUs (quadcosim.Simulation: the
            quadrotor's).
    """

    #: Resolves a system file's `quadcosim:NAME` FMUs (quadcosim.Simulation: the quadrotor's).
    library: Library = NONE

    def __init__(
        self,
        system: CheckedSystem | System | str | Path,
        *,
        master: str = "gauss-seidel",
        step: float | None = None,
        start: float = 0.0,
        stop: float | None = None,
        start_values: dict[str, object] | None = None,
        replace: dict[str, str | Path] | None = None,
        multiples: dict[str, int] | None = None,
        events: list[Event] | None = None,
        rtol: float = 1e-4,
        atol: float = 1e-6,
        name: str = "simulation",
        coupling: str = "constant",
        isolate: str | tuple[str, ...] | list[str] = (),
        feedthrough: str | None = None,
    ):
        """Instantiate and initialise the system's FMUs: ready to step from `start`.

        Parameters:
            system: a CheckedSystem, a System, or the path of a TOML system file
                (docs/system-format.md) or an SSP 1.0 archive.
            master: "gauss-seidel", "jacobi" or "adaptive".
            step: the communication step [s] (the adaptive master's first one; default: the
                system's DefaultExperiment's, else the smallest stepSize its FMUs declare, else
                DEFAULT_STEP).
            start: the start time [s].
            stop: the stop time the FMUs are told [s] (None: none).
            start_values: `instance.variable` -> value, SI units, set before initialisation,
                after the system's own (an SSP's parameter bindings).
            replace: instance -> another FMU file for it.
            multiples: instance -> step multiple M (it steps every M-th communication step),
                over the system file's `step_multiple`.
            events: values set when their time is reached, checked as a scenario's [[events]]
                (quadcosim/orchestrator/engine/manipulator.py).
            rtol: the adaptive master's relative tolerance.
            atol: the adaptive master's absolute tolerance [the outputs' units].
            name: the name of its Result.
            coupling: "constant" or "derivatives" (`algorithm.py`, docs/orchestrator.md).
            isolate: instances whose FMU runs in a process of its own, or "all"
                (quadcosim/orchestrator/fmi/isolated.py; default: none, but a foreign FMU whose
                binary fails a load check).
            feedthrough: the Jacobi master's "lag" or "resolve" (`algorithm.py`; default: lag).

        Raises:
            UserError: a mistake in the system or the values, found before any FMU steps.
            RunError: an FMU failed to instantiate or initialise.
        """
        checked = checked_system(system, replace, self.library)
        scenario = Scenario(
            name=name,
            path=Path(name),
            description="",
            stop_time=stop,
            step=default_step(checked) if step is None else step,
            master=master,
            rtol=rtol,
            atol=atol,
            events=tuple((event.time, {str(event.target): event.value}) for event in events or ()),
            step_multiples=dict(multiples or {}),
            start_time=start,
        )
        options = RunOptions(
            system=Path(system) if isinstance(system, (str, Path)) else None,  # the settings' source
            overrides=dict(start_values or {}),
            origin="start_values",
            coupling=coupling,
            feedthrough=feedthrough,
            isolate=(isolate,) if isinstance(isolate, str) else tuple(isolate),
        )
        self._assemble(prepare(scenario, options, checked, self.library))
        self._initialize()

    @classmethod
    def from_prepared(cls, prepared: Prepared, instances: Instances | None = None) -> Simulation:
        """The prepared run's FMUs instantiated and initialised, ready to step.

        Parameters:
            prepared: what `prepare` made of a scenario, a system and the options.
            instances: instances kept from an earlier run to reset and reuse (a sweep's worker;
                default: new ones).

        Returns:
            The Simulation, at the scenario's `start_time`.
        """
        simulation = cls.__new__(cls)
        simulation._assemble(prepared, instances)
        simulation._initialize()
        return simulation

    @classmethod
    def run_to_stop(cls, prepared: Prepared, instances: Instances | None = None) -> Simulation:
        """A whole run: the FMUs instantiated, initialised, stepped to the stop time and freed.
        A failing FMU, or Ctrl-C, ends it incomplete without raising (`result()` says why).

        Parameters:
            prepared: what `prepare` made of a scenario, a system and the options.
            instances: instances to reset and reuse (default: new ones).

        Returns:
            The closed Simulation; its `result()` is the run's.

        Raises:
            UserError: a start value an FMU refuses.
        """
        simulation = cls.__new__(cls)
        simulation._assemble(prepared, instances)
        outcome = simulation._execution.run()
        if not outcome.complete:
            simulation._failed = RunError(outcome.error)
        return simulation

    def _assemble(self, p: Prepared, instances: Instances | None = None) -> None:
        """The engine's Execution of `p`, its recorder and observers; no FMU is loaded yet."""
        self.prepared, self.checked, self.name = p, p.checked, p.scenario.name
        o = p.options
        self._recorder = Recorder(record=p.recorded, interval=o.output_interval)
        self._judge = _judge(p)
        self._recorders = [self._recorder] + ([self._judge] if self._judge else [])
        observers: list[Observer] = list(self._recorders)
        if o.progress is not None:
            observers.append(Progress(o.progress, p.scenario.start_time, p.stop))
        self._pacer = None if o.real_time is None else Pacer(o.real_time)
        if self._pacer is not None:
            observers.append(self._pacer)
        self._execution = Execution(
            p.checked,
            make_algorithm(
                p.master,
                p.scenario.rtol,
                p.scenario.atol,
                p.coupling,
                p.feedthrough,
                p.tolerance,
                p.min_step,
                p.max_step,
            ),
            p.scenario.start_time,
            p.stop,
            p.step,
            p.start_values,
            p.multiples,
            observers,
            ScenarioManager(p.events, p.inputs),
            instances,
            o.output_interval,
            p.isolate,
        )
        self._states: list[State] = []
        self._failed: RunError | None = None
        self._driven = {link.connection.target for link in self.checked.links}
        self._driven |= {signal.target for table in p.inputs for signal in table.signals}

    def _initialize(self) -> None:
        """Instantiate and initialise the FMUs; on any failure they are freed and it is raised."""
        try:
            self._execution.initialize()
        except BaseException:
            self._execution.close()
            raise

    # -- the clock ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """The communication point reached [s]."""
        return self._execution.time

    def advance(self, until: float) -> float:
        """Step to the communication point at or just past `until`.

        Parameters:
            until: the time to reach [s], at most the stop time.

        Returns:
            The time reached [s].

        Raises:
            UserError: `until` is past the stop time, before the current time, or not a number.
            RunError: an FMU failed (the Simulation then takes no more steps), or Ctrl-C stopped
                it at a communication point (`Interrupted`: stepping may go on).
        """
        self._usable()
        execution = self._execution
        self._check_until(until, f"advance({until!r})")
        if until < execution.time - 1e-9 * execution.step:
            raise UserError(
                f"advance({until!r}): the simulation is at t = {execution.time:.9g} s already; it steps "
                "forward only (set_state goes back to a saved state)"
            )
        try:
            with execution.sigint:
                return execution.advance(until)
        except RunError as error:
            if isinstance(error, Interrupted):  # after Ctrl-C, stepping may go on:
                execution.sigint.requested = False  # the next advance must not stop at once
            else:
                self._failed = error
                execution.fail(error)
            raise

    def step(self, n: int = 1) -> float:
        """Take `n` communication steps of the step size.

        Parameters:
            n: how many steps, a whole number >= 1.

        Returns:
            The time reached [s].

        Raises:
            UserError: `n` is not a whole number >= 1, or the steps go past the stop time.
            RunError: as `advance`.
        """
        if not (isinstance(n, int) and n >= 1):
            raise UserError(f"step({n!r}): the number of steps must be a whole number >= 1")
        self._usable()
        until = self.time + n * self._execution.step
        self._check_until(until, f"step({n!r}) from t = {self.time:.9g} s to {until:.9g} s")
        return self.advance(until)

    def _check_until(self, until: float, call: str) -> None:
        """UserError when `until` is no number or lies past the stop time (round-off aside: adding
        steps must reach the stop itself)."""
        if not isinstance(until, numbers.Real) or math.isnan(until):
            raise UserError(f"{call}: the time to reach must be a number [s]")
        stop = self._execution.stop
        if stop is not None and until > stop + 1e-9 * self._execution.step:
            raise UserError(f"{call}: past the stop time, {stop:.9g} s")

    # -- values -------------------------------------------------------------------------------
    def get(self, name: str):
        """The current value of a variable.

        Parameters:
            name: any variable, `instance.variable`.

        Returns:
            Its value now, in its unit: a float, int, bool or str.

        Raises:
            UserError: no such instance or variable.
        """
        self._usable()
        end = resolve(name, self.checked.infos, "get")
        lookup(end, self.checked.infos, "get")
        return self._execution.slaves[end.instance].get_value(end.variable)

    def set(self, name: str, value) -> None:
        """Set an input or a tunable parameter now, as a scenario's event: the outputs that depend
        on it follow, and the point recorded at this time shows the new values.

        Parameters:
            name: the variable, `instance.variable`: an input no connection drives, or a tunable
                parameter.
            value: its new value, in its unit (SI), of its type.

        Raises:
            UserError: no such variable, the wrong type, not settable now, or driven through a
                connection or an input table.
        """
        self._usable()
        (end, typed), = check_values({name: value}, self.checked.infos, "set", tunable=True).items()
        if end in self._driven:
            raise UserError(f"set: {end} is driven through a connection or an input table")
        self._execution.slaves[end.instance].set_value(end.variable, typed)
        self._execution.algorithm.communicate()
        for recorder in self._recorders:  # the point now holds the new values, as after an event
            recorder.observe_again(self.time)

    # -- states -------------------------------------------------------------------------------
    def get_state(self) -> State:
        """The whole co-simulation's state now (every FMU must offer canGetAndSetFMUstate).

        Returns:
            The State, for `set_state`; `free_state` or `close` frees it.

        Raises:
            UserError: an FMU cannot save its state.
        """
        self._usable()
        missing = [n for n, info in self.checked.infos.items() if not info.can_get_and_set_state]
        if missing:
            raise UserError(f"get_state: {', '.join(missing)} cannot save its state (canGetAndSetFMUstate)")
        snapshot = Snapshot(self._execution.nodes)
        snapshot.save()
        rows = tuple(recorder.rows for recorder in self._recorders)
        execution = self._execution
        state = State(snapshot, self.time, execution.algorithm.position(), rows, execution.manager.position())
        self._states.append(state)
        return state

    def set_state(self, state: State) -> None:
        """Back to a state of this Simulation; the points recorded after it are forgotten.

        Parameters:
            state: a State `get_state` returned, not freed.

        Raises:
            UserError: the state is not one of this Simulation's, or was freed.
        """
        self._usable()
        if state not in self._states:
            raise UserError("set_state: that state was not saved by this Simulation (or was freed)")
        state.snapshot.restore(state.time)
        algorithm, outcome = self._execution.algorithm, self._execution.outcome
        algorithm.seek(state.position)
        self._execution.manager.seek(state.events)  # an event after the state is applied again
        # the stats follow the restored counters at once, not at the next advance
        outcome.steps, outcome.rejected_steps = algorithm.steps, algorithm.rejected_steps
        outcome.defects = algorithm.defects()
        outcome.unreliable = verdict(outcome.defects)
        outcome.step_control, outcome.step_history, outcome.over_tolerance = algorithm.step_control()
        self._execution.time = outcome.end_time = state.time
        for recorder, rows in zip(self._recorders, state.rows):
            recorder.truncate(rows)

    def free_state(self, state: State) -> None:
        """Free a saved state's FMU states (`close` frees every state left).

        Parameters:
            state: a State `get_state` returned; one already freed is ignored.
        """
        if state in self._states:
            self._states.remove(state)
            state.snapshot.free()

    # -- the result and the end -----------------------------------------------------------------
    def result(self) -> Result:
        """Every output recorded so far (the start, then each communication point), with the
        run's settings and warnings; no check judged (quadcosim.run judges them). A run whose
        coupling is not resolved (`Outcome.unreliable`) says so in one more warning, issued here as
        a QuadcosimWarning (once: Python shows a warning once per message and line).

        Returns:
            A Result, its checks empty; `complete` False after an FMU failed.
        """
        p = self.prepared
        time, columns = self._recorder.columns()
        outcome = dataclasses.replace(self._execution.outcome, complete=self._failed is None)
        if self._pacer is not None:
            outcome.real_time_lag_s = self._pacer.lag
        warned = list(p.warnings)
        if outcome.unreliable is not None:
            warned.append(f"{self.name} is UNRELIABLE, its checks cannot PASS: {outcome.unreliable}")
            warn(warned[-1])
        return Result(
            name=self.name,
            description=p.scenario.description,
            time=time,
            columns=columns,
            units=dict(self._recorder.units),
            outcome=outcome,
            settings={**settings(p, outcome.order), "ramps": outcome.ramps},
            panels=p.panels,
            body=p.body,
            warnings=warned,
        )

    def judged(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The checks' variables at every communication point so far, whatever the run records
        (`record`, `output_interval`): what the checks are judged on.

        Returns:
            (time [s], `instance.variable` -> its values), as `Recorder.columns` gives them; every
            recorded output when the files keep every point of the checks' variables.
        """
        return (self._judge or self._recorder).columns()

    def close(self) -> None:
        """Free the saved states and every FMU instance; safe to call twice."""
        if self._execution.closed:
            return
        for state in self._states:
            state.snapshot.free()  # nothing is called on an instance that can take no more calls
        self._states.clear()
        self._execution.outcome.complete = self._failed is None
        self._execution.close()

    def _usable(self) -> None:
        if self._failed is not None:
            raise RunError(f"the simulation failed at t = {self.time:.9g} s: {self._failed}")
        if self._execution.closed:
            raise RunError("the simulation is closed")

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
