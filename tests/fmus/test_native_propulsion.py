"""The native C propulsion FMU (quadcosim/fmus/native): its build, its description, and its behaviour
through fmpy (and libcosimpy) against components.propulsion.Propulsion."""

from __future__ import annotations

import dataclasses
import math
import os
import random
import shutil
import struct
import subprocess
import zipfile
from ctypes import byref, c_size_t, create_string_buffer
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CoSimulation,
    fmi2DoStepStatus,
    fmi2FMUstate,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
    fmi2True,
    free,
)
from fmpy.validation import validate_fmu

from quadcosim.components.parameters import load_parameters
from quadcosim.components.propulsion import DEFAULT_HYSTERESIS, SWITCHING_RULES, Propulsion
from quadcosim.components.trim import phase_map
from quadcosim.fmus.native import build

PARAMS = load_parameters()
PHASE_MAP = phase_map(PARAMS)
ROTORS = range(1, 5)
ERROR = 3


@pytest.fixture(scope="session")
def fmu(tmp_path_factory) -> Path:
    return build.build_native(tmp_path_factory.mktemp("native"))


@pytest.fixture(scope="session")
def description(fmu):
    return fmpy.read_model_description(str(fmu))


@pytest.fixture(scope="session")
def unzipped(fmu, tmp_path_factory) -> str:
    return fmpy.extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp("unzipped")))


@pytest.fixture(scope="session")
def vr(description) -> dict[str, int]:
    return {v.name: v.valueReference for v in description.modelVariables}


def make_callbacks(messages: list) -> fmi2CallbackFunctions:
    """Callbacks whose logger appends (status, category, message) to `messages`.

    The message is a printf format; the FMU's only conversions are "%%", undone here (fmpy's
    logger proxy is process-wide, so it is not used).
    """
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: messages.append(
            (status, category.decode(), message.decode().replace("%%", "%"))))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


class Native:
    """One instance of the built FMU through fmpy's FMU2Slave, with its log messages."""

    def __init__(self, unzipped, description, vr, logging=True, guid=None):
        self.vr = vr
        self.messages: list[tuple[int, str, str]] = []
        self.slave = FMU2Slave(guid=guid or description.guid, unzipDirectory=unzipped,
                               modelIdentifier=description.coSimulation.modelIdentifier,
                               instanceName="propulsion")
        self.slave.instantiate(callbacks=make_callbacks(self.messages), loggingOn=logging)
        self.time = 0.0

    def set(self, **values):
        for name, value in values.items():
            if isinstance(value, str) or value is None:
                self.slave.setString([self.vr[name]], [value])
            elif isinstance(value, int):
                self.slave.setInteger([self.vr[name]], [value])
            else:
                self.slave.setReal([self.vr[name]], [value])

    def initialize(self, **values):
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(**values)
        self.slave.exitInitializationMode()

    def step(self, h, V=None, phase=None):
        if V is not None:
            self.slave.setReal([self.vr[f"V{i}"] for i in ROTORS], list(V))
        if phase is not None:
            self.slave.setInteger([self.vr["phase"]], [phase])
        self.slave.doStep(self.time, h)
        self.time += h
        return self.outputs()

    def outputs(self):
        w = self.slave.getReal([self.vr[f"w{i}"] for i in ROTORS])
        models = self.slave.getInteger([self.vr[f"model{i}"] for i in ROTORS])
        return tuple(w), tuple(models)

    def snapshot(self):
        """Every variable's value (allowed from initialization mode on)."""
        n_real = sum(1 for v in self.vr.values() if v < self.vr["phase"])
        reals = self.slave.getReal(list(range(n_real)))
        integers = self.slave.getInteger(list(range(n_real, self.vr["switching"])))
        return reals, integers, self.slave.getString([self.vr["switching"]])

    def errors(self):
        return [m for status, category, m in self.messages
                if status == ERROR and category == "logStatusError"]

    def free(self):
        self.slave.freeInstance()


@pytest.fixture
def native(unzipped, description, vr):
    instances = []

    def make(**kwargs) -> Native:
        instances.append(Native(unzipped, description, vr, **kwargs))
        return instances[-1]

    yield make
    for instance in instances:
        instance.free()


def schedule(seed: int, steps: int = 400):
    """Varied (V, phase, h): voltages around the trim, some clamped, and phase changes."""
    rng = random.Random(seed)
    phases = [8] * 100 + [3] * 100 + [7] * 100 + [1] * (steps - 300)
    rows = []
    for k in range(steps):
        V = [rng.uniform(5.6, 6.9) for _ in ROTORS]
        if k % 37 == 5:
            V[k % 4] = -2.5  # clamped to 0
        if k % 41 == 7:
            V[(k + 1) % 4] = 15.0  # clamped to V_max
        rows.append((tuple(V), phases[k], rng.choice((0.0005, 0.001, 0.0025, 0.01))))
    return rows


def reference_run(switching, w0, rows, V_max=PARAMS.V_max):
    propulsion = Propulsion(PARAMS, PHASE_MAP, switching, DEFAULT_HYSTERESIS)
    w = tuple(w0)
    models = propulsion.initial_models(w, rows[0][1])
    out = []
    for V, phase, h in rows:
        models, K, a = propulsion.select(w, phase, models)
        w = propulsion.advance(w, V, K, a, h, V_max)
        out.append((w, tuple(models)))
    return out


