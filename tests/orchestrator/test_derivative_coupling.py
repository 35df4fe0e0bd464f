"""The derivative coupling (`--coupling derivatives`): connections passed as ramps where both ends
can, against the reference solution and against the constant coupling.

What a plausible bug would break here: a ramp passed where one end cannot take it (the FMI 3.0
blocks declare no derivatives here), a rate from the wrong source or of the wrong sign (the
order falls back to one, or the run leaves the reference), a derivative that is not refreshed
each step (the same), a kernel operation that differs from the Python path (bit for bit below),
or a master that accepts a coupling it cannot do.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

import quadcosim
from quadcosim.fmus.build import ensure_built
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.results.report import describe
from quadcosim.orchestrator.runs.prepare import RunOptions, load_system, prepare
from quadcosim.orchestrator.runs.run import execute
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR
from tests.support.kernel import both
from tests.support.runs import true_errors

#: The hover recovery's transient, where its largest attitude error lies (at about 0.09 s).
STOP = 0.5
STEPS = (2e-3, 1e-3, 5e-4)


def attitude_error(master: str, coupling: str, step: float, checked) -> float:
    """Largest attitude error [rad] of the hover recovery up to STOP against the reference."""
    scenario = load_scenario("hover-recovery", QUADROTOR)
    options = RunOptions(step=step, stop=STOP, master=master, coupling=coupling)
    prepared = prepare(scenario, options, checked, QUADROTOR)
    result = execute(prepared)
    assert result.complete, result.error
    return true_errors(prepared, result)["attitude [rad]"]


@pytest.fixture(scope="module")
def errors():
    """master -> coupling -> the attitude error at each of STEPS."""
    checked = load_system(RunOptions(), QUADROTOR, load_scenario("hover-recovery", QUADROTOR))
    return {
        master: {
            c: [attitude_error(master, c, h, checked) for h in STEPS] for c in ("constant", "derivatives")
        }
        for master in ("gauss-seidel", "jacobi")
    }


@pytest.mark.slow
def test_gauss_seidel_with_derivatives_is_second_order(errors):
    e = errors["gauss-seidel"]["derivatives"]
    orders = [math.log2(a / b) for a, b in zip(e, e[1:])]
    assert min(orders) >= 1.8, orders
    c = errors["gauss-seidel"]["constant"]
    assert max(math.log2(a / b) for a, b in zip(c, c[1:])) < 1.2  # the constant coupling: first order


@pytest.mark.slow
@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_at_a_step_of_1_ms_derivatives_are_more_accurate_than_constant_values(errors, master):
    constant, derivatives = errors[master]["constant"][1], errors[master]["derivatives"][1]
    assert derivatives < constant / 1.8, (constant, derivatives)


@pytest.mark.slow
def test_jacobi_with_derivatives_leaves_the_limit_cycle_of_2_ms(errors):
    """At 2 ms the constant Jacobi coupling ends in a limit cycle at the voltage clamps (an
    attitude error of 3e-2 rad); extrapolated ramps keep it on the reference."""
    constant, derivatives = errors["jacobi"]["constant"][0], errors["jacobi"]["derivatives"][0]
    assert constant > 1e-2 and derivatives < 2e-3, (constant, derivatives)


def test_the_ramps_are_the_connections_both_ends_can_pass_and_a_run_says_so():
    result = quadcosim.run("hover-recovery", stop=0.05, coupling="derivatives")
    ramps = result.settings["ramps"]
    assert result.settings["coupling"] == "derivatives"
    assert {r.split(" -> ")[1].split(".")[0] for r in ramps} == {"propulsion", "body", "controller"}
    assert "controller.V1 -> propulsion.V1" in ramps and "propulsion.w4 -> body.w4" in ramps
    assert "body.phi -> controller.phi" in ramps
    held = quadcosim.run("hover-recovery", stop=0.05)
    assert held.settings["coupling"] == "constant" and held.settings["ramps"] == []
    assert "  coupling derivatives: 14 connections passed as ramps" in describe(result, {})
    assert "coupling" not in describe(held, {})


def test_an_fmu_without_derivatives_keeps_constant_inputs_at_its_ports_only():
    """The FMI 3.0 propulsion declares neither input interpolation nor output derivatives here:
    its four voltages and four speeds are held, the body's states still reach the controller as
    ramps."""
    propulsion = ensure_built(fmi=3)["Propulsion"]
    result = quadcosim.run(
        "hover-recovery", stop=0.2, coupling="derivatives", replace={"propulsion": propulsion}
    )
    assert result.complete
    ramps = result.settings["ramps"]
    assert ramps and all("propulsion" not in r for r in ramps)
    assert all(r.startswith("body.") and " -> controller." in r for r in ramps)


@pytest.mark.slow
def test_with_no_connection_both_ends_can_pass_derivatives_equal_constant_values_bit_for_bit():
    replace = {instance: path for instance, path in zip(("propulsion", "body", "controller"),
               (ensure_built(fmi=3)[n] for n in ("Propulsion", "RigidBody", "Controller")))}  # fmt: skip
    derivatives = quadcosim.run("hover-recovery", stop=0.2, coupling="derivatives", replace=replace)
    constant = quadcosim.run("hover-recovery", stop=0.2, replace=replace)
    assert derivatives.settings["ramps"] == []
    for column in constant.columns:
        assert derivatives[column].tobytes() == constant[column].tobytes(), column


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_the_kernel_steps_derivatives_as_the_python_path_bit_for_bit(monkeypatch, calls, master):
    result = both(
        monkeypatch,
        calls,
        lambda: quadcosim.run("hover-recovery", stop=0.3, master=master, coupling="derivatives"),
    )
    assert result.complete and result.settings["ramps"]


def test_step_multiples_keep_their_connections_held(monkeypatch, calls):
    """A step multiple is a sample and hold: only the connections between instances that step at
    every macro step are ramps (here propulsion -> body), on both paths alike."""
    run = lambda: quadcosim.run(  # noqa: E731
        "hover-recovery", stop=0.301, coupling="derivatives", multiples={"controller": 4}
    )
    result = both(monkeypatch, calls, run)
    assert result.complete and result.time[-1] == pytest.approx(0.301)
    assert set(result.settings["ramps"]) == {f"propulsion.w{i} -> body.w{i}" for i in range(1, 5)}


def test_a_simulation_with_derivatives_restores_its_state_and_steps_on_alike():
    sim = quadcosim.Simulation.from_scenario("hover-recovery", coupling="derivatives", stop=0.2)
    sim.advance(0.05)
    saved = sim.get_state()
    sim.advance(0.1)
    first = [sim.get(name) for name in ("body.phi", "propulsion.w1", "controller.V1")]
    sim.set_state(saved)
    sim.advance(0.1)
    assert [sim.get(name) for name in ("body.phi", "propulsion.w1", "controller.V1")] == first
    sim.free_state(saved)
    sim.close()


def test_the_adaptive_master_refuses_derivatives_in_one_line():
    with pytest.raises(UserError, match="master='adaptive' holds every input constant"):
        quadcosim.run("hover-recovery", master="adaptive", coupling="derivatives")
    with pytest.raises(UserError, match="coupling='linear': expected one of constant, derivatives"):
        quadcosim.run("hover-recovery", coupling="linear")
    cli = subprocess.run(
        [sys.executable, "-m", "quadcosim", "run", "hover-recovery", "--master", "adaptive", "--coupling",
         "derivatives", "--no-plot"], capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert cli.returncode == 2 and len(cli.stderr.strip().splitlines()) == 1, cli.stderr
    assert cli.stderr.strip() == (  # the command line says the options as its flags
        "quadcosim: error: --master adaptive holds every input constant over its trial steps: "
        "--coupling derivatives needs --master gauss-seidel or jacobi"
    )
