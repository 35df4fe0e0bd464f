"""Fault table, row "bad values at the FMU boundary" (docs/reliability.md).

For every input and parameter of the three pythonfmu FMUs and of the native propulsion FMU, read
from their modelDescription.xml: NaN, +inf and -inf for Reals, one below a declared minimum and
one above a declared maximum (phase 0 and 9, V_max -1), an unknown String. Then a step <= 0, a
communication point that does not match, and calls in the wrong FMI state. Each must give a
non-OK status with a message naming the variable and the value (fmi2Discard at the next doStep
of the pythonfmu FMUs, the most pythonfmu allows; fmi2Error from the call itself in the native
FMU), change nothing, and leave the instance working once the value is good. The orchestrator
reports such a failure in one line.
"""

from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from quadcosim.cli import main
from tests.support import faults
from tests.support.fmus_host import DISCARD, OK, Instance

NAN, INF = math.nan, math.inf
ERROR = 3


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return faults.all_fmus(tmp_path_factory.mktemp("native"))


def status(call) -> int:
    """The FMI status of a call through fmpy (which raises for anything worse than a warning)."""
    try:
        call()
    except FMICallException as error:
        return error.status
    return OK


def ranges(fmu: Instance) -> dict[str, tuple]:
    """name -> (min, max) as the modelDescription declares them (None when it does not)."""
    return {v.name: (v.min, v.max) for v in fmu.md.modelVariables}


def bad_values(v, declared: dict[str, tuple]) -> list:
    """Values the variable `v` (fmpy ScalarVariable) must refuse, `declared` giving its range."""
    low, high = declared.get(v.name, (None, None))
    if v.type == "Real":
        values = [NAN, INF, -INF]
        values += [float(low) - 1.0] if low is not None else []
        return values + ([float(high) + 1.0] if high is not None else [])
    if v.type == "Integer":
        assert low is not None and high is not None, f"{v.name}: an Integer input needs min and max"
        return [int(low) - 1, int(high) + 1]
    if v.type == "String":
        return ["no such choice"]
    return []  # Boolean: every fmi2Boolean is a valid value


def settable(fmu: Instance) -> list:
    return [v for v in fmu.md.modelVariables if v.causality in ("input", "parameter") and v.type != "Boolean"]


def named(fmu: Instance, name: str, value) -> bool:
    """True when a message of status Discard or worse names `name = value`, the value printed as
    pythonfmu prints it (repr) or as the native FMU does (%.17g, %d, "%s")."""
    texts = [text for level, _, text in fmu.messages if level >= DISCARD]
    if isinstance(value, float):
        forms = {repr(value), format(value, ".17g")}
    elif isinstance(value, str):
        forms = {repr(value), f'"{value}"'}
    else:
        forms = {str(value)}
    return any(f"{name} = {form}" in text for text in texts for form in forms)


def refusal(fmu: Instance, name: str, bad, native: bool, running: bool) -> str | None:
    """Set `name` to `bad` and check that it is refused; what is wrong, or None.

    native: the set itself returns fmi2Error and changes nothing (a good step follows).
    pythonfmu: the set returns OK (its only other status is Fatal, which frees the instance) and,
    when `running`, the next doStep returns fmi2Discard and changes nothing.
    """
    before, time = fmu.outputs(), fmu.time
    fmu.messages.clear()
    set_status = status(lambda: fmu.set(**{name: bad}))
    if set_status != (ERROR if native else OK):
        return f"the set returned status {set_status}"
    if running:
        step_status = fmu.step(1e-3)
        if step_status != (OK if native else DISCARD):
            return f"the next doStep returned status {step_status}"
        if not native and (fmu.outputs() != before or fmu.time != time):
            return "the discarded step changed the outputs"
    return None if named(fmu, name, bad) else f"no message names {name} = {bad!r}: {fmu.messages}"


@pytest.mark.slow
@pytest.mark.parametrize("model", [*faults.PYTHONFMU, "PropulsionNative"])
def test_every_input_and_parameter_refuses_nan_inf_and_out_of_range(fmus, model):
    """One instance per variable, reset (fmi2Reset) after each value."""
    native = model == "PropulsionNative"
    problems = []
    probe = Instance(fmus[model])
    variables = settable(probe)
    probe.fmu.freeInstance()
    # the native FMU declares no min/max: it takes those of its twin, Propulsion.fmu
    twin = Instance(fmus["Propulsion" if native else model])
    declared = ranges(twin)
    twin.fmu.freeInstance()
    assert len(variables) > 10
    for v in variables:
        fixed = v.causality == "parameter" and v.variability == "fixed"
        fmu = Instance(fmus[model])
        for bad in bad_values(v, declared):
            if fixed:  # settable only until the end of initialization
                fmu.fmu.setupExperiment(startTime=0.0)
                fmu.fmu.enterInitializationMode()
                problem = refusal(fmu, v.name, bad, native, running=False)
                fmu.fmu.exitInitializationMode()
                fmu.time = 0.0
                first = fmu.step(1e-3)
                if problem is None and first != (OK if native else DISCARD):
                    problem = f"the first doStep returned status {first}"
            else:
                fmu.initialize()
                assert fmu.step(1e-3) == OK
                good = fmu.get(v.name)[0]
                problem = refusal(fmu, v.name, bad, native, running=True)
                fmu.set(**{v.name: good})
                if problem is None and fmu.step(1e-3) != OK:
                    problem = "no good step once the value was good again"
            fmu.fmu.reset()
            if problem:
                problems.append(f"{v.name} = {bad!r}: {problem}")
        fmu.fmu.freeInstance()
    assert not problems, f"{model}:\n" + "\n".join(problems)