# ------------------------------------------------------------------------------- the build


def test_fmu_validates(fmu):
    assert validate_fmu(str(fmu)) == []


@pytest.mark.peers
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("fmutool") is None, reason="fmutool not installed")
def test_fmutool_check_passes(fmu):
    result = subprocess.run(["fmutool", "-input", str(fmu), "-check"], capture_output=True, text=True)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "compliant with FMI-2.0" in log and "No semantic error" in log, log
    assert "ERROR" not in log, log


def test_archive_holds_binary_sources_and_documentation(fmu, description):
    with zipfile.ZipFile(fmu) as archive:
        names = set(archive.namelist())
        page = archive.read("documentation/index.html").decode()
        header = archive.read("sources/model.h").decode()
    assert {"modelDescription.xml", "binaries/linux64/PropulsionNative.so", "sources/propulsion.c",
            "sources/core.c", "sources/fmi2.c", "sources/fmu.h", "sources/model.h",
            "documentation/index.html"} <= names
    for v in description.modelVariables:
        assert f"<td>{v.name}</td>" in page
        if v.unit:
            assert f"<td>{v.unit}</td>" in page
    assert f'#define MODEL_GUID "{description.guid}"' in header  # the GUID the C code checks


def test_description_declares_the_contract(description):
    variables = {v.name: v for v in description.modelVariables}
    expected = (
        [f"V{i}" for i in ROTORS] + [f"w{i}" for i in ROTORS] + [f"w{i}_0" for i in ROTORS]
        + ["V_max", "hysteresis"] + [f"{p}{m}" for p in ("speed", "K", "a") for m in range(1, 8)]
        + ["phase"] + [f"model{i}" for i in ROTORS]
        + [f"phase{p}_model{i}" for p in range(1, 9) for i in ROTORS] + ["switching"])
    assert sorted(variables) == sorted(expected)
    for name in expected:
        v = variables[name]
        assert v.description
    for i in ROTORS:
        V = variables[f"V{i}"]
        assert (V.causality, V.unit, V.start) == ("input", "V", "0.0")
        assert (variables[f"w{i}"].causality, variables[f"w{i}"].unit, variables[f"w{i}"].initial) == (
            "output", "rad/s", "calculated")
        assert (variables[f"model{i}"].type, variables[f"model{i}"].variability) == ("Integer", "discrete")
        assert (variables[f"w{i}_0"].variability, float(variables[f"w{i}_0"].start)) == ("fixed", 0.0)
    for m, model in enumerate(PARAMS.models, start=1):
        assert float(variables[f"speed{m}"].start) == model.speed  # Table 4, rad/s
        assert float(variables[f"K{m}"].start) == model.K
        assert float(variables[f"a{m}"].start) == model.a
        assert (variables[f"K{m}"].unit, variables[f"a{m}"].unit) == ("rad/(s2.V)", "1/s")
    for p in range(1, 9):
        for i in ROTORS:
            assert int(variables[f"phase{p}_model{i}"].start) == PHASE_MAP[p - 1][i - 1]
    phase = variables["phase"]
    assert (phase.type, phase.causality, phase.variability) == ("Integer", "input", "discrete")
    assert phase.start == "8"
    assert (variables["V_max"].variability, float(variables["V_max"].start)) == ("tunable", 12.0)
    assert float(variables["hysteresis"].start) == DEFAULT_HYSTERESIS == 0.1
    assert (variables["switching"].type, variables["switching"].start) == ("String", "phase")

    units = {unit.name: unit.baseUnit for unit in description.unitDefinitions}
    assert (units["V"].kg, units["V"].m, units["V"].s, units["V"].A) == (1, 2, -3, -1)
    assert (units["rad/s"].rad, units["rad/s"].s) == (1, -1)
    assert (units["rad/(s2.V)"].kg, units["rad/(s2.V)"].m, units["rad/(s2.V)"].s,
            units["rad/(s2.V)"].A, units["rad/(s2.V)"].rad) == (-1, -2, 1, 1, 1)

    assert sorted(u.variable.name for u in description.outputs) == sorted(
        [f"w{i}" for i in ROTORS] + [f"model{i}" for i in ROTORS])
    assert all(u.dependencies == [] for u in description.outputs)  # no direct feedthrough
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in description.initialUnknowns}
    assert initial["w2"] == {"w2_0"}
    assert {"phase", "switching", "w3_0", "speed1", "phase5_model3"} <= initial["model3"]

    cs = description.coSimulation
    assert (cs.canGetAndSetFMUstate, cs.canSerializeFMUstate, cs.canHandleVariableCommunicationStepSize) == (
        True, True, True)
    assert description.generationTool and description.author and description.license and description.version
    assert description.defaultExperiment.stepSize is not None


@pytest.mark.slow
def test_guid_is_stable_and_follows_the_sources(fmu, description, tmp_path):
    again = build.build_native(tmp_path)
    assert fmpy.read_model_description(str(again)).guid == description.guid
    model = build.MODELS["PropulsionNative"]
    table = build.variables(PARAMS, model)
    assert build.fmu_guid(model, table) == description.guid
    edited = tmp_path / model.c_source.name
    edited.write_text(model.c_source.read_text() + "\n")
    assert build.fmu_guid(dataclasses.replace(model, c_source=edited), table) != description.guid
    changed = build.variables(PARAMS.replace(V_max=11.0), model)
    assert build.fmu_guid(model, changed) != description.guid


