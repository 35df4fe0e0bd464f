"""Scenarios: TOML data files that say what to run and what to expect.

docs/scenario-format.md gives every key (type, unit, default, what it does) with an example that
tests/docs/test_format_pages.py runs, and holds the page to `TOP_KEYS`; in short:

    description = "one line"
    start_time = 0.0            # optional [s]
    stop_time = 10.0            # [s]
    step = 0.001                # communication step [s] (the first step of the adaptive master)
    master = "gauss-seidel"     # optional: gauss-seidel, jacobi or adaptive
    feedthrough = "resolve"     # optional: Jacobi's direct feedthrough, lag (default) or resolve
    rtol = 1e-4                 # optional: tolerances of the adaptive master
    atol = 1e-6
    tolerance = 1e-3            # optional: the step is chosen for it (gauss-seidel, jacobi)
    min_step = 1e-6             # optional: its step limits [s] (default step / 1000, 10 step)
    max_step = 0.1
    system = "system.toml"      # optional: the system it runs on (relative to this file)
    inputs = "table.csv"        # optional: input tables (a file or a list, relative to this file)
    trim = "hover"              # optional: a preset of the application's library (see below)
    [step_multiples]            # optional: instance = m, it steps every m-th step
    controller = 4
    [parameters]                # start and parameter values, SI units
    "body.z0" = 1.0
    [[events]]                  # at `time`, set inputs or tunable parameters
    time = 2.0
    set = { "controller.phi_ref" = 0.1 }
    [[checks]]                  # quadcosim/orchestrator/results/checks.py lists the kinds
    kind = "final"
    variable = "body.z"
    target = 1.0
    tolerance = 1e-6

A preset is a top-level key that the application's `Library` defines (quadcosim/orchestrator/runs/library.py);
its value names a choice that expands into start values when the run is prepared (the
quadrotor's `trim` sets the trim of a movement phase). [parameters] and the run's `set` override them.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from ..engine.algorithm import FEEDTHROUGHS, MASTERS
from ..errors import UserError
from ..results.checks import Check
from ..systems.system import Endpoint
from .library import NONE, Library, Preset

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TOP_KEYS = {
    "description",
    "system",
    "start_time",
    "stop_time",
    "step",
    "master",
    "feedthrough",
    "rtol",
    "atol",
    "tolerance",
    "min_step",
    "max_step",
    "step_multiples",
    "parameters",
    "events",
    "checks",
    "inputs",
}


@dataclass(frozen=True)
class Scenario:
    name: str
    path: Path
    description: str
    stop_time: float | None  # [s] None: none (a Simulation stepped as far as its user likes)
    step: float
    master: str = "gauss-seidel"
    rtol: float = 1e-4
    atol: float = 1e-6
    tolerance: float | None = None  # the step chosen for this scaled coupling defect (None: fixed)
    min_step: float | None = None  # [s] its step limits (None: algorithm.Tolerance's defaults)
    max_step: float | None = None
    presets: tuple[tuple[Preset, str], ...] = ()  # (preset, its chosen value), in file order
    system: Path | None = None  # its own system file (TOML or SSP), else the default
    parameters: dict[str, object] = field(default_factory=dict)  # "instance.variable" -> value
    events: tuple[tuple[float, dict[str, object]], ...] = ()
    checks: tuple[Check, ...] = ()
    step_multiples: dict[str, int] = field(default_factory=dict)
    start_time: float = 0.0  # [s]
    inputs: tuple[Path, ...] = ()  # its input tables (CSV, quadcosim/orchestrator/systems/inputs.py)
    feedthrough: str | None = None  # Jacobi's "lag" or "resolve" (engine/algorithm.py; None: lag)


def load_scenario(name_or_path: str | Path, library: Library = NONE) -> Scenario:
    """A built-in scenario of `library` by name, or a scenario file by path.

    The file may use the library's presets.

    Parameters:
        name_or_path: a built-in scenario's name, or a scenario file's path.
        library: the application's built-in scenarios and presets (default: none).

    Returns:
        The Scenario.

    Raises:
        UserError: naming file and line.
    """
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith(".toml") or path.is_file()):
        builtins = library.scenarios()
        if text not in builtins:
            raise UserError(
                f"unknown scenario {text!r}: `quadcosim scenarios` lists them, or give a .toml file"
            )
        path = builtins[text]
    if not path.is_file():
        raise UserError(f"{path}: no such scenario file")
    try:
        source = path.read_text(encoding="utf-8")
        table = tomllib.loads(source)
    except UnicodeDecodeError as error:
        raise UserError(f"{path}: not a TOML file: byte {error.start} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"{path}: {error}") from None
    return parse_scenario(table, path, source, library)


def _line(source: str, needle: str, occurrence: int = 0) -> int | None:
    count = 0
    for number, line in enumerate(source.splitlines(), start=1):
        if needle in line.split("#", 1)[0]:
            if count == occurrence:
                return number
            count += 1
    return None


def _where(path: Path, source: str, needle: str, occurrence: int = 0) -> str:
    line = _line(source, needle, occurrence)
    return f"{path}, line {line}" if line else str(path)


def _number(value, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserError(f"{where}: {value!r} is not a number")
    if not math.isfinite(value):  # stop_time = inf ran for ever, step = inf nowhere
        raise UserError(f"{where}: {value!r} is not finite")
    if positive and not value > 0:
        raise UserError(f"{where}: {value!r} must be > 0")
    return float(value)


def _values(table, where: str) -> dict[str, object]:
    if not isinstance(table, dict):
        raise UserError(f'{where}: expected a table of "instance.variable" = value')
    for name, value in table.items():
        Endpoint.parse(name, where)
        if isinstance(value, (dict, list)) or value is None:
            raise UserError(f"{where}: {name} = {value!r} is not a number, boolean or string")
    return dict(table)


def parse_scenario(table: dict, path: Path, source: str = "", library: Library = NONE) -> Scenario:
    """A Scenario from a parsed TOML table; the FMU-level checks of names and types come later.

    Parameters:
        table: the parsed TOML table.
        path: the file it came from, for messages.
        source: the file's text, to name lines in messages (default: none).
        library: the application's presets (default: none).

    Returns:
        The Scenario.

    Raises:
        UserError: a mistake in the table, naming file and line.
    """
    keys = TOP_KEYS | set(library.presets)
    for key in table:
        if key not in keys:
            raise UserError(
                f"{_where(path, source, key)}: unknown key {key!r} (keys: {', '.join(sorted(keys))})"
            )
    for key in ("description", "stop_time", "step"):
        if key not in table:
            raise UserError(f"{path}: missing {key}")
    if not isinstance(table["description"], str):
        raise UserError(f"{_where(path, source, 'description')}: description must be a string")
    stop = _number(table["stop_time"], f"{_where(path, source, 'stop_time')}: stop_time", positive=True)
    step = _number(table["step"], f"{_where(path, source, 'step')}: step", positive=True)
    start = _number(table.get("start_time", 0.0), f"{_where(path, source, 'start_time')}: start_time")
    if not start < stop:
        where = _where(path, source, "start_time")
        raise UserError(f"{where}: start_time {start:g} s is not before stop_time {stop:g} s")
    master = table.get("master", "gauss-seidel")
    if master not in MASTERS:
        raise UserError(
            f"{_where(path, source, 'master')}: master {master!r}: expected one of {', '.join(MASTERS)}"
        )
    feedthrough = table.get("feedthrough")
    if feedthrough is not None and feedthrough not in FEEDTHROUGHS:
        raise UserError(
            f"{_where(path, source, 'feedthrough')}: feedthrough {feedthrough!r}: expected one of "
            f"{', '.join(FEEDTHROUGHS)}"
        )
    rtol = _number(table.get("rtol", 1e-4), f"{_where(path, source, 'rtol')}: rtol", positive=True)
    atol = _number(table.get("atol", 1e-6), f"{_where(path, source, 'atol')}: atol", positive=True)
    control = {
        key: _number(table[key], f"{_where(path, source, key + ' =')}: {key}", positive=True)
        for key in ("tolerance", "min_step", "max_step")
        if key in table
    }
    presets = []
    for key, preset in library.presets.items():
        if key in table:
            choice = table[key]
            if not isinstance(choice, str) or choice not in preset.choices:
                what = f"expected {preset.description} " if preset.description else "expected one of "
                raise UserError(
                    f"{_where(path, source, key)}: {key} {choice!r}: {what}({', '.join(preset.choices)})"
                )
            presets.append((preset, choice))
    multiples = table.get("step_multiples", {})
    where = _where(path, source, "[step_multiples]")
    if not isinstance(multiples, dict) or not all(
        isinstance(m, int) and not isinstance(m, bool) and m >= 1 for m in multiples.values()
    ):
        raise UserError(f"{where}: step_multiples must map instance names to whole numbers >= 1")
    parameters = _values(table.get("parameters", {}), _where(path, source, "[parameters]"))
    events = []
    for k, event in enumerate(table.get("events", [])):
        where = _where(path, source, "[[events]]", k)
        if not isinstance(event, dict) or set(event) != {"time", "set"}:
            raise UserError(f'{where}: an event is time = T and set = {{ "instance.variable" = value }}')
        events.append((_number(event["time"], f"{where}: time"), _values(event["set"], where)))
        if not start <= events[-1][0] <= stop:
            raise UserError(f"{where}: event time {events[-1][0]:g} s is outside {start:g}..{stop:g} s")
    checks = []
    for k, check in enumerate(table.get("checks", [])):
        if not isinstance(check, dict):
            raise UserError(f"{path}: checks must be [[checks]] tables")
        checks.append(Check.parse(check, _where(path, source, "[[checks]]", k)))
    system = table.get("system")
    if system is not None:
        if not isinstance(system, str) or not system:
            where = _where(path, source, "system")
            raise UserError(f'{where}: system = "FILE.toml", "FILE.ssp" or "FILE.fmu"')
        system = (path.parent / system).resolve()
        if not system.is_file():
            raise UserError(f"{_where(path, source, 'system')}: system {system}: no such file")
    inputs = table.get("inputs", [])
    inputs = [inputs] if isinstance(inputs, str) else inputs
    where = _where(path, source, "inputs")
    if not isinstance(inputs, list) or not all(isinstance(i, str) and i for i in inputs):
        raise UserError(f'{where}: inputs = "FILE.csv" or a list of such files')
    inputs = [(path.parent / i).resolve() for i in inputs]
    for file in inputs:
        if not file.is_file():
            raise UserError(f"{where}: inputs {file}: no such file")
    return Scenario(
        name=path.stem,
        path=path,
        description=table["description"],
        stop_time=stop,
        step=step,
        master=master,
        rtol=rtol,
        atol=atol,
        **control,
        presets=tuple(presets),
        system=system,
        parameters=parameters,
        events=tuple(events),
        checks=tuple(checks),
        step_multiples=dict(multiples),
        start_time=start,
        inputs=tuple(inputs),
        feedthrough=feedthrough,
    )