STEPS = {  # name: (step size, offset of the communication point from the FMU's time)
    "h = 0": (0.0, 0.0),
    "h < 0": (-1e-3, 0.0),
    "h = nan": (NAN, 0.0),
    "h = inf": (INF, 0.0),
    "point ahead": (1e-3, 0.5),
    "point behind": (1e-3, -1e-3),
}


@pytest.mark.parametrize("model", [*faults.PYTHONFMU, "PropulsionNative"])
@pytest.mark.parametrize("case", STEPS)
def test_a_bad_step_or_communication_point_is_refused(fmus, model, case):
    h, offset = STEPS[case]
    fmu = Instance(fmus[model])
    fmu.initialize()
    assert fmu.step(1e-3) == OK
    before, t = fmu.outputs(), fmu.time + offset
    fmu.messages.clear()
    assert fmu.step(h, t=t) == (ERROR if model == "PropulsionNative" else DISCARD)
    assert fmu.outputs() == before
    if offset:
        assert named(fmu, "currentCommunicationPoint", t), fmu.messages
    else:
        assert named(fmu, "communicationStepSize", h), fmu.messages
    assert fmu.step(1e-3) == OK  # at the FMU's own time: the host and the instance go on
    fmu.free()


def in_initialization_mode(fmu: Instance) -> None:
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()


def stepping(fmu: Instance) -> None:
    fmu.initialize()
    assert fmu.step(1e-3) == OK


def terminated(fmu: Instance) -> None:
    stepping(fmu)
    fmu.fmu.terminate()


def set_fixed_then_step(fmu: Instance) -> int:
    """Set a fixed parameter (to the value it has) after initialization; the status it brings."""
    name = next(v.name for v in settable(fmu) if v.variability == "fixed")
    set_status = status(lambda: fmu.set(**{name: fmu.get(name)[0]}))
    return set_status if set_status != OK else fmu.step(1e-3)


#: what: (bring the instance into a state, a call that state does not allow -> its status)
WRONG_STATE = {
    "doStep before initialization": (lambda fmu: fmu.fmu.setupExperiment(startTime=0.0), None),
    "doStep in initialization mode": (in_initialization_mode, None),
    "doStep after fmi2Terminate": (terminated, None),
    "a fixed parameter set while stepping": (stepping, set_fixed_then_step),
}


@pytest.mark.parametrize("model", [*faults.PYTHONFMU, "PropulsionNative"])
@pytest.mark.parametrize("what", WRONG_STATE)
def test_a_call_in_the_wrong_state_is_refused_with_a_message(fmus, model, what):
    prepare, call = WRONG_STATE[what]
    fmu = Instance(fmus[model])
    prepare(fmu)
    fmu.messages.clear()
    result = call(fmu) if call else fmu.step(1e-3)
    assert result == (ERROR if model == "PropulsionNative" else DISCARD)
    messages = [text for level, _, text in fmu.messages if level >= DISCARD]
    assert messages, fmu.messages
    fmu.fmu.freeInstance()


# ------------------------------------------------------------------ through the orchestrator
def refused_start(argv, capsys, tmp_path) -> str:
    """Run the CLI with a start value an FMU refuses: exit 2, its one error line, nothing written."""
    assert main([*argv, "--out", str(tmp_path), "--no-plot"]) == 2
    err = capsys.readouterr().err.splitlines()
    errors = [line for line in err if line.startswith("quadcosim: error:")]
    assert len(errors) == 1 and "Traceback" not in "\n".join(err), err
    assert not list(tmp_path.iterdir())  # the run did not start
    return errors[0]


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--set", "controller.phase_cmd=9"], ["controller.phase_cmd = 9", "phase_cmd = 9 refused"]),
        (["--set", "propulsion.V_max=-1"], ["propulsion.V_max = -1.0", "V_max = -1.0 refused"]),
        (["--set", "propulsion.phase1_model1=0"], ["propulsion.phase1_model1 = 0", "must be in 1..7"]),
    ],
)
def test_the_orchestrator_reports_a_refused_value_in_one_line(fmus, argv, fragments, capsys, tmp_path):
    line = refused_start(["run", "hover", "--stop", "0.01", *argv], capsys, tmp_path)
    assert all(f in line for f in [*fragments, "refuses it, so the run did not start"]), line


def test_the_orchestrator_reports_the_native_fmus_error_in_one_line(fmus, capsys, tmp_path):
    argv = ["run", "hover", "--stop", "0.01", "--replace", f"propulsion={fmus['PropulsionNative']}"]
    line = refused_start([*argv, "--set", "propulsion.V_max=-1"], capsys, tmp_path)
    assert "PropulsionNative.fmu (propulsion) refuses it" in line and "fmi2SetReal: V_max = -1" in line, line


def test_the_orchestrator_refuses_a_non_finite_value_before_any_fmu(capsys, tmp_path):
    assert main(["run", "hover", "--set", "body.m=nan", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    errors = [line for line in err if line.startswith("quadcosim: error:")]
    assert len(errors) == 1 and "body.m" in errors[0] and "not finite" in errors[0], err
    assert not list(tmp_path.iterdir())  # nothing ran


@pytest.mark.parametrize("step", ["0", "-0.001", "nan"])
def test_the_command_line_refuses_a_step_that_is_not_positive(step, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        main(["run", "hover", "--step", step, "--out", str(tmp_path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--step" in err[0] and step in err[0], err
