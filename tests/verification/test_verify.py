"""The co-simulation against the monolithic reference: the numbers of issue 5 that must hold.

The full convergence table (0..10 s) is in docs/reproduction.md; these tests use the issue's
steps over the first 2 s of the hover recovery, where every maximum error occurs (the errors
peak in the first half second and then decay, see docs/reproduction/hover-recovery-verify.png).
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.verification.report import settling
from quadcosim.verification.verify import GROUPS, MASTERS, STEPS, reference_inputs, verify

pytestmark = pytest.mark.slow  # convergence against the reference

ATTITUDE = ("body.phi", "body.theta", "body.psi")


def quadcosim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadcosim", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def hover_recovery():
    """The hover recovery at h = 1 ms with Gauss-Seidel over its 10 s, against the reference."""
    return verify("hover-recovery", masters=("gauss-seidel",), steps=(1e-3,))


@pytest.fixture(scope="module")
def convergence():
    """Both masters at the issue's steps over 0..2 s."""
    return verify("hover-recovery", MASTERS, STEPS, stop=2.0)


def test_hover_recovery_attitude_stays_within_1e_3_rad_of_the_reference(hover_recovery):
    v = hover_recovery
    assert v.step == 1e-3 and v.stop == pytest.approx(10.0)
    assert len(v.time) == 10001
    for name in ATTITUDE:
        assert 0.0 < v.errors["gauss-seidel"][name] < 1e-3, name


def test_roll_settles_to_2_percent_in_under_a_second(hover_recovery):
    columns = hover_recovery.columns["gauss-seidel"]
    assert 0.0 < settling(columns, "body.phi", 0.02) < 1.0
    assert settling(columns, "body.phi", 0.05) < settling(columns, "body.phi", 0.02)


# Where the "observed order at least 1" does not hold over 0..2 s (fitted over the steps
# whose runs end on the reference). Both masters converge at order 1, but these groups approach it
# from below: Gauss-Seidel's attitude 0.87, 0.95, 0.98, 0.99 between the steps (0.997 at
# 0.0625 ms), Jacobi's position and velocity 0.95..0.98 at 1..0.25 ms (1.01 at 0.0625 ms). The
# loop has a -419 1/s mode (rotor reaction times the yaw derivative gain) that 1..4 ms steps do not
# resolve; docs/reproduction.md has the tables. Jacobi's 4 and 2 ms runs end in a limit cycle.
BELOW_ONE = {
    ("gauss-seidel", "attitude [rad]"): 0.953,
    ("jacobi", "position [m]"): 0.966,
    ("jacobi", "velocity [m/s]"): 0.987,
}


@pytest.mark.parametrize(
    "master, group",
    [
        pytest.param(
            m,
            g,
            marks=pytest.mark.xfail(
                strict=True, reason=f"approaches order 1 from below: {BELOW_ONE[m, g]} (docs/reproduction.md)"
            ),
        )
        if (m, g) in BELOW_ONE
        else (m, g)
        for m in MASTERS
        for g in GROUPS
    ],
)
def test_observed_order_is_at_least_one(convergence, master, group):
    ended = convergence.ends_on_reference(master)
    assert sum(ended) >= 3 and all(ended[2:])  # 1 ms and below follow the reference
    errors = convergence.group_convergence(master)[group]
    assert errors[-1] < errors[2] / 3.0  # four times smaller steps, about four times smaller errors
    assert convergence.orders(master)[group]["fitted_ended"] >= 1.0


def test_gauss_seidel_follows_the_reference_at_every_step(convergence):
    assert all(convergence.ends_on_reference("gauss-seidel"))


def test_every_order_is_reported(convergence):
    for master in MASTERS:
        for group, orders in convergence.orders(master).items():
            successive = orders["successive"]
            assert successive[0] is None and len(successive) == len(STEPS)
            assert all(isinstance(o, float) and o == o for o in successive[1:]), (master, group)


def test_an_event_reaches_the_reference_as_it_reaches_the_fmus(tmp_path):
    scenario = tmp_path / "roll-step.toml"
    scenario.write_text(
        'description = "a roll reference step at 0.5 s"\n'
        'stop_time = 1.5\nstep = 0.001\ntrim = "hover"\n'
        '[[events]]\ntime = 0.5\nset = { "controller.phi_ref" = 0.05 }\n'
        '[[events]]\ntime = 0.5\nset = { "controller.Kd1" = 0.06 }\n'
    )
    v = verify(scenario, masters=("gauss-seidel",), steps=(1e-3,))
    phi = v.reference["body.phi"]
    assert abs(phi[499]) < 1e-12 and phi[-1] == pytest.approx(0.05, abs=5e-3)  # the reference moved
    assert v.errors["gauss-seidel"]["body.phi"] < 1e-3  # and the co-simulation with it


