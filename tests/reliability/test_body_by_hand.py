"""RigidBody.fmu against cases solved by hand, and a body with Ix != Iy against the reference.

The gyroscopic term and `gyro_torque` are shared by the FMU and the reference solution (both use
quadcosim/components/rigid_body.py), and the default inertia has Ix = Iy: a flipped sign, a doubled torque
or Ix and Iy swapped agree with the reference in every default scenario. Here they cannot.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadcosim.api import load_scenario
from quadcosim.fmus.build import ensure_built
from quadcosim.orchestrator.engine.execution import Instances
from quadcosim.orchestrator.fmi.fmu import read_fmu
from quadcosim.verification.convergence import STATES, max_errors
from quadcosim.verification.verify import cosimulate, group_errors, reference_for

#: Rotors 1 and 3 at 400 rad/s, 2 and 4 at 300: no roll or pitch torque (T1 = T3, T2 = T4), a net
#: rotor speed Omega = w1 - w2 + w3 - w4 = 200 rad/s; no yaw torque (d tiny) and no drag.
SPEEDS = (400.0, 300.0, 400.0, 300.0)
BODY = {"Ix": 6e-3, "Iy": 9e-3, "Iz": 1.1e-2, "Jr": 1e-3, "d": 1e-15, "r_ad": 0.0, "p0": 0.2, "q0": -0.1}


@pytest.fixture(scope="module")
def spinning():
    """(time, p, q, gyro_torque) of the body stepped by 1 ms for 0.1 s, rotor speeds held."""
    info = read_fmu(ensure_built()["RigidBody"])
    instances = Instances()
    body = instances.acquire("body", info, 0.0, 1.0)
    try:
        for name, value in BODY.items():
            body.set_value(name, value)
        for i, w in enumerate(SPEEDS, start=1):
            body.set_value(f"w{i}", w)
        body.enter_initialization_mode()
        body.exit_initialization_mode()
        rows, t, h = [], 0.0, 1e-3
        for k in range(100):
            body.do_step(t, h)
            t = (k + 1) * h
            rows.append((t, body.get_value("p"), body.get_value("q"), body.get_value("gyro_torque")))
    finally:
        instances.release(body)
    return np.array(rows).T


def test_the_gyroscopic_term_turns_the_rates_as_derived_by_hand(spinning):
    """With r = 0 and no torques, Euler's equations with the rotors' momentum H = Jr Omega along
    body z are Ix p' = -H q, Iy q' = H p (from -w x [0, 0, H]): the rates turn at
    omega = H / sqrt(Ix Iy), p = p0 cos(omega t) - q0 sqrt(Iy / Ix) sin(omega t),
    q = q0 cos(omega t) + p0 sqrt(Ix / Iy) sin(omega t)."""
    t, p, q, _ = spinning
    H = BODY["Jr"] * (SPEEDS[0] - SPEEDS[1] + SPEEDS[2] - SPEEDS[3])
    Ix, Iy, p0, q0 = BODY["Ix"], BODY["Iy"], BODY["p0"], BODY["q0"]
    omega = H / math.sqrt(Ix * Iy)  # 27.2 rad/s: a quarter turn over the 0.1 s
    expected_p = p0 * np.cos(omega * t) - q0 * math.sqrt(Iy / Ix) * np.sin(omega * t)
    expected_q = q0 * np.cos(omega * t) + p0 * math.sqrt(Ix / Iy) * np.sin(omega * t)
    assert p == pytest.approx(expected_p, abs=2e-5)  # the r the Euler coupling (Iy - Ix) p q leaves
    assert q == pytest.approx(expected_q, abs=2e-5)
    assert q[0] > q0  # q' = H p / Iy > 0 at the start: the sign of the term


def test_gyro_torque_is_jr_omega_times_the_rates(spinning):
    """|Jr Omega (q, -p, 0)| = Jr |Omega| sqrt(p^2 + q^2): 0.2 N m s times the rates (0.2236 rad/s
    at the start)."""
    _, p, q, torque = spinning
    H = BODY["Jr"] * (SPEEDS[0] - SPEEDS[1] + SPEEDS[2] - SPEEDS[3])
    assert H == pytest.approx(0.2)
    assert torque == pytest.approx(H * np.hypot(p, q), rel=1e-12)
    assert torque[0] == pytest.approx(0.2 * math.hypot(0.2, -0.1), rel=1e-2)  # the rates turn, |w| hardly


#: Largest errors against the reference in the hover recovery (1 ms, Gauss-Seidel, 2 s) with
#: Iy = 1.5 Ix, measured: attitude 2.4e-4 rad, body rates 0.016 rad/s (as with Ix = Iy). The
#: reference configures the body as the FMU does (quadcosim/fmus/interface): this holds the FMU's own layers.
LIMITS = {"attitude [rad]": 1e-3, "body rates [rad/s]": 0.05}


@pytest.mark.slow
def test_a_body_with_ix_not_iy_follows_the_reference():
    scenario = load_scenario("hover-recovery")
    parameters = {**scenario.parameters, "body.Ix": 6.228e-3, "body.Iy": 1.5 * 6.228e-3}
    run = cosimulate(dataclasses.replace(scenario, parameters=parameters), "gauss-seidel", stop=2.0)
    errors = group_errors(max_errors(run.columns, reference_for(run.prepared, run.result.time), STATES))
    assert all(errors[group] <= limit for group, limit in LIMITS.items()), errors
    assert np.ptp(run.result["body.phi"]) > 0.05 and np.ptp(run.result["body.theta"]) > 0.05  # both axes move
