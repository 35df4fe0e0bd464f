"""The Python API: run a scenario and get its Result in memory, or step a Simulation yourself.

    import quadcosim
    r = quadcosim.run("hover-recovery", stop=2.0, start_values={"body.m": 0.6}, master="jacobi")
    r["body.phi"], r.time, r.units["body.phi"], r.checks, r.passed
    r.to_pandas(); r.plot(); r.save("out/")

Nothing is written unless asked. Names are those of the command line (`start_values` is its
`--set`, and fmpy's name), and a mistake names the keyword and its value,
`coupling='derivatives'` (docs/python-api.md).
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable
from pathlib import Path

from .orchestrator.errors import UserError
from .orchestrator.results.result import Result
from .orchestrator.runs import simulation
from .orchestrator.runs.prepare import Prepared, RunOptions
from .orchestrator.runs.prepare import load_system as _load_system
from .orchestrator.runs.run import execute as _execute
from .orchestrator.runs.scenario import Scenario
from .orchestrator.runs.scenario import load_scenario as _load_scenario
from .orchestrator.runs.single import prepare_run
from .orchestrator.systems.system import CheckedSystem, System
from .quadrotor import QUADROTOR


def scenarios() -> dict[str, str]:
    """The built-in scenarios.

    Returns:
        Name -> its one-line description, sorted by name.
    """
    return {name: load_scenario(name).description for name in QUADROTOR.scenarios()}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario, read and checked (names and types are checked against the FMUs when it runs).

    Parameters:
        name_or_path: a built-in scenario's name (`scenarios()`), or the path of a scenario file
            (docs/scenario-format.md).

    Returns:
        The Scenario, as `run` and `Simulation.from_scenario` take it.

    Raises:
        UserError: an unknown name, a missing file, or a mistake in it (naming file, line and key).
    """
    return _load_scenario(name_or_path, QUADROTOR)


def load_system(ssp: str | Path | None = None, replace: dict[str, str | Path] | None = None) -> CheckedSystem:
    """A system with its FMUs' modelDescriptions read and its wiring checked, no FMU instantiated.

    Parameters:
        ssp: an SSP 1.0 archive or a TOML system file (docs/system-format.md) (default: the
            quadrotor's system).
        replace: instance -> another FMU file for it (default: none).

    Returns:
        The CheckedSystem, as `Simulation` takes it.

    Raises:
        UserError: a missing or malformed file, or every problem of the wiring, one line each.
    """
    replacements = {k: Path(v) for k, v in (replace or {}).items()}
    options = RunOptions(system=Path(ssp) if ssp else None, replace=replacements)
    return _load_system(options, QUADROTOR)