@pytest.mark.slow
def test_build_is_skipped_when_up_to_date_and_redone_when_stale(tmp_path):
    fmu = build.build_native(tmp_path)
    built = fmu.stat().st_mtime_ns
    assert build.build_native(tmp_path) == fmu and fmu.stat().st_mtime_ns == built
    stale = 1_000_000_000  # 1970: older than every source
    os.utime(fmu, ns=(stale, stale))
    build.build_native(tmp_path)
    assert fmu.stat().st_mtime_ns > stale


def test_missing_compiler_is_one_line_naming_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(build.NativeBuildError, match="no-such-cc") as caught:
        build.build_native(tmp_path)
    assert "\n" not in str(caught.value)
    assert build.main(["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no-such-cc" in err
    assert not (tmp_path / "PropulsionNative.fmu").exists()
    monkeypatch.setenv("CC", "false")  # a compiler that fails
    with pytest.raises(build.NativeBuildError, match="false could not compile .*propulsion.c: exit status 1"):
        build.build_native(tmp_path)


# ------------------------------------------------------------------------------- behaviour


@pytest.mark.parametrize("switching", SWITCHING_RULES)
def test_matches_python_propulsion_step_by_step(native, switching):
    w0 = (190.0, 199.0, 205.0, 230.0)
    rows = schedule(seed=len(switching))
    expected = reference_run(switching, w0, rows)
    fmu = native()
    fmu.initialize(switching=switching, phase=rows[0][1], **{f"w{i}_0": w0[i - 1] for i in ROTORS})
    worst = 0.0
    for (V, phase, h), (w_ref, models_ref) in zip(rows, expected):
        w, models = fmu.step(h, V, phase)
        worst = max(worst, max(abs(a - b) for a, b in zip(w, w_ref)))
        assert models == models_ref
    assert worst <= 1e-12
    # the sequence exercises what it should: model changes, and (speed rule) several models
    used = {m for _, models in expected for m in models}
    assert len(used) >= 2
    assert any(min(V) < 0 for V, _, _ in rows) and any(max(V) > PARAMS.V_max for V, _, _ in rows)


@pytest.mark.slow
def test_matches_the_pythonfmu_twin(native, description, tmp_path):
    from quadcosim.fmus.build import build as build_python_fmus

    twin_fmu = build_python_fmus(tmp_path)["Propulsion"]
    twin_description = fmpy.read_model_description(str(twin_fmu))
    ours = {v.name: (v.type, v.causality, v.variability, v.initial, v.unit, v.start)
            for v in description.modelVariables}
    assert {v.name: (v.type, v.causality, v.variability, v.initial, v.unit, v.start)
            for v in twin_description.modelVariables} == ours
    unzipped_twin = fmpy.extract(str(twin_fmu), unzipdir=str(tmp_path / "twin"))
    twin_vr = {v.name: v.valueReference for v in twin_description.modelVariables}
    rows = schedule(seed=3, steps=150)
    for switching in SWITCHING_RULES:
        start = dict(switching=switching, phase=rows[0][1], w1_0=190.0, w2_0=205.0)
        fmu, twin = native(), Native(unzipped_twin, twin_description, twin_vr)
        try:
            for instance in (fmu, twin):
                instance.initialize(**start)
            for V, phase, h in rows:
                (w, models), (w_twin, models_twin) = fmu.step(h, V, phase), twin.step(h, V, phase)
                assert models == models_twin
                assert max(abs(x - y) for x, y in zip(w, w_twin)) <= 1e-12
        finally:
            twin.free()


def test_tunable_V_max_and_outputs_before_the_first_step(native):
    fmu = native()
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    speeds = [m.speed for m in PARAMS.models]
    tie = 0.5 * (speeds[1] + speeds[2])
    assert abs(speeds[1] - tie) == abs(speeds[2] - tie)  # exactly halfway: the first model wins
    fmu.set(w1_0=150.0, w2_0=210.0, w3_0=tie, switching="speed")
    w, models = fmu.outputs()
    assert w == (150.0, 210.0, tie, 0.0)
    assert models == (1, 7, 2, 1)
    fmu.slave.exitInitializationMode()
    rows = [((11.0,) * 4, 8, 0.01)] * 20
    fmu.set(V_max=9.0)
    for (V, phase, h), (w_ref, models_ref) in zip(rows, reference_run("speed", w, rows, V_max=9.0)):
        assert fmu.step(h, V, phase) == (w_ref, models_ref)


def test_time_follows_the_host(native):
    fmu = native()
    fmu.initialize()
    fmu.step(0.1, (6.0,) * 4)
    fmu.step(0.2, (6.0,) * 4)
    assert fmu.slave.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.3, abs=1e-15)
    assert fmu.slave.getBooleanStatus(fmi2Terminated) is False
    with pytest.raises(FMICallException) as caught:
        fmu.slave.getStatus(fmi2DoStepStatus)
    assert caught.value.status == 2  # fmi2Discard
    assert any(category == "logStatusDiscard" for _, category, _ in fmu.messages)


# ------------------------------------------------------------------------------- bad calls

NAN, INF = math.nan, math.inf


def rejected(fmu: Native, call, fragment: str) -> None:
    """`call` fails with fmi2Error, logs `fragment`, and leaves every value as it was."""
    before = fmu.snapshot()
    fmu.messages.clear()
    with pytest.raises(FMICallException) as caught:
        call()
    assert caught.value.status == ERROR
    assert any(fragment in message for message in fmu.errors()), (fragment, fmu.messages)
    assert repr(fmu.snapshot()) == repr(before)


def steps_like_the_reference(fmu: Native, switching="phase") -> None:
    """After rejected calls, the instance steps on from where it was, like Propulsion would."""
    w, models = fmu.outputs()
    phase = fmu.slave.getInteger([fmu.vr["phase"]])[0]
    propulsion = Propulsion(PARAMS, PHASE_MAP, switching)
    V = (6.5, 5.9, 6.1, 7.0)
    new_models, K, a = propulsion.select(w, phase, models)
    assert fmu.step(0.01, V) == (propulsion.advance(w, V, K, a, 0.01), tuple(new_models))


STEP_MODE_REJECTIONS = {
    "V1 nan": (lambda f: f.set(V1=NAN), "V1 = nan: must be finite"),
    "V3 -inf": (lambda f: f.set(V3=-INF), "V3 = -inf: must be finite"),
    "V_max negative": (lambda f: f.set(V_max=-1.0), "V_max = -1: must be >= 0"),
    "V_max nan": (lambda f: f.set(V_max=NAN), "V_max = nan"),
    "phase 0": (lambda f: f.set(phase=0), "phase = 0: must be in 1..8"),
    "phase 9": (lambda f: f.set(phase=9), "phase = 9"),
    "one bad value of two": (lambda f: f.slave.setReal([f.vr["V1"], f.vr["V2"]], [7.5, NAN]), "V2 = nan"),
    "fixed parameter": (lambda f: f.set(K1=600.0), "K1 is a fixed parameter and cannot be set after init"),
    "fixed string": (lambda f: f.set(switching="speed"), "switching is a fixed parameter"),
    "output": (lambda f: f.set(w1=5.0), "w1 is an output and cannot be set"),
    "unknown reference set": (lambda f: f.slave.setReal([999], [1.0]), "unknown value reference 999"),
    "unknown reference get": (lambda f: f.slave.getReal([999]), "unknown value reference 999"),
    "wrong type": (lambda f: f.slave.setReal([f.vr["phase"]], [1.0]),
                   "phase (value reference 35) is not a Real"),
    "step 0": (lambda f: f.slave.doStep(f.time, 0.0), "communicationStepSize = 0 s must be > 0"),
    "step negative": (lambda f: f.slave.doStep(f.time, -0.001), "communicationStepSize = -0.001 s"),
    "step nan": (lambda f: f.slave.doStep(f.time, NAN), "communicationStepSize = nan"),
    "wrong time": (lambda f: f.slave.doStep(f.time + 0.5, 0.01), "does not match the FMU's time"),
    "setup again": (lambda f: f.slave.setupExperiment(startTime=0.0),
                    "fmi2SetupExperiment: not allowed in state StepComplete (only in Instantiated)"),
    "init again": (lambda f: f.slave.enterInitializationMode(), "not allowed in state StepComplete"),
    "unknown log category": (lambda f: f.slave.setDebugLogging(True, ["logEverything"]),
                             'unknown log category "logEverything" (known: logEvents, logStatusDiscard, '
                             'logStatusError, logAll)'),
    "cancel": (lambda f: f.slave.cancelStep(), "fmi2CancelStep"),
}


@pytest.mark.parametrize("case", STEP_MODE_REJECTIONS)
def test_bad_call_while_stepping_is_rejected_and_harmless(native, case):
    call, fragment = STEP_MODE_REJECTIONS[case]
    fmu = native()
    fmu.initialize()
    for _ in range(5):
        fmu.step(0.01, (6.0, 6.2, 5.8, 6.4))
    rejected(fmu, lambda: call(fmu), fragment)
    steps_like_the_reference(fmu)


INIT_MODE_REJECTIONS = {
    "K3 zero": (dict(K3=0.0), "K3 = 0: must be > 0"),
    "a2 negative": (dict(a2=-1.0), "a2 = -1: must be > 0"),
    "speed1 nan": (dict(speed1=NAN), "speed1 = nan"),
    "hysteresis negative": (dict(hysteresis=-0.1), "hysteresis = -0.10000000000000001: must be >= 0"),
    "w1_0 nan": (dict(w1_0=NAN), "w1_0 = nan"),
    "w2_0 negative": (dict(w2_0=-5.0), "w2_0 = -5: must be >= 0"),
    "map model 8": (dict(phase3_model2=8), "phase3_model2 = 8: must be in 1..7"),
    "map model 0": (dict(phase1_model1=0), "phase1_model1 = 0"),
    "switching unknown": (dict(switching="fastest"),
                          'switching = "fastest": must be one of phase, speed, interpolated'),
    "switching NULL": (dict(switching=None), 'switching = "NULL"'),
    "percent kept": (dict(switching="100%s%d"), 'switching = "100%s%d"'),
}


@pytest.mark.parametrize("case", INIT_MODE_REJECTIONS)
def test_bad_parameter_is_rejected_and_harmless(native, case):
    values, fragment = INIT_MODE_REJECTIONS[case]
    fmu = native()
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    rejected(fmu, lambda: fmu.set(**values), fragment)
    fmu.slave.exitInitializationMode()
    steps_like_the_reference(fmu)


def test_unordered_speeds_are_refused_at_the_end_of_initialization(native):
    fmu = native()
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    fmu.set(speed3=100.0)
    rejected(fmu, fmu.slave.exitInitializationMode, "speed3 = 100 rad/s must be greater than speed2")
    fmu.set(speed3=PARAMS.models[2].speed)
    fmu.slave.exitInitializationMode()
    steps_like_the_reference(fmu)


def test_calls_before_initialization_are_refused(native):
    fmu = native()
    for call, fragment in (
        (lambda: fmu.slave.doStep(0.0, 0.01),
         "fmi2DoStep: not allowed in state Instantiated (only in StepComplete)"),
        (lambda: fmu.slave.getReal([0]), "fmi2GetReal: not allowed in state Instantiated"),
        (fmu.slave.terminate, "fmi2Terminate: not allowed in state Instantiated"),
        (fmu.slave.exitInitializationMode, "not allowed in state Instantiated"),
        (lambda: fmu.slave.setupExperiment(startTime=0.0, stopTime=-1.0),
         "stopTime = -1 s must be finite and >="),
    ):
        with pytest.raises(FMICallException):
            call()
        assert any(fragment in m for m in fmu.errors()), (fragment, fmu.messages)
    fmu.initialize()
    steps_like_the_reference(fmu)


def test_steps_past_the_stop_time_are_refused(native):
    fmu = native()
    fmu.slave.setupExperiment(startTime=0.0, stopTime=0.02)
    fmu.slave.enterInitializationMode()
    fmu.slave.exitInitializationMode()
    fmu.step(0.01, (6.0,) * 4)
    rejected(fmu, lambda: fmu.slave.doStep(fmu.time, 0.05), "ends after stopTime = 0.02")
    fmu.step(0.01)


def test_wrong_guid_or_type_is_refused_with_a_message(unzipped, description, vr):
    with pytest.raises(Exception, match="Failed to instantiate"):
        Native(unzipped, description, vr, guid="{00000000-0000-0000-0000-000000000000}")
    slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, modelIdentifier="PropulsionNative")
    messages = []
    callbacks = make_callbacks(messages)
    component = slave.fmi2Instantiate(b"x", 0, description.guid.encode(), b"", byref(callbacks), 0, fmi2True)
    assert component is None  # fmi2ModelExchange
    assert any("co-simulation only" in m for _, _, m in messages)
    component = slave.fmi2Instantiate(b"x", fmi2CoSimulation, b"{nope}", b"", byref(callbacks), 0, fmi2True)
    assert component is None
    assert any("fmuGUID = {nope} does not match" in m for _, _, m in messages)
    slave.freeLibrary()


