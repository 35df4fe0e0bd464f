"""The monolithic reference solution: analytic cases, events, errors."""

import math

import numpy as np
import pytest

from quadcosim.components.controller import Controller
from quadcosim.components.rigid_body import euler_angles
from quadcosim.components.trim import phase_map
from quadcosim.verification.reference import SettingError, configure, solve_reference

OPEN_LOOP = {f"controller.{k}": 0.0 for k in ("Kp1", "Kd1", "Kp2", "Kd2", "Kp3", "Kd3")}


def test_free_fall_matches_the_analytic_solution(params):
    settings = dict(OPEN_LOOP, **{"controller.U4_trim": 0.0})
    t = np.linspace(0.0, 5.0, 51)
    r = solve_reference(settings, t)
    m, g, k = params.m, params.g, params.t_ad
    v = -(m * g / k) * (1.0 - np.exp(-k * t / m))
    assert np.max(np.abs(r["body.vz"] - v)) < 1e-8
    assert np.all(r["propulsion.w1"] == 0.0)


def test_hover_trim_stays_put(params):
    settings = {"body.z0": 1.0, **{f"propulsion.w{i}_0": params.hover_speed for i in range(1, 5)}}
    r = solve_reference(settings, np.linspace(0.0, 10.0, 11))
    assert np.max(np.abs(r["body.z"] - 1.0)) < 1e-9
    assert np.max(np.abs(r["body.phi"])) < 1e-12


def test_an_event_changes_the_reference_and_the_controller_follows(params):
    settings = {"body.z0": 1.0, **{f"propulsion.w{i}_0": params.hover_speed for i in range(1, 5)}}
    r = solve_reference(settings, np.linspace(0.0, 4.0, 401), events=[(1.0, {"controller.phi_ref": 0.1})])
    assert abs(r["body.phi"][100]) < 1e-12  # nothing happens before the event
    assert r["body.phi"][-1] == pytest.approx(0.1, abs=2e-3)


def test_the_initial_state_is_the_one_asked_for():
    setup = configure({"body.phi0": 0.1, "body.theta0": -0.2, "body.psi0": 0.3, "body.z0": 2.0})
    assert euler_angles(setup.y0) == pytest.approx((0.1, -0.2, 0.3), abs=1e-15)
    assert setup.y0[2] == 2.0


def test_unknown_settings_are_named():
    with pytest.raises(SettingError, match="body.mass: not a variable"):
        configure({"body.mass": 1.0})
    with pytest.raises(SettingError, match="wing.x"):
        configure({"wing.x": 1.0})


@pytest.mark.slow
def test_hover_recovery_settles_like_the_docs_say(params):
    d = math.radians(10)
    settings = {
        "body.z0": 1.0,
        "body.phi0": d,
        "body.theta0": d,
        "body.psi0": d,
        **{f"propulsion.w{i}_0": params.hover_speed for i in range(1, 5)},
    }
    t = np.linspace(0.0, 10.0, 10001)
    phi = solve_reference(settings, t)["body.phi"]
    outside = np.nonzero(np.abs(phi) > 0.02 * d)[0]
    settling = t[outside[-1] + 1]
    assert 0.3 < settling < 1.0


def test_the_propulsion_settings_follow_the_model_count_of_the_parameters(params):
    fewer = params.replace(models=params.models[:5])
    setup = configure({"propulsion.K5": 600.0, "propulsion.V_max": 0.0}, fewer)
    assert setup.loop.propulsion.K[4] == 600.0 and setup.loop.propulsion.V_max == 0.0
    with pytest.raises(SettingError, match="propulsion.K6: not a variable the reference models"):
        configure({"propulsion.K6": 600.0}, fewer)


def test_values_not_set_are_the_fmus_start_values(params):
    loop = configure({"body.m": 0.6}).loop
    assert loop.body.params.m == 0.6
    assert loop.controller == Controller.from_parameters(params)  # the Controller FMU's starts
    assert loop.propulsion.phase_map == phase_map(params)  # the Propulsion FMU's starts
