"""Master algorithms on the quadrotor FMUs: convergence, step multiples, adaptive steps with rollback."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadcosim.api import load_scenario
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.runs.prepare import RunOptions, load_system
from quadcosim.orchestrator.runs.run import run_scenario
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system
from quadcosim.quadrotor import QUADROTOR
from quadcosim.verification.reference import solve_reference
from tests.support.runs import start_values
from tests.support.small_fmus import build_gain, build_lag

ANGLES = ("body.phi", "body.theta", "body.psi")
STATES = tuple(f"body.{n}" for n in "x y z phi theta psi vx vy vz p q r".split()) + tuple(
    f"propulsion.w{i}" for i in range(1, 5)
)
HARD = """
description = "hard manoeuvre: released tilted 0.3 rad, then a 0.35 rad roll command at 1 s"
stop_time = 2.0
step = 0.001
trim = "hover"
master = "adaptive"
rtol = 1e-3
atol = 1e-5
[parameters]
"body.z0" = 1.0
"body.phi0" = 0.3
"body.theta0" = -0.3
"body.psi0" = 0.3
[[events]]
time = 1.0
set = { "controller.phi_ref" = 0.35 }
"""


@pytest.fixture(scope="module")
def checked():
    return load_system(RunOptions(), QUADROTOR)


def run(scenario, checked, **options):
    return run_scenario(scenario, RunOptions(**options), checked)


def on_grid(result, grid):
    """The columns at the times of `grid` (a coarser grid whose points the run also visited)."""
    index = np.searchsorted(result.time, grid - 1e-12)
    assert np.allclose(result.time[index], grid, rtol=0, atol=1e-12)
    return {name: values[index] for name, values in result.columns.items()}


@pytest.mark.slow
@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_fixed_step_masters_converge_first_order_on_hover_recovery(master, checked):
    scenario = load_scenario("hover-recovery")
    stop = 0.5
    grid = np.arange(0, 501) * 1e-3
    fine = on_grid(run(scenario, checked, master=master, step=1e-3 / 16, stop=stop), grid)
    reference = solve_reference(start_values(scenario, checked), grid)  # the closed loop as one ODE, DOP853
    to_fine, to_reference = [], []
    for h in (1e-3, 5e-4, 2.5e-4):
        coarse = on_grid(run(scenario, checked, master=master, step=h, stop=stop), grid)
        to_fine.append(max(np.max(np.abs(coarse[n] - fine[n])) for n in ANGLES))
        to_reference.append(max(np.max(np.abs(coarse[n] - reference[n])) for n in ANGLES))
    for errors in (to_fine, to_reference):
        assert errors[0] > errors[1] > errors[2] > 0
        for big, small in zip(errors, errors[1:]):
            assert 0.3 < small / big < 0.65, errors  # first order: halving the step about halves the error
    # [rad] at 1 ms; Jacobi lets the controller see the body one step late (libcosim's algorithm)
    assert to_reference[0] < {"gauss-seidel": 5e-4, "jacobi": 3e-3}[master]


def test_gauss_seidel_feeds_the_body_new_rotor_speeds_and_jacobi_old_ones(checked):
    scenario = load_scenario("hover-recovery")
    gs = run(scenario, checked, master="gauss-seidel", stop=0.3).columns
    jacobi = run(scenario, checked, master="jacobi", stop=0.3).columns
    phi0 = scenario.parameters["body.phi0"]
    # Jacobi: over the first step the body sees the trim speeds of t0 (no torque, p0 = 0): phi stays.
    assert jacobi["body.phi"][1] == phi0
    # Gauss-Seidel (controller, propulsion, body): it sees the speeds the PD's voltages gave at t1.
    assert gs["body.phi"][1] < phi0
    assert gs["propulsion.w1"][1] == jacobi["propulsion.w1"][1]  # the motors got V(t0) in both
    difference = max(np.max(np.abs(gs[n] - jacobi[n])) for n in ANGLES)
    assert 1e-6 < difference < 5e-3


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_a_digital_controller_at_250_hz_holds_its_outputs_between_samples(master, checked):
    scenario = load_scenario("hover-recovery")
    fast = run(scenario, checked, master=master, stop=1.0).columns
    slow = run(scenario, checked, master=master, stop=1.0, multiples={"controller": 4}).columns
    V1 = slow["controller.V1"]
    blocks = V1[: len(V1) - 1].reshape(-1, 4)  # rows 4k .. 4k+3 belong to the sample at t = 4k ms
    assert np.all(blocks == blocks[:, :1])
    samples = blocks[:, 0]
    free = (samples[:-1] > 0.0) & (samples[:-1] < 12.0) & (samples[1:] > 0.0) & (samples[1:] < 12.0)
    assert free.sum() > 10 and np.all(np.diff(samples)[free] != 0)  # it changes at every unclamped sample
    assert np.count_nonzero(np.diff(slow["body.phi"])[1:]) == len(V1) - 2  # the body still moves every 1 ms
    gap = max(np.max(np.abs(slow[n] - fast[n])) for n in ANGLES)
    # a 4 ms sample-and-hold in a loop that settles in 0.5 s; under Jacobi the controller also sees
    # the body one of its own periods late
    assert 1e-5 < gap < {"gauss-seidel": 2e-2, "jacobi": 6e-2}[master]


@pytest.mark.slow
def test_adaptive_rejects_rolls_back_and_ends_within_its_tolerance(checked, tmp_path):
    path = tmp_path / "hard.toml"
    path.write_text(HARD)
    scenario = load_scenario(path)
    adaptive = run(scenario, checked)
    fine = run(scenario, checked, master="gauss-seidel", step=1e-3 / 8)
    o = adaptive.outcome
    assert o.complete and o.rejected_steps > 10 and o.steps > 100
    t = adaptive.time
    assert np.all(np.diff(t) > 0)  # a rejected step leaves no row behind
    assert np.any(t == 1.0)  # it lands on the event
    h = np.diff(t)
    assert h.max() > 20 * h.min()  # the step size follows the manoeuvre
    for name in STATES:
        scale = np.max(np.abs(fine.columns[name]))
        error = abs(adaptive.columns[name][-1] - fine.columns[name][-1])
        assert error <= scenario.atol + scenario.rtol * scale, (name, error)


@pytest.fixture(scope="module")
def loop_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("loop")
    return {
        "gain": build_gain(folder),
        "lag": build_lag(folder),
        "stateless": build_lag(folder, "Stateless", False),
    }


def loop(fmus, lag="lag"):
    E = Endpoint.parse
    return System(
        "loop",
        {"gain": fmus["gain"], "lag": fmus[lag]},
        [Connection(E("gain.y"), E("lag.u")), Connection(E("lag.y"), E("gain.u"))],
    )


def test_adaptive_converges_to_the_analytic_solution_of_a_feedback_loop(loop_fmus):
    from quadcosim.orchestrator.engine.algorithm import Adaptive
    from quadcosim.orchestrator.engine.execution import Execution
    from quadcosim.orchestrator.engine.observer import Recorder

    # lag: y' = (u - y) / tau with u = 1 - y (gain k = -1, bias 1): y = (1 - exp(-2 t / tau)) / 2
    checked = check_system(loop(loop_fmus))
    worst = []
    for rtol in (1e-2, 1e-4, 1e-6):
        recorder = Recorder()
        adaptive = Adaptive(rtol=rtol, atol=1e-9)
        outcome = Execution(checked, adaptive, 0.0, 1.0, 1e-3, observers=[recorder]).run()
        t, c = recorder.columns()
        error = np.abs(c["lag.y"] - 0.5 * (1.0 - np.exp(-2.0 * t / 0.1)))
        assert outcome.complete
        assert error[-1] <= 1e-9 + rtol * 0.5  # it ends within its tolerance
        worst.append(error.max())
    # the tolerance bounds the error of each step (O(H^2)); over the run the error shrinks like sqrt(tol)
    for big, small in zip(worst, worst[1:]):
        assert 0.03 < small / big < 0.3, worst


def test_adaptive_is_refused_with_a_message_when_an_fmu_cannot_roll_back(loop_fmus, tmp_path):
    from quadcosim.orchestrator.engine.algorithm import Adaptive
    from quadcosim.orchestrator.engine.execution import Execution

    checked = check_system(loop(loop_fmus, "stateless"))
    execution = Execution(checked, Adaptive(), 0.0, 1.0, 1e-3)
    with pytest.raises(UserError) as caught:
        execution.run()
    assert str(caught.value) == (
        "master='adaptive' rolls back rejected steps through fmi2GetFMUstate/fmi2SetFMUstate, which lag "
        "(Stateless.fmu) does not offer (canGetAndSetFMUstate is false); "
        "use master='gauss-seidel' or 'jacobi'"
    )
    assert (caught.value.option, caught.value.value) == ("master", "adaptive")
    assert all(slave._fmu is None for slave in execution.slaves.values())  # and every instance was freed


def test_fmu_state_round_trip_restores_outputs(loop_fmus):
    from quadcosim.orchestrator.fmi.instance import open_instance
    from quadcosim.orchestrator.systems.system import check_system as check

    info = check(loop(loop_fmus)).infos["lag"]
    slave = open_instance("lag", info)
    try:
        slave.instantiate(0.0, 1.0)
        slave.set_value("u", 1.0)
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        slave.do_step(0.0, 0.01)
        saved, y_saved = slave.get_state(), slave.get_value("y")
        slave.do_step(0.01, 0.05)
        assert slave.get_value("y") != y_saved
        slave.set_state(saved, 0.01)
        assert slave.get_value("y") == y_saved and slave.time == 0.01
        slave.free_state(saved)
    finally:
        slave.free()


def test_the_adaptive_step_lands_on_the_stop_time(checked):
    scenario = dataclasses.replace(load_scenario("hover"), master="adaptive", stop_time=0.37)
    result = run(scenario, checked)
    assert result.outcome.complete and result.time[-1] == 0.37
    assert result.passed