# --------------------------------------------------------------------------------- logging


def test_logging_honours_logging_on_and_categories(native):
    fmu = native(logging=False)
    fmu.initialize(switching="speed", w1_0=190.0)
    with pytest.raises(FMICallException):
        fmu.set(V1=NAN)
    assert fmu.messages == []
    fmu.slave.setDebugLogging(True, ["logStatusError"])
    with pytest.raises(FMICallException):
        fmu.set(V1=NAN)
    for _ in range(30):
        fmu.step(0.01, (6.8,) * 4)  # rotor 1 speeds up through the models
    assert [c for _, c, _ in fmu.messages] == ["logStatusError"]
    fmu.slave.setDebugLogging(True, ["logAll"])
    for _ in range(30):
        fmu.step(0.01, (5.8,) * 4)  # and slows down through them again
    switches = [m for _, c, m in fmu.messages if c == "logEvents"]
    assert switches and all("rotor" in m and "switches from model" in m for m in switches)
    fmu.slave.setDebugLogging(False, [])
    fmu.messages.clear()
    with pytest.raises(FMICallException):
        fmu.set(V1=NAN)
    assert fmu.messages == []


# ------------------------------------------------------------------------------- FMU state


def test_state_get_set_serialize_reproduce_bit_for_bit(native):
    rows = schedule(seed=7, steps=120)
    fmu = native()
    fmu.initialize(switching="speed", w1_0=195.0, w2_0=230.0)
    for V, phase, h in rows[:60]:
        fmu.step(h, V, phase)
    time = fmu.time
    state = fmu.slave.getFMUstate()
    first = [fmu.step(h, V, phase) for V, phase, h in rows[60:]]
    fmu.slave.setFMUstate(state)
    fmu.time = time
    assert [fmu.step(h, V, phase) for V, phase, h in rows[60:]] == first

    serialized = fmu.slave.serializeFMUstate(state)
    copy = fmu.slave.deSerializeFMUstate(serialized)
    assert fmu.slave.serializeFMUstate(copy) == serialized
    other = native()
    other.initialize()
    restored = other.slave.deSerializeFMUstate(serialized)
    other.slave.setFMUstate(restored)
    other.time = time
    assert [other.step(h, V, phase) for V, phase, h in rows[60:]] == first
    for handle in (state, copy):
        fmu.slave.freeFMUstate(handle)
    other.slave.freeFMUstate(restored)


