"""The compiled stepping kernel (quadcosim/orchestrator/engine/kernel.py) against the Python path, bit for
bit.

Each case runs twice, QUADCOSIM_KERNEL=off and =on, and must give the same Result: every column
equal as float64 bytes (so also -0.0 and NaN), the same times, end, steps, completeness, error
and reason of an early end, and the kernel must have run (or, where it cannot, not have run).
The cases are what a kernel could get wrong: the phases of step multiples and the shortened
last step, Jacobi's order, events (the row of an event point is recorded after the event),
output grids and the last point off them, a filter of recorded columns, unit conversions, a
failure right after an event and one in the middle of a call (the points before it kept), an FMU
that ends the run (fmi2Terminated), Ctrl-C at a progress report, a paced run, a Simulation
advanced in pieces and restored to a saved state, and the paths it must leave to Python
(adaptive, String variables).
"""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

import quadcosim
from quadcosim.orchestrator.engine import kernel as kernel_module
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.runs.prepare import RunOptions, prepare
from quadcosim.orchestrator.runs.run import execute
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.orchestrator.runs.simulation import Simulation
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system
from tests.support import c_fmus
from tests.support.kernel import both
from tests.support.small_fmus import build_gain, build_lag

E = Endpoint.parse
EVENTS = """
description = "hover recovery with two reference steps"
stop_time = 0.6
step = 0.001
trim = "hover"
[parameters]
"body.phi0" = 0.17
[[events]]
time = 0.1
set = {{ "controller.phi_ref" = 0.05 }}
{more}
"""
CHECKS = """
[[checks]]
kind = "max_abs"
variable = "body.theta"
below = 1.0
[[checks]]
kind = "settling"
variable = "body.phi"
below = 1.0
"""
SECOND = '[[events]]\ntime = 0.2505\nset = { "controller.theta_ref" = -0.04 }\n'


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_the_fixed_step_masters(monkeypatch, calls, master):
    result = both(monkeypatch, calls, lambda: quadcosim.run("hover-recovery", stop=0.5, master=master))
    assert result.complete and len(result.time) == 501


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_step_multiples_and_a_shortened_last_step(monkeypatch, calls, master):
    multiples = {"controller": 4, "propulsion": 3}  # 0.301 s is no whole number of 3 or 4 steps
    result = both(
        monkeypatch,
        calls,
        lambda: quadcosim.run("hover-recovery", stop=0.301, master=master, multiples=multiples),
    )
    assert result.complete and result.time[-1] == pytest.approx(0.301)


def test_events_are_applied_and_recorded_at_their_points(monkeypatch, calls, tmp_path):
    path, first = tmp_path / "events.toml", tmp_path / "first.toml"
    path.write_text(EVENTS.format(more=SECOND))
    first.write_text(EVENTS.format(more=""))
    result = both(monkeypatch, calls, lambda: quadcosim.run(path))
    without = quadcosim.run(first)["controller.U2"]
    k = int(np.searchsorted(result.time, 0.251))  # the first point at or after the second event
    assert result.complete and result["controller.U2"][k - 1] == without[k - 1]
    assert result["controller.U2"][k] != without[k]  # the controller's torques after the event, at once


@pytest.mark.parametrize("interval", [0.05, 0.007])
def test_an_output_grid_and_the_last_point_off_it(monkeypatch, calls, tmp_path, interval):
    path = tmp_path / "events.toml"
    path.write_text(EVENTS.format(more=SECOND))
    result = both(monkeypatch, calls, lambda: quadcosim.run(path, stop=0.125, output_interval=interval))
    assert result.time[-1] == pytest.approx(0.125) and len(result.time) == 2 + int(0.125 / interval)


def test_recording_some_columns(monkeypatch, calls):
    result = both(
        monkeypatch, calls, lambda: quadcosim.run("hover-recovery", stop=0.3, record=["body.p*", "*.w1"])
    )
    assert "body.phi" in result.columns and "controller.V1" not in result.columns


@pytest.mark.parametrize("kept", [{"output_interval": 0.007}, {"record": ["*.w1"]}])
def test_the_checks_variables_at_every_point_beside_the_files(monkeypatch, calls, tmp_path, kept):
    """A second recorder, of the checks' variables at every point, is written by the kernel too."""
    path = tmp_path / "events.toml"
    path.write_text(EVENTS.format(more=SECOND) + CHECKS)
    checks = []

    def run():
        result = quadcosim.run(path, stop=0.3, **kept)
        checks.append([(c.value, c.verdict) for c in result.checks])
        return result

    both(monkeypatch, calls, run)
    every = quadcosim.run(path, stop=0.3)
    assert checks[0] == checks[1] == [(c.value, c.verdict) for c in every.checks]


