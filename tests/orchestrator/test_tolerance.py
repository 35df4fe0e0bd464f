"""The step chosen for a tolerance (quadcosim/orchestrator/engine/algorithm.py, Tolerance).

The analytic case: two Terminator FMUs (tests/support/c_fmus/terminator.c, y' = u) wired into a
harmonic oscillator, a.u = -b.y and b.u = a.y, from a.y = 1 and b.y = 0: a.y = cos t, b.y = sin t.
Every connection is held (Terminator gives no derivatives) and its scale is 1 (|y| <= 1, no
nominal), so the scaled defect is the absolute one. Over 1 s the global error is at most the
largest input perturbation times the time (docs/orchestrator.md, step control): within TOL.
A controller that ignores the defect, scales it wrongly, takes a held value for a ramp (order 2),
or keeps a rejected step's state fails here. These runs take the compiled kernel when it builds;
tests/orchestrator/test_kernel.py and the last test here check it against the Python path.
"""

from __future__ import annotations

import json
import math
import shutil
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

import quadcosim
from quadcosim.orchestrator.engine.algorithm import PI, SAFETY
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.results.files import save
from quadcosim.orchestrator.results.plot import plot_result
from quadcosim.orchestrator.results.report import describe
from tests.support import c_fmus
from tests.support.kernel import both

STEP, STOP = 0.1, 1.0


