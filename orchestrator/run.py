"""One run of a scenario on a system: check everything the user gave, run, write CSV, JSON and PNG.

`prepare` turns a scenario, a system and the command-line options into a fully checked run;
every user mistake surfaces there as a UserError, before any FMU is instantiated. `execute` runs
it and writes `DIR/NAME.csv`, `DIR/NAME.json` and `DIR/NAME.png` (shared/design/INTERFACES.md),
also when the run fails half-way (then marked incomplete).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .algorithm import Adaptive, make_algorithm
from .checks import CheckResult
from .errors import UserError
from .execution import Execution, Instances, Outcome
from .manipulator import Event, ScenarioManager
from .observer import Progress, Recorder
from .results import load_csv, versions, write_json
from .scenario import Scenario
from .ssp import read_ssp
from .system import CheckedSystem, Endpoint, System, check_system, check_values, default_system


@dataclass
class RunOptions:
    """The options of `quadcosim run` (None: the scenario's own value)."""

    out_dir: Path = Path("results")
    step: float | None = None
    stop: float | None = None
    master: str | None = None
    system: Path | None = None  # an SSP 1.0 archive instead of the built-in system
    replace: dict[str, Path] = field(default_factory=dict)  # instance -> FMU file
    overrides: dict[str, object] = field(default_factory=dict)  # --set instance.variable -> value
    multiples: dict[str, int] = field(default_factory=dict)  # instance -> step multiple
    plot: bool = True
    progress: Callable[[float], None] | None = None


def load_system(options: RunOptions) -> CheckedSystem:
    """The built-in system or the SSP's, with the replacements, checked."""
    system: System = read_ssp(options.system) if options.system else default_system()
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
    stop: float
    start_values: dict[Endpoint, object]
    events: list[Event]
    multiples: dict[str, int]


def prepare(scenario: Scenario, options: RunOptions, checked: CheckedSystem | None = None) -> Prepared:
    """Check the scenario and options against the system; UserError on the first mistake."""
    checked = checked or load_system(options)
    infos = checked.infos
    origin = str(scenario.path)
    step = scenario.step if options.step is None else options.step
    stop = scenario.stop_time if options.stop is None else options.stop
    if not step > 0 or not stop > 0:
        raise UserError(f"--step and --stop must be > 0 (step {step:g} s, stop {stop:g} s)")
    master = options.master or scenario.master
    out = Path(options.out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"--out {out}: cannot create the folder ({error.strerror or error})") from None
    if not os.access(out, os.W_OK):
        raise UserError(f"--out {out}: the folder is not writable")
    start_values = {}
    for instance, values in checked.system.parameters.items():
        start_values.update(check_values({f"{instance}.{k}": v for k, v in values.items()}, infos, "system"))
    start_values.update(check_values(scenario.start_values(), infos, f"{origin}: parameters"))
    start_values.update(check_values(options.overrides, infos, "--set"))
    driven = {link.connection.target: link.connection.source for link in checked.links}
    events = []
    for time, sets in scenario.events:
        where = f"{origin}: event at {time:g} s"
        for end, value in check_values(sets, infos, where, tunable=True).items():
            if end in driven:
                raise UserError(f"{where}: {end} is driven by {driven[end]} through a connection")
            events.append(Event(time, end, value))
    recorded = {
        f"{name}.{v.name}" for name, info in infos.items() for v in info.outputs if v.type != "String"
    }
    for check in scenario.checks:
        if check.variable not in recorded:
            raise UserError(
                f"{origin}: check {check.kind} {check.variable}: not a recorded output of the system"
            )
    multiples = {**scenario.step_multiples, **options.multiples}
    return Prepared(scenario, checked, options, master, step, stop, start_values, events, multiples)


@dataclass
class RunReport:
    """A finished (or failed) run: its outcome, checks and files."""

    prepared: Prepared
    outcome: Outcome
    checks: list[CheckResult]
    csv: Path
    json: Path
    png: Path | None
    columns: dict

    @property
    def passed(self) -> bool:
        return self.outcome.complete and all(c.passed for c in self.checks)


def _settings(p: Prepared, order: list[str]) -> dict:
    s, o = p.scenario, p.options
    infos = p.checked.infos
    settings = {
        "system": {
            "name": p.checked.system.name,
            "source": str(o.system) if o.system else "built-in",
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
        "step": p.step,
        "stop_time": p.stop,
        "step_multiples": p.multiples,
        "start_values": {str(k): v for k, v in p.start_values.items()},
        "parameter_overrides": dict(o.overrides),
        "replaced_fmus": {k: str(v) for k, v in o.replace.items()},
        "events": [{"time": e.time, "set": str(e.target), "value": e.value} for e in p.events],
        "versions": versions(),
    }
    if p.master == "adaptive":
        settings.update(rtol=s.rtol, atol=s.atol)
    return settings


def execute(p: Prepared, instances: Instances | None = None) -> RunReport:
    """Run a prepared scenario and write its files; never raises for a failing FMU.

    `instances` hands out the slaves (default: new ones for this run, freed at its end).
    """
    out = Path(p.options.out_dir)
    name = p.scenario.name
    csv, json_path, png = out / f"{name}.csv", out / f"{name}.json", out / f"{name}.png"
    algorithm = (
        Adaptive(rtol=p.scenario.rtol, atol=p.scenario.atol)
        if p.master == "adaptive"
        else make_algorithm(p.master)
    )
    recorder = Recorder(csv)
    observers = [recorder]
    if p.options.progress is not None:
        observers.append(Progress(p.options.progress, 0.0, p.stop))
    execution = Execution(
        p.checked,
        algorithm,
        0.0,
        p.stop,
        p.step,
        p.start_values,
        p.multiples,
        observers,
        ScenarioManager(p.events),
        instances,
    )
    outcome = execution.run()
    columns = load_csv(csv)
    checks = []
    if outcome.complete:
        checks = [c.evaluate(columns["time"], columns[c.variable]) for c in p.scenario.checks]
    write_json(json_path, _settings(p, outcome.order), outcome, [c.as_dict() for c in checks])
    if p.options.plot and len(columns["time"]):
        from .plot import plot_run

        status = "" if outcome.complete else " (incomplete)"
        plot_run(columns, png, f"{name}: {p.scenario.description}{status}")
    else:
        png = None
    return RunReport(p, outcome, checks, csv, json_path, png, columns)


def run_scenario(scenario: Scenario, options: RunOptions, checked: CheckedSystem | None = None) -> RunReport:
    """prepare + execute."""
    return execute(prepare(scenario, options, checked))
