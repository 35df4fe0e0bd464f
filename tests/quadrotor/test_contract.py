"""The contract of docs/fmu-variables.md: written from the scenarios, and enough to run one."""

from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR
from quadcosim.quadrotor.contract import PAGE, compact, contract, page


def test_the_page_holds_the_contract_of_every_builtin_scenario():
    assert PAGE.read_text() == page(PAGE.read_text()), "run python -m quadcosim.quadrotor.contract"


def test_a_scenario_names_what_it_sets_and_judges_and_its_trim_is_optional():
    named, optional = contract(load_scenario("phase-yaw-rotation", QUADROTOR))
    assert named["body"] == {"r0", "r", "x", "y", "z", "phi", "theta", "psi"}  # set, then judged
    assert named["controller"] == {"Kp3", "Kd3"}
    assert {"w1_0", "phase7_model1"} <= optional["propulsion"] and "U3_ff" in optional["controller"]


def test_numbered_names_are_shortened_to_runs():
    assert compact({"V1", "V2", "V3", "V4", "phase"}) == "`phase`, `V1`..`V4`"
    assert compact({"Kp1", "Kp3"}) == "`Kp1`, `Kp3`" and compact(set()) == "-"
