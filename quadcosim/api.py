"""The Python API: run a scenario and get its Result in memory, or step a Simulation yourself.

    import quadcosim
    r = quadcosim.run("hover-recovery", stop=2.0, set={"body.m": 0.6}, master="jacobi")
    r["body.phi"], r.time, r.units["body.phi"], r.checks, r.passed
    r.to_pandas(); r.plot(); r.save("out/")

Nothing is written unless asked. Names are those of the command line, and a mistake names the
keyword and its value, `coupling='derivatives'` (docs/python-api.md).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path

from .orchestrator.errors import UserError
from .orchestrator.results.result import Result
from .orchestrator.runs import simulation
from .orchestrator.runs.prepare import Prepared, RunOptions, prepare
from .orchestrator.runs.prepare import load_system as _load_system
from .orchestrator.runs.run import execute as _execute
from .orchestrator.runs.scenario import Scenario
from .orchestrator.runs.scenario import load_scenario as _load_scenario
from .orchestrator.runs.single import fmu_run
from .orchestrator.systems.system import CheckedSystem, System, check_system
from .quadrotor import QUADROTOR


def scenarios() -> dict[str, str]:
    """The built-in scenarios: name -> description."""
    return {name: load_scenario(name).description for name in QUADROTOR.scenarios()}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario file (TOML) by path."""
    return _load_scenario(name_or_path, QUADROTOR)


def load_system(ssp: str | Path | None = None, replace: dict[str, str | Path] | None = None) -> CheckedSystem:
    """The quadrotor's system (or an SSP archive's), with instances replaced by other FMUs, checked."""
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
    set: dict[str, object] | None = None,
    replace: dict[str, str | Path] | None = None,
    system: str | Path | None = None,
    multiples: dict[str, int] | None = None,
    record: tuple[str, ...] | list[str] = (),
    output_interval: float | None = None,
    real_time: float | None = None,
    coupling: str = "constant",
    estimate_error: bool = False,
    progress: Callable[[float], None] | None = None,
) -> Result:
    """Run a scenario (a built-in name, a TOML file, or a loaded Scenario), or one `fmu` alone
    (with its DefaultExperiment, as `fmpy.simulate_fmu`), and return its Result.

    stop, step [s]: instead of the scenario's; master: "gauss-seidel", "jacobi" or "adaptive";
    set: `instance.variable` -> value, as the scenario's [parameters] (a trim is computed for
    them); replace: instance -> FMU file; system: a TOML system file or an SSP archive instead
    of the quadrotor's; multiples: instance -> step multiple; record: glob patterns of the
    outputs kept (default: all); output_interval [s]: keep only every so many seconds;
    real_time: pace the run at this many simulated seconds per second; coupling: "constant" or
    "derivatives" (inputs as ramps where both ends can; docs/orchestrator.md); estimate_error:
    also run at half the step and give each output's estimated error in `Result.error_estimate`
    (quadcosim/orchestrator/results/richardson.py); progress: called with
    the fraction done. A user mistake raises UserError before any FMU runs; a failing FMU gives
    an incomplete Result.
    """
    options = _options(
        stop=stop,
        step=step,
        master=master,
        set=set,
        replace=replace,
        system=system,
        multiples=multiples,
        record=record,
        output_interval=output_interval,
        real_time=real_time,
        coupling=coupling,
        estimate_error=estimate_error,
        progress=progress,
    )
    return _execute(_prepared(scenario, fmu, options))


def _options(
    *,
    stop=None,
    step=None,
    master=None,
    set=None,
    replace=None,
    system=None,
    multiples=None,
    record=(),
    output_interval=None,
    real_time=None,
    coupling="constant",
    estimate_error=False,
    progress=None,
) -> RunOptions:
    """The RunOptions of `run`'s keywords (those but `scenario` and `fmu`)."""
    return RunOptions(
        step=step,
        stop=stop,
        master=master,
        system=Path(system) if system else None,
        replace={k: Path(v) for k, v in (replace or {}).items()},
        overrides=dict(set or {}),
        multiples=dict(multiples or {}),
        progress=progress,
        record=tuple(record),
        output_interval=output_interval,
        real_time=real_time,
        coupling=coupling,
        estimate_error=estimate_error,
    )


def _prepared(
    scenario: str | Path | Scenario | None, fmu: str | Path | None, options: RunOptions
) -> Prepared:
    """The prepared run of `run`'s scenario, or of its `fmu` alone; UserError for neither."""
    if fmu is not None:
        if scenario is not None or options.system is not None or options.replace:
            raise UserError(
                "run(fmu=...): the FMU runs alone, without a scenario, system or replace", "fmu", fmu
            )
        one, scenario = fmu_run(fmu)
        return prepare(scenario, options, check_system(one))
    if scenario is None:
        raise UserError("run(): give a scenario, or fmu=FILE.fmu")
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return prepare(scenario, options, None, QUADROTOR)


class Simulation(simulation.Simulation):
    """A co-simulation stepped by hand (quadcosim/orchestrator/runs/simulation.py); default: the quadrotor."""

    library = QUADROTOR

    def __init__(self, system: CheckedSystem | System | str | Path | None = None, **options):
        if system is None:
            system = QUADROTOR.default_system()
        super().__init__(system, **options)

    @classmethod
    def from_scenario(cls, scenario: str | Path | Scenario | None = None, **keywords) -> Simulation:
        """A scenario (or, with `fmu=`, one FMU alone) made ready to step by hand: its system,
        start values (trim included), master, step, stop time, step multiples and events.
        `keywords` are those of `quadcosim.run` but `estimate_error` (its second run, at half the
        step, is run's alone); `progress` is called as `advance` goes. The scenario's checks are
        not judged (`quadcosim.run` does that)."""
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