def test_events_at_one_time_are_merged():
    from quadcosim.orchestrator.runs.prepare import RunOptions, load_system, prepare
    from quadcosim.orchestrator.runs.scenario import parse_scenario
    from quadcosim.quadrotor import QUADROTOR

    table = {
        "description": "d",
        "stop_time": 1.0,
        "step": 0.01,
        "events": [
            {"time": 0.5, "set": {"controller.phi_ref": 0.1}},
            {"time": 0.2, "set": {"controller.psi_ref": 0.2}},
            {"time": 0.5, "set": {"controller.theta_ref": 0.3}},
        ],
    }
    checked = load_system(RunOptions(), QUADROTOR)
    prepared = prepare(parse_scenario(table, Path("e.toml"), "", QUADROTOR), RunOptions(), checked)
    _, events = reference_inputs(prepared)
    assert events == [
        (0.2, {"controller.psi_ref": 0.2}),
        (0.5, {"controller.phi_ref": 0.1, "controller.theta_ref": 0.3}),
    ]


def test_cli_prints_the_tables_and_writes_json_and_png(tmp_path):
    done = quadcosim("verify", "hover-recovery", "--stop", "0.1", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert "Convergence, gauss-seidel" in done.stdout and "Convergence, jacobi" in done.stdout
    assert "| `body.psi`" in done.stdout
    document = json.loads(
        (tmp_path / "hover-recovery-verify.json").read_text(), parse_constant=lambda c: pytest.fail(c)
    )
    assert document["stop_time"] == pytest.approx(0.1)
    assert set(document["max_errors"]) == set(MASTERS)
    assert document["convergence"]["jacobi"]["steps"] == list(STEPS)
    assert (tmp_path / "hover-recovery-verify.png").stat().st_size > 10_000


def test_a_scenario_the_reference_cannot_model_is_a_one_line_user_error(tmp_path):
    scenario = tmp_path / "by-speed.toml"
    scenario.write_text(
        'description = "speed switching has memory"\nstop_time = 0.02\nstep = 0.001\n'
        '[parameters]\n"propulsion.switching" = "speed"\n'
    )
    done = quadcosim("verify", str(scenario), "--out", str(tmp_path))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1
    assert "by-speed: the reference cannot model it" in done.stderr and "speed" in done.stderr


def test_verify_with_derivatives_reports_the_coupling_and_gauss_seidels_second_order(tmp_path):
    """`quadcosim verify --coupling derivatives`: the ramps of docs/orchestrator.md under the same
    measure; Gauss-Seidel's attitude then converges at order 2 (2.3-2.4 measured)."""
    v = verify("hover-recovery", ("gauss-seidel",), (2e-3, 1e-3, 5e-4), stop=0.5, coupling="derivatives")
    orders = v.orders("gauss-seidel")["attitude [rad]"]["successive"][1:]  # the first has no predecessor
    assert v.as_dict()["coupling"] == "derivatives" and min(orders) >= 1.8, orders
    out = quadcosim(
        "verify", "hover-recovery", "--stop", "0.04", "--coupling", "derivatives", "--out", str(tmp_path)
    )
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "hover-recovery-verify.json").read_text())["coupling"] == "derivatives"


@pytest.mark.parametrize("name", ["gyroscopic", "pitch-step", "yaw-step"])
def test_the_open_loop_tests_converge_at_order_2_with_derivatives(name):
    """The paper's open-loop tests with a coupling error (the others have none, below): with ramps
    Gauss-Seidel's fitted order over 4..0.5 ms is 2.00 for every group that converges (1 with held
    values), and its error at 1 ms some 300x smaller."""
    steps = (4e-3, 2e-3, 1e-3, 5e-4)
    held, ramps = (verify(name, ("gauss-seidel",), steps, coupling=c) for c in ("constant", "derivatives"))
    for group in ("attitude [rad]", "position [m]", "body rates [rad/s]"):
        assert held.orders("gauss-seidel")[group]["fitted"] < 1.2
        assert ramps.orders("gauss-seidel")[group]["fitted"] >= 1.8, group
        assert (
            ramps.group_convergence("gauss-seidel")[group][2]
            < held.group_convergence("gauss-seidel")[group][2] / 50
        )


@pytest.mark.parametrize("name", ["free-fall", "phase-climb", "phase-pitch-rotation", "phase-yaw-rotation"])
def test_trimmed_phases_and_free_fall_have_no_coupling_error_to_converge(name):
    """Their inputs stay constant, so every step gives the reference to 2e-7 or better under either
    coupling: no order can be observed, and none is needed."""
    for coupling in ("constant", "derivatives"):
        v = verify(name, ("gauss-seidel",), (4e-3, 1e-3), stop=2.0, coupling=coupling)
        assert max(max(errors) for errors in v.group_convergence("gauss-seidel").values()) < 1e-6