def test_bad_serialized_states_are_refused(native):
    fmu = native()
    fmu.initialize()
    fmu.step(0.01, (6.123456789, 6.0, 6.0, 6.0))
    state = fmu.slave.getFMUstate()
    good = fmu.slave.serializeFMUstate(state)
    fmu.slave.freeFMUstate(state)
    value = struct.pack("=d", 6.123456789)
    assert good.count(value) == 1
    for data, fragment in (
        (good[:-1], "size = "),
        (b"x" + good[1:], "not a state of this FMU"),
        (good.replace(value, struct.pack("=d", NAN)), "V1 = nan"),
    ):
        fmu.messages.clear()
        with pytest.raises(FMICallException):
            fmu.slave.deSerializeFMUstate(data)
        assert any(fragment in m for m in fmu.errors()), (fragment, fmu.messages)
    steps_like_the_reference(fmu)


def test_reset_returns_to_the_start_values(native):
    fresh = native()
    fresh.slave.enterInitializationMode()
    start = fresh.snapshot()
    fmu = native()
    fmu.initialize(w1_0=100.0, switching="interpolated", phase=3)
    for _ in range(10):
        fmu.step(0.01, (7.0,) * 4)
    fmu.slave.reset()
    fmu.time = 0.0
    fmu.slave.enterInitializationMode()
    assert fmu.snapshot() == start
    fmu.slave.exitInitializationMode()
    steps_like_the_reference(fmu)