def test_unit_conversions_and_linear_transformations(monkeypatch, calls, tmp_path_factory):
    folder = tmp_path_factory.mktemp("kernel-transformations")
    lag, gain = build_lag(folder), build_gain(folder)
    system = System(
        "transformations",
        {"lag": lag, "near": gain, "far": gain},
        [
            Connection(E("lag.y"), E("near.u"), 2.5, -0.75),
            Connection(E("near.y_deg"), E("far.u"), 2.5, -0.75),
        ],
        {"lag": {"y0": 0.4, "tau": 0.05}, "near": {"k": 1.0, "bias": 0.0}, "far": {"k": 1.0, "bias": 0.0}},
    )
    checked = check_system(system)

    def run():
        with Simulation(checked, step=1e-2) as sim:
            sim.advance(0.2)
            return sim.result()

    assert both(monkeypatch, calls, run).complete


def test_a_failure_right_after_an_event_keeps_the_points_before_it(monkeypatch, calls, tmp_path):
    path = tmp_path / "brownout.toml"
    path.write_text(
        EVENTS.format(more=SECOND + '[[events]]\ntime = 0.3\nset = { "controller.V_max" = -1.0 }')
    )
    failed = both(monkeypatch, calls, lambda: quadcosim.run(path))
    assert not failed.complete and failed.time[-1] == pytest.approx(0.3)
    both(monkeypatch, calls, lambda: quadcosim.run(path, output_interval=0.04))


def test_a_failure_in_the_middle_of_a_call_keeps_the_points_before_it(monkeypatch, calls, tmp_path_factory):
    folder = tmp_path_factory.mktemp("kernel-discard")
    system = System(
        "loop",
        {"gain": build_gain(folder), "lag": build_lag(folder, "DiscardLag", module="kernel_discard")},
        [Connection(E("gain.y"), E("lag.u")), Connection(E("lag.y"), E("gain.u"))],
    )
    checked = check_system(system)
    path = folder / "discard.toml"
    path.write_text(
        'description = "x"\nstop_time = 0.2\nstep = 0.001\n[parameters]\n"lag.discard_at" = 0.0505\n'
    )

    def run():
        return execute(prepare(load_scenario(path), RunOptions(), checked))

    failed = both(monkeypatch, calls, run)
    assert not failed.complete and "step refused on purpose" in failed.error
    assert 0.05 < failed.time[-1] < 0.052


def test_an_fmu_that_ends_the_run(monkeypatch, calls):
    terminator = c_fmus.build_terminator()
    result = both(monkeypatch, calls, lambda: quadcosim.run(fmu=terminator))
    assert result.complete and result.outcome.ended and result.time[-1] == 0.35


def test_ctrl_c_at_a_progress_report(monkeypatch, calls):
    def run():
        sent = []

        def progress(fraction):
            if fraction > 0.3 and not sent:
                sent.append(os.kill(os.getpid(), signal.SIGINT))

        return quadcosim.run("hover-recovery", stop=1.0, progress=progress)

    result = both(monkeypatch, calls, run)
    assert result.outcome.interrupted and 0.3 < result.time[-1] < 0.32


@pytest.mark.slow
def test_ctrl_c_reaches_a_kernel_that_steps_only_c_fmus(monkeypatch, calls):
    """No Python runs while the kernel steps a C FMU: it returns every 20 ms, and the signal
    handler then runs, with no progress reports, no full block of rows, no output point near."""
    monkeypatch.setenv("QUADCOSIM_KERNEL", "on")
    motors = c_fmus.build_motors()  # 36 million steps of 1 ms: several seconds even in the kernel
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    began = time.perf_counter()
    result = quadcosim.run(fmu=motors, stop=36000.0, output_interval=18000.0)
    timer.join()
    assert calls and result.outcome.interrupted and not result.complete
    assert time.perf_counter() - began < 30.0 and 0.0 < result.time[-1] < 36000.0


def test_a_paced_run(monkeypatch, calls):
    assert both(
        monkeypatch, calls, lambda: quadcosim.run("hover-recovery", stop=0.05, real_time=20.0)
    ).complete


def test_a_simulation_advanced_in_pieces_and_restored(monkeypatch, calls, tmp_path):
    path = tmp_path / "events.toml"
    path.write_text(EVENTS.format(more=SECOND))

    def run(restore: bool = True):
        with quadcosim.Simulation.from_scenario(path) as sim:
            sim.advance(0.0995)
            state = sim.get_state()
            if restore:
                sim.advance(0.3)
                sim.set_state(state)
            sim.advance(0.2)
            sim.advance(0.2337)
            return sim.result()

    result = both(monkeypatch, calls, run)
    assert result.time[-1] == pytest.approx(0.234)
    straight = run(restore=False)  # the events after the state (0.1 s, 0.2505 s) are applied again
    assert result["controller.U1"].tobytes() == straight["controller.U1"].tobytes()


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_the_step_controller_of_a_tolerance(monkeypatch, calls, master):
    # the first 0.3 s hold the rejected steps (the voltages leave their clamp) and, under Jacobi, the
    # stability guard's ceiling; every try is in the step history `same` compares
    result = both(
        monkeypatch, calls, lambda: quadcosim.run("hover-recovery", stop=2.0, master=master, tolerance=1e-3)
    )
    o = result.outcome
    assert o.rejected_steps > 0 and "rejected and retried" in o.step_control
    assert o.steps + o.rejected_steps == len(result.step_history["step_s"])


