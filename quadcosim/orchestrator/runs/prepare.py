"""A run checked before it starts: the scenario, the system and the options against the FMUs.

`prepare` turns a scenario, a system and the options into a `Prepared` run; every user mistake
surfaces there as a UserError, before any FMU is instantiated, and what the user may not expect
(an input nothing sets, a preset's value an FMU does not declare) as a QuadcosimWarning
(`warnings.warn`), also kept in `Prepared.warnings`. A Simulation (simulation.py) runs it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path

from ..engine.algorithm import COUPLINGS, make_algorithm, step_limits, whole_steps
from ..engine.manipulator import Event
from ..errors import UserError, named, warn
from ..fmi.isolated import load_check
from ..results.figures import Body
from ..results.files import versions
from ..systems.inputs import InputTable, read_inputs
from ..systems.ssp import read_ssp
from ..systems.system import (
    CheckedSystem,
    Endpoint,
    System,
    check_system,
    check_values,
    fmu_system,
    resolve,
    unset_inputs,
)
from ..systems.system_file import read_system
from .library import NONE, Library
from .scenario import Scenario


@dataclass
class RunOptions:
    """What a user may change of a scenario's run (None: the scenario's own value)."""

    step: float | None = None
    stop: float | None = None
    master: str | None = None
    system: Path | None = None  # a TOML system file or an SSP 1.0 archive instead of the default
    replace: dict[str, Path] = field(default_factory=dict)  # instance -> FMU file
    overrides: dict[str, object] = field(default_factory=dict)  # `instance.variable` -> value
    multiples: dict[str, int] = field(default_factory=dict)  # instance -> step multiple
    progress: Callable[[float], None] | None = None  # called with the fraction of the run done
    origin: str = "start_values"  # what messages call `overrides` (the API keyword that gave them)
    record: tuple[str, ...] = ()  # glob patterns of the `instance.variable` outputs kept (): all
    output_interval: float | None = None  # [s] keep only the points k * interval (None: every point)
    real_time: float | None = None  # pace the run at this many simulated seconds per second
    coupling: str | None = None  # "constant" or "derivatives" (algorithm.py); None: the master's choice
    feedthrough: str | None = None  # Jacobi's "lag" or "resolve" (algorithm.py; None: the scenario's)
    estimate_error: bool = False  # estimate each output's error from a second run at half the step
    isolate: tuple[str, ...] = ()  # instances run in a process of their own ("all": every one)
    inputs: tuple[Path, ...] = ()  # CSV input tables (systems/inputs.py), after the scenario's
    tolerance: float | None = None  # the step chosen for this scaled coupling defect (algorithm.Tolerance)
    min_step: float | None = None  # [s] its step limits
    max_step: float | None = None


def read_any_system(path: str | Path, library: Library = NONE) -> System:
    """The System of a TOML system file (`.toml`), of one FMU alone (`.fmu`, `fmu_system`) or of an
    SSP 1.0 archive.

    Parameters:
        path: the file.
        library: resolves a system file's `quadcosim:NAME` FMUs (default: none).

    Returns:
        The System.
    """
    path = Path(path)
    if path.suffix.lower() == ".toml":
        return read_system(path, library.fmus)
    if path.suffix.lower() == ".fmu":
        return fmu_system(path)
    return read_ssp(path)


def load_system(
    options: RunOptions, library: Library = NONE, scenario: Scenario | None = None
) -> CheckedSystem:
    """The system of the options, else the scenario's, else the library's default, checked.

    The replacements of the options are applied.

    Parameters:
        options: the run's options (its system and replacements).
        library: the application's default system and FMUs (default: none).
        scenario: the scenario, whose system comes second (default: none).

    Returns:
        The CheckedSystem.
    """
    if options.system:
        system = read_any_system(options.system, library)
    elif scenario is not None and scenario.system is not None:
        system = read_any_system(scenario.system, library)
    else:
        system = library.default_system()
    for instance, fmu in options.replace.items():
        system = system.replace(instance, fmu)
    return check_system(system)


@dataclass
class Prepared:
    """A run whose every input has been checked against the FMUs."""

    scenario: Scenario
    checked: CheckedSystem
    options: RunOptions
    master: str
    step: float
    stop: float | None  # None: no stop time (a Simulation stepped as far as its user likes)
    start_values: dict[Endpoint, object]
    events: list[Event]
    multiples: dict[str, int]
    panels: tuple = ()  # the figure's panels (the library's)
    warnings: list[str] = field(default_factory=list)  # one line each, for the user
    recorded: Selection | None = None  # the outputs recorded (None: every one)
    body: Body | None = None  # the run drawn in 3D (the library's, for these start values)
    coupling: str = "constant"  # how values cross the connections (algorithm.COUPLINGS)
    isolate: frozenset[str] = frozenset()  # the instances run in a process of their own
    inputs: tuple[InputTable, ...] = ()  # the input tables that drive inputs at every point
    feedthrough: str = "lag"  # how the master treats direct feedthrough (algorithm.FEEDTHROUGHS)
    tolerance: float | None = None  # the step chosen for it (algorithm.Tolerance; None: fixed step)
    min_step: float | None = None  # [s] its step limits (None: Tolerance's defaults)
    max_step: float | None = None


@dataclass(frozen=True)
class Selection:
    """The outputs a run records: those matching one of `patterns` (glob over `instance.variable`).
    The checks are judged on their variables at every point whatever is recorded
    (runs/simulation.py)."""

    patterns: tuple[str, ...]

    def __call__(self, name: str) -> bool:
        return any(fnmatchcase(name, pattern) for pattern in self.patterns)


def _selection(patterns: tuple[str, ...], outputs: set[str], instances: list[str]) -> Selection | None:
    """The Selection of the `record` patterns (in a system of one instance also over the bare
    variable names); UserError for a pattern that matches no output."""
    if not patterns:
        return None
    used = []
    for pattern in patterns:
        tried = [pattern] + ([f"{instances[0]}.{pattern}"] if len(instances) == 1 and pattern else [])
        found = next((p for p in tried if any(fnmatchcase(name, p) for name in outputs)), None)
        if found is None:
            some = ", ".join(sorted(outputs)[:6])
            raise UserError(
                f"{named('record', pattern)} matches no output of the system (outputs: {some}, ...)",
                "record",
                pattern,
            )
        used.append(found)
    return Selection(tuple(used))


def _output_interval(interval: float | None, step: float, fixed: bool) -> None:
    """UserError unless the output interval is > 0 and, for a fixed-step master, a whole number
    of steps."""
    if interval is None:
        return
    if not (math.isfinite(interval) and interval > 0):
        raise UserError(
            f"{named('output_interval', interval)} s: must be a number > 0", "output_interval", interval
        )
    steps = interval / step
    if fixed and (round(steps) < 1 or abs(steps - round(steps)) > 1e-9 * steps):
        below = max(1, math.floor(steps)) * step
        raise UserError(
            f"{named('output_interval', interval)} s is not a whole number of steps of {step:g} s "
            f"(try {below:g} or {below + step:g} s)",
            "output_interval",
            interval,
        )


def _start_values(
    scenario: Scenario, options: RunOptions, checked: CheckedSystem, warnings: list[str]
) -> dict[Endpoint, object]:
    """The system's values, then the presets', then [parameters], then the options' `overrides`
    (the API's `set`): each checked.

    A preset's values go only to the variables the instances declare (an FMU made elsewhere need
    not have them all); each instance's skipped ones are named in one line of `warnings`. What
    the user gives explicitly is strict: a variable no instance has is a UserError.
    """
    infos, origin = checked.infos, str(scenario.path)
    values: dict[Endpoint, object] = {}
    for instance, parameters in checked.system.parameters.items():
        values.update(check_values({f"{instance}.{k}": v for k, v in parameters.items()}, infos, "system"))
    explicit = check_values(scenario.parameters, infos, f"{origin}: parameters")
    explicit.update(check_values(options.overrides, infos, options.origin))
    given = {str(end): value for end, value in explicit.items()}
    for preset, choice in scenario.presets:
        where = f"{origin}: {preset.key} = {choice!r}"
        declared, skipped = {}, {}
        for name, value in preset.expand(choice, given, origin).items():
            end = Endpoint.parse(name, where)
            if end.instance in infos and end.variable in infos[end.instance].variables:
                declared[name] = value
            else:
                skipped.setdefault(end.instance, []).append(end.variable)
        values.update(check_values(declared, infos, where))
        for instance, names in skipped.items():
            fmu = (
                f"{infos[instance].label()} ({instance})"
                if instance in infos
                else f"no instance {instance!r}"
            )
            warnings.append(f"{where}: {fmu} declares no {', '.join(names)}: not set")
    values.update(explicit)
    return values


def prepare(
    scenario: Scenario, options: RunOptions, checked: CheckedSystem | None = None, library: Library = NONE
) -> Prepared:
    """Check the scenario and options against the system.

    Each warning is issued as a QuadcosimWarning and kept in the Prepared's `warnings`.

    Parameters:
        scenario: the Scenario.
        options: the run's options.
        checked: the system (default: the options', the scenario's or the library's).
        library: the application's default system, presets and FMUs (default: none).

    Returns:
        The Prepared run.

    Raises:
        UserError: the first mistake.
    """
    checked = checked or load_system(options, library, scenario)
    infos = checked.infos
    origin = str(scenario.path)
    step = scenario.step if options.step is None else options.step
    stop = scenario.stop_time if options.stop is None else options.stop
    for name, value in (("step", step), ("stop", stop)):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or math.isnan(value):
            raise UserError(f"{named(name, value)}: not a number", name, value)
        if math.isinf(value):
            raise UserError(f"{named(name, value)}: not finite", name, value)
        if not value > 0:
            raise UserError(f"{name} = {value:g} s: must be > 0", name, value)
    master = options.master or scenario.master
    tolerance, min_step, max_step = (
        getattr(scenario, key) if getattr(options, key) is None else getattr(options, key)
        for key in ("tolerance", "min_step", "max_step")
    )
    make_algorithm(master, tolerance=tolerance)  # UserError for a tolerance it cannot have
    # with a tolerance the master chooses: ramps where both ends can (docs/orchestrator.md)
    asked = options.coupling or ("derivatives" if tolerance is not None else "constant")
    coupling = _coupling(asked, master)
    feedthrough = _feedthrough(options.feedthrough, scenario.feedthrough, master)
    fixed = master != "adaptive" and tolerance is None
    for key in ("min_step", "max_step") if tolerance is None else ():
        value = getattr(options, key)
        if value is not None:
            raise UserError(
                f"{named(key, value)} s: only a step chosen for a tolerance has limits",
                key,
                value,
            )
    if tolerance is not None:  # the defaults of algorithm.Tolerance, recorded in the settings
        min_step, max_step = step_limits(step, min_step, max_step)
        if min_step > max_step:
            raise UserError(
                f"{named('min_step', min_step)} s is over {named('max_step', max_step)} s",
                "min_step",
                min_step,
            )
    if options.estimate_error and not fixed:
        raise UserError(
            f"{named('estimate_error', True)} compares the run with one at half its step: it needs a "
            f"fixed step, {named('master', 'gauss-seidel', 'jacobi')} without a tolerance",
            "estimate_error",
            True,
        )
    if fixed and stop is not None:
        whole_steps(scenario.start_time, stop, step)
    warnings: list[str] = []
    start_values = _start_values(scenario, options, checked, warnings)
    tables = _tables(scenario, options, checked, fixed, start_values, step)
    driven = {link.connection.target: link.connection.source for link in checked.links}
    driven |= {s.target: f"the input table {table.source}" for table in tables for s in table.signals}
    events = []
    for time, sets in scenario.events:
        where = f"{origin}: event at {time:g} s"
        for end, value in check_values(sets, infos, where, tunable=True).items():
            if end in driven:
                how = "" if isinstance(driven[end], str) else " through a connection"
                raise UserError(f"{where}: {end} is driven by {driven[end]}{how}")
            events.append(Event(time, end, value))
    recorded = {f"{name}.{v.name}" for name, info in infos.items() for v in info.outputs}
    for check in scenario.checks:
        if check.variable not in recorded:
            raise UserError(
                f"{origin}: check {check.kind} {check.variable}: not a recorded output of the system"
            )
        end = Endpoint.parse(check.variable)
        if infos[end.instance].variables[end.variable].type == "String":
            raise UserError(f"{origin}: check {check.kind} {check.variable}: a String cannot be judged")
    selection = _selection(options.record, recorded, list(infos))
    _output_interval(options.output_interval, step, fixed)
    multiples = {**checked.system.multiples, **scenario.step_multiples, **options.multiples}
    warnings += unset_inputs(checked, set(start_values) | {e.target for e in events})  # tables' too
    isolate = _isolated(options.isolate, checked, warnings)
    for line in warnings:
        warn(line)
    return Prepared(
        scenario,
        checked,
        options,
        master,
        step,
        stop,
        start_values,
        events,
        multiples,
        library.panels,
        warnings,
        selection,
        library.body and library.body({str(end): v for end, v in start_values.items()}),
        coupling,
        isolate,
        tables,
        feedthrough,
        tolerance,
        min_step,
        max_step,
    )


def _tables(
    scenario: Scenario,
    options: RunOptions,
    checked: CheckedSystem,
    fixed: bool,
    start_values: dict[Endpoint, object],
    step: float,
) -> tuple[InputTable, ...]:
    """The scenario's input tables, then the options', read and checked; their values at the start
    time join `start_values` (set before initialisation, as fmpy sets them). UserError for the
    adaptive master or a tolerance (either would hold an input over steps of any length), for an
    input in two tables, and for one the scenario's [parameters] or the options' `overrides` set
    too."""
    paths = (*scenario.inputs, *options.inputs)
    if not paths:
        return ()
    if not fixed:
        raise UserError(
            f"{named('inputs', str(paths[0]))}: an input table needs a fixed step, "
            f"{named('master', 'gauss-seidel', 'jacobi')} without a tolerance: a variable step would "
            "hold its values over steps of any length",
            "inputs",
            str(paths[0]),
        )
    tables = tuple(read_inputs(path, checked) for path in paths)
    given = ((scenario.parameters, f"{scenario.path}: parameters"), (options.overrides, options.origin))
    explicit = {resolve(name, checked.infos): origin for names, origin in given for name in names}
    owner: dict[Endpoint, Path] = {}
    for table in tables:
        for signal in table.signals:
            end = signal.target
            if end in owner:
                raise UserError(f"{table.source}: {end} has a column in {owner[end]} too")
            if end in explicit:
                raise UserError(f"{explicit[end]}: {end} is driven by the input table {table.source}")
            owner[end] = table.source
        start_values.update(table.at(scenario.start_time, 1e-9 * step))
    return tables


def _isolated(asked: tuple[str, ...], checked: CheckedSystem, warnings: list[str]) -> frozenset[str]:
    """The instances a run isolates: those asked (`all`: every one), those the system file says,
    and each FMU not the application's own whose binary fails a load check in a child process
    (fmi/isolated.py), with a line in `warnings` saying why. UserError for an unknown instance."""
    infos = checked.infos
    for name in asked:
        if name != "all" and name not in infos:
            raise UserError(
                f"{named('isolate', name)}: no such instance (instances: {', '.join(infos)}, or all)",
                "isolate",
                name,
            )
    isolate = set(infos) if "all" in asked else set(asked) | set(checked.system.isolate)
    for name, info in infos.items():
        if name in isolate or name in checked.system.own:
            continue
        why = load_check(info)
        if why is not None:
            isolate.add(name)
            warnings.append(
                f"{name} ({info.label()}) runs isolated, in a process of its own: in a load check, {why}"
            )
    return frozenset(isolate)


def _coupling(asked: str, master: str) -> str:
    """The coupling of a run; UserError for one that does not exist or that the master cannot do."""
    if asked not in COUPLINGS:
        raise UserError(
            f"{named('coupling', asked)}: expected one of {', '.join(COUPLINGS)}", "coupling", asked
        )
    make_algorithm(master, coupling=asked)  # UserError for the adaptive master with derivatives
    return asked


def _feedthrough(asked: str | None, scenario: str | None, master: str) -> str:
    """How the run's master treats direct feedthrough: the options', else the scenario's (for
    Jacobi; the other masters always resolve it); UserError for an unknown one, or "lag" asked of
    a master that resolves it."""
    chosen = asked or (scenario if master == "jacobi" else None)
    return make_algorithm(master, feedthrough=chosen).feedthrough


def settings(p: Prepared, order: list[str]) -> dict:
    """The JSON's `settings` of a prepared run.

    Parameters:
        p: the Prepared run.
        order: the order its instances step in.

    Returns:
        The settings, by name.
    """
    s, o = p.scenario, p.options
    infos = p.checked.infos
    settings = {
        "system": {
            "name": p.checked.system.name,
            "source": str(o.system or s.system or "built-in"),
            "instances": {
                name: {
                    "fmu": str(info.path),
                    "sha256": info.sha256,
                    "model_name": info.model_name,
                    "generation_tool": info.generation_tool,
                    "guid": info.guid,
                }
                for name, info in infos.items()
            },
            "connections": [str(link.connection) for link in p.checked.links],
            "stepping_order": order,
        },
        "scenario": {"name": s.name, "file": str(s.path), "description": s.description},
        "master": p.master,
        "coupling": p.coupling,
        "feedthrough": p.feedthrough,
        "step": p.step,
        "stop_time": p.stop,
        "step_multiples": p.multiples,
        "start_values": {str(k): v for k, v in p.start_values.items()},
        "parameter_overrides": {name: p.start_values[resolve(name, infos)] for name in o.overrides},
        "replaced_fmus": {k: str(v) for k, v in o.replace.items()},
        "events": [{"time": e.time, "set": str(e.target), "value": e.value} for e in p.events],
        "recorded": list(o.record) or "every output",
        "output_interval": o.output_interval,
        "real_time": o.real_time,
        "isolated": sorted(p.isolate),
        "inputs": [str(table.source) for table in p.inputs],
        "versions": versions(),
    }
    if p.master == "adaptive":
        settings.update(rtol=s.rtol, atol=s.atol)
    if p.tolerance is not None:
        settings.update(tolerance=p.tolerance, min_step=p.min_step, max_step=p.max_step)
    return settings