# ---------------------------------------------------------------------------------- memory


def rss_kib() -> int:
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))


def test_memory_is_flat_over_10000_instances(unzipped, description):
    slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, modelIdentifier="PropulsionNative")
    callbacks = make_callbacks([])
    guid = description.guid.encode()
    size = c_size_t()

    def cycle():
        c = slave.fmi2Instantiate(b"leak", fmi2CoSimulation, guid, b"", byref(callbacks), 0, 0)
        slave.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        slave.fmi2EnterInitializationMode(c)
        slave.fmi2ExitInitializationMode(c)
        slave.fmi2DoStep(c, 0.0, 0.01, fmi2True)
        state = fmi2FMUstate()
        slave.fmi2GetFMUstate(c, byref(state))
        slave.fmi2SerializedFMUstateSize(c, state, byref(size))
        buffer = create_string_buffer(size.value)
        slave.fmi2SerializeFMUstate(c, state, buffer, size)
        copy = fmi2FMUstate()
        slave.fmi2DeSerializeFMUstate(c, buffer, size, byref(copy))
        slave.fmi2FreeFMUstate(c, byref(state))
        slave.fmi2FreeFMUstate(c, byref(copy))
        slave.fmi2FreeInstance(c)

    for _ in range(1000):  # warm up: allocator pools, ctypes caches
        cycle()
    before = rss_kib()
    for _ in range(10_000):
        cycle()
    grown = rss_kib() - before
    slave.freeLibrary()
    # A leaked instance (~0.7 kB) or state (~0.5 kB) per cycle would add > 5 MB.
    assert grown < 512, f"RSS grew by {grown} KiB over 10,000 cycles"


# ------------------------------------------------------------------------ a second FMI host


@pytest.mark.peers
def test_runs_in_libcosimpy_like_the_reference(fmu, vr):
    CosimExecution = pytest.importorskip("libcosimpy.CosimExecution").CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms, in ns
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="propulsion"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    V = (6.0, 6.5, 12.5, -1.0)
    for i in ROTORS:
        assert execution.real_initial_value(index, vr[f"V{i}"], V[i - 1])
        assert execution.real_initial_value(index, vr[f"w{i}_0"], 195.0)
    assert execution.string_initial_value(index, vr["switching"], "speed")
    assert execution.simulate_until(target_time=200_000_000)  # 0.2 s
    w = observer.last_real_values(index, [vr[f"w{i}"] for i in ROTORS])
    models = observer.last_integer_values(index, [vr[f"model{i}"] for i in ROTORS])
    w_ref, models_ref = reference_run("speed", (195.0,) * 4, [(V, 8, 0.001)] * 200)[-1]
    assert max(abs(a - b) for a, b in zip(w, w_ref)) <= 1e-12  # h comes from ns: off by an ulp
    assert tuple(models) == models_ref



# ---------------------------------------------------------- input ramps and output derivatives

V_VRS = [f"V{i}" for i in ROTORS]
W_VRS = [f"w{i}" for i in ROTORS]


def set_rates(fmu: Native, dV) -> None:
    fmu.slave.setRealInputDerivatives([fmu.vr[n] for n in V_VRS], [1] * 4, list(dV))


def output_rates(fmu: Native):
    return tuple(fmu.slave.getRealOutputDerivatives([fmu.vr[n] for n in W_VRS], [1] * 4))


def ramp_schedule(seed: int, steps: int = 300):
    """(V, dV, phase, h): ramps around the trim, some crossing 0 or V_max within their step."""
    rng = random.Random(seed)
    rows = []
    for k, (V, phase, h) in enumerate(schedule(seed, steps)):
        dV = [rng.uniform(-60.0, 60.0) for _ in ROTORS]
        if k % 13 == 3:
            dV[k % 4] = -V[k % 4] / (0.4 * h)  # down through 0 at 40 % of the step
        if k % 17 == 4:
            dV[(k + 2) % 4] = (PARAMS.V_max - V[(k + 2) % 4]) / (0.7 * h)  # up through V_max
        if k % 19 == 8:
            V = (*V[:3], 14.0)
            dV[3] = -16.0 / h  # from above V_max to below 0 in one step
        if k % 29 == 6:
            dV = [0.0] * 4  # a constant step between ramps
        rows.append((V, tuple(dV), phase, h))
    return rows