def test_a_tolerance_lands_on_events_and_output_points(monkeypatch, calls, tmp_path):
    path = tmp_path / "events.toml"
    path.write_text(EVENTS.format(more=SECOND))
    result = both(
        monkeypatch, calls, lambda: quadcosim.run(path, stop=0.4, tolerance=1e-3, output_interval=0.03)
    )
    kept = [t + h for t, h, ok in zip(*result.step_history.values()) if ok]
    assert any(abs(t - 0.2505) < 1e-12 for t in kept) and any(abs(t - 0.27) < 1e-12 for t in kept)


def test_a_simulation_with_a_tolerance_restored_steps_on_alike(monkeypatch, calls, tmp_path):
    path = tmp_path / "events.toml"
    path.write_text(EVENTS.format(more=SECOND))

    def run(restore: bool = True):
        with quadcosim.Simulation.from_scenario(path, tolerance=1e-3) as sim:
            sim.advance(0.0995)  # a point of its own: advance lands on it
            state = sim.get_state()
            if restore:
                sim.advance(0.3)
                sim.set_state(state)
            sim.advance(0.3)
            return sim.result()

    restored = both(monkeypatch, calls, run)
    straight = run(restore=False)  # the step controller's state came back with the FMUs'
    assert restored.step_history == straight.step_history
    assert restored.time.tobytes() == straight.time.tobytes()
    assert restored["body.phi"].tobytes() == straight["body.phi"].tobytes()


def test_strings_and_every_type_through_connections(monkeypatch, calls, tmp_path):
    types = c_fmus.build_types()  # an input and an output of every type, feedthrough and not
    (tmp_path / "types.toml").write_text(
        "connections = [\n"
        '  ["a.r_out", "b.r_in"], ["a.i_out", "b.i_in"], ["a.b_out", "b.b_in"],\n'
        '  ["a.e_out", "b.e_in"], ["a.s_out", "b.s_in"],\n]\n'
        f'[instances.a]\nfmu = "{types}"\n[instances.a.start]\ns_in = "say \\"hi\\""\n'
        f'[instances.b]\nfmu = "{types}"\n'
    )
    (tmp_path / "run.toml").write_text(
        'description = "types"\nstop_time = 0.5\nstep = 0.1\nsystem = "types.toml"\n'
        '[[events]]\ntime = 0.2\nset = { "a.s_in" = "late", "a.b_in" = false }\n'
    )
    result = both(monkeypatch, calls, lambda: quadcosim.run(tmp_path / "run.toml"))
    a, b = list(result["a.s_out"]), list(result["b.s_out"])
    assert a[-1] == "late 5" and b == [f"{s} {k}" for k, s in enumerate(a)]  # b's String made of a's
    unrecorded = both(monkeypatch, calls, lambda: quadcosim.run(tmp_path / "run.toml", record=["*.r_out"]))
    assert list(unrecorded.columns) == ["a.r_out", "b.r_out"]
    alone = both(monkeypatch, calls, lambda: quadcosim.run(fmu=types))
    assert alone.complete


@pytest.mark.slow
def test_what_the_kernel_leaves_to_python(monkeypatch, calls):
    both(
        monkeypatch,
        calls,
        lambda: quadcosim.run("hover-recovery", stop=0.2, master="adaptive"),
        uses_kernel=False,
    )


def test_without_a_compiler_runs_take_the_python_path(monkeypatch, tmp_path):
    monkeypatch.setattr(kernel_module, "_LOADED", {})
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler")
    monkeypatch.setenv("QUADCOSIM_KERNEL", "auto")
    assert kernel_module.library() is None
    assert quadcosim.run("hover-recovery", stop=0.05).complete
    monkeypatch.setenv("QUADCOSIM_KERNEL", "on")
    with pytest.raises(
        UserError, match="QUADCOSIM_KERNEL=on, but the stepping kernel does not build: no C compiler"
    ):
        kernel_module.library()
    monkeypatch.setenv("QUADCOSIM_KERNEL", "fast")
    with pytest.raises(UserError, match="QUADCOSIM_KERNEL='fast': expected auto, on or off"):
        kernel_module.library()