def run(
    scenario: str | Path | Scenario | None = None,
    *,
    fmu: str | Path | None = None,
    stop: float | None = None,
    step: float | None = None,
    master: str | None = None,
    start_values: dict[str, object] | None = None,
    replace: dict[str, str | Path] | None = None,
    system: str | Path | None = None,
    multiples: dict[str, int] | None = None,
    record: tuple[str, ...] | list[str] = (),
    output_interval: float | None = None,
    real_time: float | None = None,
    coupling: str | None = None,
    feedthrough: str | None = None,
    estimate_error: bool = False,
    isolate: str | tuple[str, ...] | list[str] = (),
    inputs: str | Path | tuple[str | Path, ...] | list[str | Path] = (),
    progress: Callable[[float], None] | None = None,
    set: dict[str, object] | None = None,
    tolerance: float | None = None,
    min_step: float | None = None,
    max_step: float | None = None,
) -> Result:
    """Run a scenario, or one FMU alone, and return its Result in memory; nothing is written.

    Every keyword is an option of `quadcosim run` (docs/cli.md). A user mistake raises UserError
    before any FMU runs; an FMU that fails half-way gives an incomplete Result (`complete`
    False, `error` why), not an exception.

    Parameters:
        scenario: a built-in scenario's name (`scenarios()`), a scenario file (TOML,
            docs/scenario-format.md) or a loaded Scenario; or a system to run alone from its
            DefaultExperiment, an SSP archive or a TOML system file (as `system` without a
            scenario); None when `fmu` is given.
        fmu: run this FMU alone instead, with its DefaultExperiment's start, stop and step, as
            `fmpy.simulate_fmu` does (default: a scenario runs).
        stop: the stop time [s] (default: the scenario's `stop_time`).
        step: the communication step [s], the adaptive master's first one (default: the
            scenario's `step`).
        master: "gauss-seidel", "jacobi" or "adaptive" (default: the scenario's `master`).
        start_values: `instance.variable` -> value, SI units, as the scenario's [parameters]
            and over them; a preset (the quadrotor's `trim`) is computed for the body values
            given (the command line's `--set`, fmpy's `start_values`).
        replace: instance -> another FMU file for it, checked as the rest (default: none).
        system: a TOML system file (docs/system-format.md) or an SSP 1.0 archive to run on
            (default: the scenario's `system`, else the quadrotor's); without a scenario, it runs
            alone from its DefaultExperiment (a stop time it does not give must be `stop`).
        multiples: instance -> step multiple M, over the scenario's [step_multiples]: the
            instance steps every M-th communication step.
        record: glob patterns over `instance.variable` of the outputs kept (default: every
            output; the checks are judged at every step whatever is kept).
        output_interval: keep only the points every so many seconds [s] (default: every
            communication point).
        real_time: pace the run at this many simulated seconds per wall-clock second (default:
            as fast as it goes).
        coupling: "constant" (inputs held over each step) or "derivatives" (ramps where both
            ends can; Gauss-Seidel and Jacobi only; docs/orchestrator.md, couplings); default
            constant, or derivatives with a tolerance.
        feedthrough: how the Jacobi master treats an output that depends directly on an input:
            "lag" (read after its step, seen one step late, as libcosim and Ecos do) or
            "resolve" (read after its inputs are set at each communication point, before any
            step); Gauss-Seidel and adaptive always resolve, and refuse "lag" (default: the
            scenario's `feedthrough`, else lag; docs/orchestrator.md, two Jacobi semantics).
        estimate_error: also run at half the step, and give each output's estimated error [its
            unit] in `Result.error_estimate` (quadcosim/orchestrator/results/richardson.py).
        isolate: instances whose FMU runs in a process of its own, or "all": a crash there (a
            segfault, a bus error) ends the run incomplete, with what was computed, instead of
            ending Python (default: none, but a foreign FMU whose binary fails a load check).
        inputs: CSV input tables (a file or a list): time [s], then a column per input
            `instance.variable`, Reals interpolated between rows, other types as steps, after the
            scenario's `inputs` (docs/own-fmus.md, input tables; default: the scenario's).
        progress: called with the fraction of the run done, 0..1, about 200 times (default:
            none).
        set: deprecated, the old name of `start_values` (a DeprecationWarning; removed in the
            next release).
        tolerance: Gauss-Seidel or Jacobi choose each macro step so that every connection's
            scaled coupling defect stays within it, with ramps where both ends can
            (docs/orchestrator.md, step control; default: the scenario's `tolerance`, else a
            fixed step).
        min_step: the smallest step with a tolerance [s] (default: the scenario's, else a
            thousandth of `step`).
        max_step: the largest step with a tolerance [s] (default: the scenario's, else 10 `step`).

    Returns:
        The run's Result: its columns with units, its checks judged, its settings and stats.

    Raises:
        UserError: a mistake in what was given (name, file, value, wiring), before any FMU runs.
    """
    options = _options(
        stop=stop,
        step=step,
        master=master,
        start_values=start_values,
        replace=replace,
        system=system,
        multiples=multiples,
        record=record,
        output_interval=output_interval,
        real_time=real_time,
        coupling=coupling,
        feedthrough=feedthrough,
        estimate_error=estimate_error,
        isolate=isolate,
        inputs=inputs,
        progress=progress,
        set=set,
        tolerance=tolerance,
        min_step=min_step,
        max_step=max_step,
    )
    return _execute(_prepared(scenario, fmu, options))