def test_description_offers_input_interpolation_and_output_derivatives(description):
    cs = description.coSimulation
    assert cs.canInterpolateInputs is True and cs.maxOutputDerivativeOrder == 1


@pytest.mark.parametrize("switching", SWITCHING_RULES)
def test_ramps_and_rates_match_components_value_for_value(native, switching):
    """Every step under ramps, and every output derivative, is components' double exactly."""
    rows = ramp_schedule(seed=3 + len(switching))
    w0 = (190.0, 199.0, 205.0, 230.0)
    propulsion = Propulsion(PARAMS, PHASE_MAP, switching, DEFAULT_HYSTERESIS)
    fmu = native()
    fmu.initialize(switching=switching, phase=rows[0][2], **{f"w{i}_0": w0[i - 1] for i in ROTORS})
    w, models = w0, propulsion.initial_models(w0, rows[0][2])
    crossings = 0
    for V, dV, phase, h in rows:
        fmu.set(phase=phase, **dict(zip(V_VRS, V)))
        set_rates(fmu, dV)
        next_models, K, a = propulsion.select(w, phase, models)
        assert output_rates(fmu) == propulsion.rates(w, V, K, a)  # the rate the step starts with
        w, models = propulsion.advance(w, V, K, a, h, dV=dV), tuple(next_models)
        assert fmu.step(h) == (w, models)
        inside = [i for i in range(4) if 0.0 < V[i] < PARAMS.V_max]
        crossings += sum(not 0.0 < V[i] + dV[i] * h < PARAMS.V_max for i in inside)
    assert crossings >= 20  # the schedule does cross the clamp, and through both bounds:
    assert sum(V[3] > PARAMS.V_max and V[3] + dV[3] * h < 0.0 for V, dV, _, h in rows) >= 10


def test_an_input_moves_along_its_ramp_until_it_is_set_again(native):
    fmu = native()
    fmu.initialize(w1_0=150.0, w2_0=150.0, w3_0=150.0, w4_0=150.0)
    V, dV, h = (5.0, 6.0, 11.5, 0.5), (30.0, -20.0, 100.0, -10.0), 0.01
    fmu.set(**dict(zip(V_VRS, V)))
    set_rates(fmu, dV)
    propulsion = Propulsion(PARAMS, PHASE_MAP)
    _, K, a = propulsion.select((150.0,) * 4, 8, None)
    w = (150.0,) * 4
    for _ in range(5):  # no new values: the ramps go on, through V_max and 0
        w = propulsion.advance(w, V, K, a, h, dV=dV)
        V = tuple(V[i] + dV[i] * h for i in range(4))
        assert fmu.step(h)[0] == w
        assert tuple(fmu.slave.getReal([fmu.vr[n] for n in V_VRS])) == V
        assert output_rates(fmu) == propulsion.rates(w, V, K, a)
    set_rates(fmu, (0.0,) * 4)  # rate 0: held, as without derivatives
    assert fmu.step(h)[0] == propulsion.advance(w, V, K, a, h)


def test_without_rates_or_with_rates_of_zero_the_steps_are_todays_bit_for_bit(native):
    rows = schedule(seed=11, steps=200)
    plain, zero = native(), native()
    for fmu in (plain, zero):
        fmu.initialize(w1_0=210.0, w3_0=180.0)
    set_rates(zero, (0.0,) * 4)
    expected = reference_run("phase", (210.0, 0.0, 180.0, 0.0), rows)
    for (V, phase, h), reference in zip(rows, expected):
        assert plain.step(h, V, phase) == zero.step(h, V, phase) == reference