def _patched(fmu, folder, **attributes):
    """A copy of `fmu` in `folder` whose CoSimulation element has these attributes."""
    copy = folder / fmu.name
    shutil.copy(fmu, copy)
    with zipfile.ZipFile(copy) as zf:
        members = {name: zf.read(name) for name in zf.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    for key, value in attributes.items():
        root.find("CoSimulation").set(key, value)
    members["modelDescription.xml"] = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    with zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return copy


def _oscillator(folder, fmu, extra=""):
    (folder / "oscillator.toml").write_text(
        f'[instances.a]\nfmu = "{fmu}"\n[instances.b]\nfmu = "{fmu}"\n'
        '[[connections]]\nfrom = "b.y"\nto = "a.u"\nfactor = -1.0\nsuppress_unit_conversion = true\n'
        '[[connections]]\nfrom = "a.y"\nto = "b.u"\nfactor = 1.0\nsuppress_unit_conversion = true\n'
    )
    path = folder / "oscillator-run.toml"
    path.write_text(
        f'description = "x"\nstop_time = {STOP}\nstep = {STEP}\nsystem = "oscillator.toml"\n{extra}'
        '[parameters]\n"a.y0" = 1.0\n"a.t_end" = 10.0\n"b.t_end" = 10.0\n'
    )
    return path


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tolerance")
    return _oscillator(folder, c_fmus.build_terminator(folder).name)


def _error(result) -> float:
    t = result.time
    return max(
        float(np.max(np.abs(result["a.y"] - np.cos(t)))), float(np.max(np.abs(result["b.y"] - np.sin(t))))
    )


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("tolerance", [1e-2, 1e-3])
def test_the_oscillator_is_within_the_tolerance_and_not_far_below_it(oscillator, master, tolerance):
    fixed = quadcosim.run(oscillator, master=master)
    assert _error(fixed) > 4 * tolerance  # the first step alone would not do
    result = quadcosim.run(oscillator, master=master, tolerance=tolerance)
    assert result.complete and result.settings["coupling"] == "derivatives"
    assert tolerance / 20 < _error(result) <= tolerance
    assert result.time[-1] == pytest.approx(STOP, abs=1e-12)


def test_a_rejected_step_is_retried_from_the_same_point_smaller_and_the_kept_steps_tile_the_run(oscillator):
    result = quadcosim.run(oscillator, tolerance=1e-3)
    o, history = result.outcome, result.step_history
    assert o.rejected_steps > 0 and "rejected and retried" in o.step_control and o.over_tolerance == 0
    t, h, accepted = history["time_s"], history["step_s"], history["accepted"]
    assert len(t) == o.steps + o.rejected_steps and sum(accepted) == o.steps
    for k in range(len(t) - 1):
        if not accepted[k]:
            assert t[k + 1] == t[k] and h[k + 1] < h[k]
    kept = [(a, b) for a, b, ok in zip(t, h, accepted) if ok]
    assert kept[0][0] == 0.0 and all(math.isclose(a + b, c) for (a, b), (c, _) in zip(kept, kept[1:]))
    assert math.isclose(kept[-1][0] + kept[-1][1], STOP)
    assert list(result.time[1:]) == pytest.approx([a + b for a, b in kept], abs=1e-12)
    # a held value's defect is linear in H (here |b.y'| H = H cos t, about H near t = 0), so the first
    # kept step h1 is h1 / (SAFETY TOL) over the step that gives SAFETY TOL, and the PI rule (its
    # previous excess 1 at the start) makes the next one h1 (h1 / (SAFETY TOL))^-0.7; a held value
    # taken for a ramp (order 2) would take the square root of that excess
    h1 = kept[0][1]
    assert kept[1][1] == pytest.approx(h1 * (h1 / (SAFETY * 1e-3)) ** -PI[0], rel=0.01)


def test_without_fmu_states_only_the_next_step_is_controlled_and_says_so(tmp_path):
    fmu = _patched(c_fmus.build_terminator(tmp_path / "build"), tmp_path, canGetAndSetFMUstate="false")
    result = quadcosim.run(_oscillator(tmp_path, fmu.name), tolerance=1e-3)
    o = result.outcome
    assert result.complete and o.rejected_steps == 0 and o.over_tolerance >= 1
    assert o.step_control.startswith("only the next step is controlled: a cannot get and set its FMU state")
    assert all(result.step_history["accepted"])
    assert f"{o.over_tolerance} kept over it" in describe(result, {})


def test_an_fmu_that_cannot_take_variable_steps_is_refused_in_one_line_naming_it(tmp_path):
    fmu = _patched(
        c_fmus.build_terminator(tmp_path / "build"),
        tmp_path,
        canHandleVariableCommunicationStepSize="false",
    )
    with pytest.raises(UserError) as refused:
        quadcosim.run(_oscillator(tmp_path, fmu.name), tolerance=1e-3)
    message = str(refused.value)
    assert "\n" not in message and message.startswith("tolerance: a (")
    assert "canHandleVariableCommunicationStepSize is false" in message
    assert quadcosim.run(_oscillator(tmp_path, fmu.name)).complete  # a fixed step still runs it


def test_the_step_history_and_the_tolerance_are_in_the_json_and_the_summary(oscillator, tmp_path):
    result = quadcosim.run(oscillator, tolerance=1e-3, min_step=1e-4, max_step=0.05)
    files = save(result, tmp_path, plot=True)
    document = json.loads(files["json"].read_text())
    assert document["step_history"] == result.step_history
    assert len(document["step_history"]["step_s"]) == result.outcome.steps + result.outcome.rejected_steps
    kept = [h for h, ok in zip(result.step_history["step_s"], result.step_history["accepted"]) if ok]
    assert 1e-4 <= min(kept) and max(kept) <= 0.05 + 1e-15
    settings = document["settings"]
    assert (settings["tolerance"], settings["min_step"], settings["max_step"]) == (1e-3, 1e-4, 0.05)
    assert document["stats"]["step_control"] == result.outcome.step_control
    summary = describe(result, files).splitlines()
    (line,) = [line for line in summary if line.startswith("  tolerance 0.001: ")]
    assert "rejected and retried" in line
    assert files["png"].is_file()
    (panel,) = [ax for ax in plot_result(result).axes if ax.get_title(loc="left").startswith("macro step")]
    accepted, rejected = panel.get_lines()
    history = result.step_history
    assert list(accepted.get_xdata()) == [t for t, ok in zip(history["time_s"], history["accepted"]) if ok]
    tried = zip(history["step_s"], history["accepted"])
    assert list(rejected.get_ydata()) == [h for h, ok in tried if not ok]


def test_a_scenario_key_sets_the_tolerance_and_the_adaptive_master_refuses_one(tmp_path):
    fmu = c_fmus.build_terminator(tmp_path)
    keyed = quadcosim.run(_oscillator(tmp_path, fmu.name, "tolerance = 1e-3\n"))
    assert keyed.settings["tolerance"] == 1e-3 and keyed.outcome.step_history
    refusal = "tolerance=0.001 chooses the step of master='gauss-seidel' or 'jacobi'"
    with pytest.raises(UserError, match=refusal):
        quadcosim.run(_oscillator(tmp_path, fmu.name), master="adaptive", tolerance=1e-3)
    with pytest.raises(UserError, match=r"min_step=0.01 s is over max_step=0.001 s"):
        quadcosim.run(_oscillator(tmp_path, fmu.name), tolerance=1e-3, min_step=0.01, max_step=0.001)
    with pytest.raises(UserError, match=r"min_step=0.01 s: only a step chosen for a tolerance has limits"):
        quadcosim.run(_oscillator(tmp_path, fmu.name), min_step=0.01)


def test_the_hover_recovery_with_a_tolerance_settles_and_passes_its_checks():
    # at its stability limit (between 4 and 5 ms under Gauss-Seidel with ramps) a step controlled on
    # the defect alone oscillates, and so do the settled voltages (their checks allow 1e-3 V of total
    # variation over 5..10 s); the PI rule and the stability guard keep it steady
    result = quadcosim.run("hover-recovery", tolerance=1e-3)
    assert result.verdict == "PASS", [c.line() for c in result.checks if c.verdict != "PASS"]
    assert result.outcome.steps + result.outcome.rejected_steps <= 2500


@pytest.mark.parametrize("feedthrough", ["lag", "resolve"])
def test_under_jacobi_the_stability_guard_keeps_the_step_below_its_own_period_oscillation(feedthrough):
    # without the guard the step keeps returning to Jacobi's stability limit, where a voltage
    # reverses every step: 262 rejected steps and 245 kept over the tolerance (19 and 3 with it);
    # without its memory of the step that oscillated, the ceiling came back to it every 12 steps and
    # the settled voltages chattered: 0.39 V (lag) and 1.0 V (resolve) of total variation over the
    # last 5 s, where the checks allow 1e-3 V
    result = quadcosim.run("hover-recovery", master="jacobi", feedthrough=feedthrough, tolerance=1e-3)
    assert result.complete and result.outcome.rejected_steps < 100 and result.outcome.over_tolerance < 50
    assert result.verdict == "PASS", [c.line() for c in result.checks if c.verdict != "PASS"]


def test_a_tolerance_takes_ramps_unless_a_coupling_is_given():
    """The master chooses ramps with a tolerance, but a coupling the user names is kept, not
    silently overridden."""
    from quadcosim.orchestrator.runs.prepare import RunOptions, prepare
    from quadcosim.orchestrator.runs.scenario import load_scenario
    from quadcosim.quadrotor import QUADROTOR

    scenario = load_scenario("hover-recovery", QUADROTOR)
    chosen = prepare(scenario, RunOptions(tolerance=1e-3), None, QUADROTOR)
    named = prepare(scenario, RunOptions(tolerance=1e-3, coupling="constant"), None, QUADROTOR)
    fixed = prepare(scenario, RunOptions(), None, QUADROTOR)
    assert (chosen.coupling, named.coupling, fixed.coupling) == ("derivatives", "constant", "constant")


@pytest.mark.parametrize("states", ["true", "false"])
def test_the_compiled_step_controller_chooses_the_python_paths_steps(monkeypatch, calls, tmp_path, states):
    """With rollback (rejected steps retried from the saved states) and without (kept, the next one
    controlled): the same tries, the same values, bit for bit (the `both` fixture's comparison)."""
    fmu = _patched(c_fmus.build_terminator(tmp_path / "build"), tmp_path, canGetAndSetFMUstate=states)
    path = _oscillator(tmp_path, fmu.name)
    result = both(monkeypatch, calls, lambda: quadcosim.run(path, tolerance=1e-3))
    o = result.outcome
    assert (o.rejected_steps > 0) == (states == "true") and (o.over_tolerance > 0) == (states == "false")