def _options(
    *,
    stop=None,
    step=None,
    master=None,
    start_values=None,
    replace=None,
    system=None,
    multiples=None,
    record=(),
    output_interval=None,
    real_time=None,
    coupling=None,
    feedthrough=None,
    estimate_error=False,
    isolate=(),
    inputs=(),
    progress=None,
    set=None,
    tolerance=None,
    min_step=None,
    max_step=None,
) -> RunOptions:
    """The RunOptions of `run`'s keywords (those but `scenario` and `fmu`); called by the API's
    public functions directly, so that a DeprecationWarning points at their caller."""
    if set is not None:
        if start_values is not None:
            raise UserError("start_values= and set= both given: set= is the old name of start_values=", "set")
        warnings.warn("set= is deprecated: use start_values= (fmpy's name)", DeprecationWarning, stacklevel=3)
        start_values = set
    return RunOptions(
        step=step,
        stop=stop,
        master=master,
        system=Path(system) if system else None,
        replace={k: Path(v) for k, v in (replace or {}).items()},
        overrides=dict(start_values or {}),
        multiples=dict(multiples or {}),
        progress=progress,
        record=tuple(record),
        output_interval=output_interval,
        real_time=real_time,
        coupling=coupling,
        feedthrough=feedthrough,
        estimate_error=estimate_error,
        isolate=(isolate,) if isinstance(isolate, str) else tuple(isolate),
        inputs=(Path(inputs),) if isinstance(inputs, (str, Path)) else tuple(Path(i) for i in inputs),
        tolerance=tolerance,
        min_step=min_step,
        max_step=max_step,
    )


def _prepared(
    scenario: str | Path | Scenario | None, fmu: str | Path | None, options: RunOptions
) -> Prepared:
    """The prepared run of `run`'s scenario, of its `fmu` alone, or of its system alone."""
    return prepare_run(scenario, fmu, options, QUADROTOR)


class Simulation(simulation.Simulation):
    """A co-simulation stepped by hand (quadcosim/orchestrator/runs/simulation.py); default: the quadrotor."""

    library = QUADROTOR

    def __init__(self, system: CheckedSystem | System | str | Path | None = None, **options):
        """The quadrotor's system, unless `system` names another.

        Parameters:
            system: a CheckedSystem (`load_system()`), a System, or the path of a TOML system file
                (docs/system-format.md) or an SSP 1.0 archive (default: the quadrotor's system).
        """
        if system is None:
            system = QUADROTOR.default_system()
        super().__init__(system, **options)

    @classmethod
    def from_scenario(cls, scenario: str | Path | Scenario | None = None, **keywords) -> Simulation:
        """A scenario (or, with `fmu=`, one FMU alone) made ready to step by hand: its system,
        start values (trim included), master, step, stop time, step multiples and events. The
        scenario's checks are not judged (`quadcosim.run` does that).

        Parameters:
            scenario: a built-in scenario's name, a scenario file (TOML) or a loaded Scenario;
                None when `fmu` is given.
            keywords: those of `quadcosim.run` (fmu, stop [s], step [s], master, start_values,
                ...), but `estimate_error` (its second run, at half the step, is run's alone);
                `progress` is called as `advance` goes.

        Returns:
            The Simulation, initialised at the scenario's `start_time`.

        Raises:
            UserError: a mistake in the scenario or the keywords, before any FMU steps.
            TypeError: a keyword `quadcosim.run` does not take.
        """
        known = [name for name in inspect.signature(run).parameters if name != "scenario"]
        unknown = [name for name in keywords if name not in known]
        if unknown:
            raise TypeError(
                f"Simulation.from_scenario() got an unexpected keyword argument {unknown[0]!r} "
                f"(it takes those of quadcosim.run: {', '.join(known)})"
            )
        if keywords.get("estimate_error"):
            raise UserError(
                "Simulation.from_scenario: estimate_error=True compares the run with a second one at "
                "half its step, which only quadcosim.run makes",
                "estimate_error",
                True,
            )
        fmu = keywords.pop("fmu", None)
        return cls.from_prepared(_prepared(scenario, fmu, _options(**keywords)))