@pytest.mark.slow
def test_a_piecewise_linear_input_gives_the_exact_speeds(native):
    """A host that passes V and its slope at every step (as a master coupling with derivatives
    does) gets the exact solution of w' = -a w + K clamp(V(t)), by quadrature, clamp included; held
    constant the values lag by a first-order error. (fmpy's simulate_fmu cannot drive this FMU so:
    with set_input_derivatives its derivative buffer holds exactly 9 inputs.)"""
    from scipy.integrate import quad

    t, V = (0.0, 0.1, 0.2, 0.3, 0.4), (6.0, 14.0, -2.0, 8.0, 8.0)  # up through V_max, down through 0

    def voltage(s):
        return min(max(float(np.interp(s, t, V)), 0.0), PARAMS.V_max)

    kinks = [*t, 0.075, 0.1125, 0.1875, 0.22]  # where V(t) crosses V_max or 0
    model = PARAMS.models[PHASE_MAP[7][0] - 1]  # rotor 1 in hover
    K, a, w0, h = model.K, model.a, 100.0, 0.01

    def exact(T):
        integral = quad(lambda s: math.exp(-a * (T - s)) * voltage(s), 0.0, T, limit=200,
                        points=[p for p in kinks if 0.0 < p < T] or None, epsabs=1e-13, epsrel=1e-13)[0]
        return w0 * math.exp(-a * T) + K * integral

    expected = [exact(k * h) for k in range(1, 41)]
    runs = {}
    for interpolate in (True, False):
        fmu = native()
        fmu.initialize(w1_0=w0)
        speeds = []
        for k in range(40):
            segment = min(k // 10, 3)
            slope = (V[segment + 1] - V[segment]) / 0.1
            fmu.set(V1=V[segment] + slope * (k * h - t[segment]))
            if interpolate:
                fmu.slave.setRealInputDerivatives([fmu.vr["V1"]], [1], [slope])
            speeds.append(fmu.step(h)[0][0])
        runs[interpolate] = np.array(speeds)
    assert np.max(np.abs(runs[True] - expected)) < 1e-9 * max(expected)
    assert np.max(np.abs(runs[False] - expected)) > 1.0  # rad/s: the lag of held values


DERIVATIVE_REJECTIONS = {
    "rate of an output": (lambda f: f.slave.setRealInputDerivatives([f.vr["w1"]], [1], [1.0]),
                          "w1 has no derivatives here (only the inputs V1, V2, V3, V4)"),
    "rate of a parameter": (lambda f: f.slave.setRealInputDerivatives([f.vr["V_max"]], [1], [1.0]),
                            "V_max has no derivatives here"),
    "rate of an Integer": (lambda f: f.slave.setRealInputDerivatives([f.vr["phase"]], [1], [1.0]),
                           "phase (value reference 35) is not a Real"),
    "rate of order 2": (lambda f: f.slave.setRealInputDerivatives([f.vr["V2"]], [2], [1.0]),
                        "order 2 of V2: must be 1..1"),
    "rate of order 0": (lambda f: f.slave.setRealInputDerivatives([f.vr["V2"]], [0], [1.0]), "order 0 of V2"),
    "rate nan": (lambda f: f.slave.setRealInputDerivatives([f.vr["V1"], f.vr["V3"]], [1, 1], [5.0, NAN]),
                 "the rate of V3 = nan V/s must be finite"),
    "rate unknown reference": (lambda f: f.slave.setRealInputDerivatives([999], [1], [1.0]),
                               "unknown value reference 999"),
    "derivative of an input": (lambda f: f.slave.getRealOutputDerivatives([f.vr["V1"]], [1]),
                               "V1 has no derivatives here (only the outputs w1, w2, w3, w4)"),
    "derivative of a model": (lambda f: f.slave.getRealOutputDerivatives([f.vr["model1"]], [1]),
                              "is not a Real"),
    "derivative of order 2": (lambda f: f.slave.getRealOutputDerivatives([f.vr["w4"]], [2]),
                              "order 2 of w4: must be 1..1"),
}


@pytest.mark.parametrize("case", DERIVATIVE_REJECTIONS)
def test_bad_derivative_call_is_rejected_and_harmless(native, case):
    call, fragment = DERIVATIVE_REJECTIONS[case]
    fmu = native()
    fmu.initialize()
    set_rates(fmu, (3.0, -2.0, 1.0, 4.0))
    fmu.step(0.01, (6.0, 6.2, 5.8, 6.4))
    rates = output_rates(fmu)
    rejected(fmu, lambda: call(fmu), fragment)
    assert output_rates(fmu) == rates
    set_rates(fmu, (0.0,) * 4)  # the rates set before are kept: clear them for the reference
    steps_like_the_reference(fmu)


def test_rates_are_refused_before_instantiation_ends_and_after_terminate(native):
    fmu = native()
    rejected_get = lambda: fmu.slave.getRealOutputDerivatives([fmu.vr["w1"]], [1])  # noqa: E731
    with pytest.raises(FMICallException):
        rejected_get()
    assert any("fmi2GetRealOutputDerivatives: not allowed in state Instantiated" in m for m in fmu.errors())
    fmu.initialize()
    fmu.slave.terminate()
    with pytest.raises(FMICallException):
        set_rates(fmu, (1.0,) * 4)
    assert any("fmi2SetRealInputDerivatives: not allowed in state Terminated" in m for m in fmu.errors())
    assert len(output_rates(fmu)) == 4  # reading stays allowed, as for fmi2GetReal


def test_rates_are_part_of_the_state_and_reset_clears_them(native):
    fmu = native()
    fmu.initialize(w1_0=200.0, w2_0=200.0, w3_0=200.0, w4_0=200.0)
    fmu.set(V1=6.0, V2=6.0, V3=6.0, V4=6.0)
    set_rates(fmu, (40.0, -40.0, 20.0, 0.0))
    state = fmu.slave.getFMUstate()
    serialized = fmu.slave.serializeFMUstate(state)
    first = [fmu.step(0.01) for _ in range(5)]
    set_rates(fmu, (0.0,) * 4)
    fmu.slave.setFMUstate(state)
    fmu.time = 0.0
    assert [fmu.step(0.01) for _ in range(5)] == first
    other = native()
    other.initialize()
    restored = other.slave.deSerializeFMUstate(serialized)
    other.slave.setFMUstate(restored)
    assert [other.step(0.01) for _ in range(5)] == first
    fmu.slave.freeFMUstate(state)
    other.slave.freeFMUstate(restored)
    fmu.slave.reset()
    fmu.time = 0.0
    fmu.initialize(w1_0=200.0, w2_0=200.0, w3_0=200.0, w4_0=200.0)
    fmu.set(V1=6.0, V2=6.0, V3=6.0, V4=6.0)
    propulsion = Propulsion(PARAMS, PHASE_MAP)
    _, K, a = propulsion.select((200.0,) * 4, 8, None)
    assert fmu.step(0.01)[0] == propulsion.advance((200.0,) * 4, (6.0,) * 4, K, a, 0.01)
