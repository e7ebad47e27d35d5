"""design(): conservation laws, limits, diagnostics, feasibility, properties."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from scenario_strategies import scenarios

from tetherdeploy import Scenario, SingularLawError, design, design_batch
from tetherdeploy.core.pitch_program import closed_form_coefficients, spin_zero_crossing
from tetherdeploy.feedforward import CableModelError

BASE = Scenario.default()
NO_GRAVITY = BASE.with_overrides({"orbit.mu": 0.0})


def test_no_gravity_final_length_from_angular_momentum():
    d = design(NO_GRAVITY)
    w0, wF = 15.0, 1.0
    assert abs(d.scalars["final_length"] / 4.0 - math.sqrt(w0 / wF)) < 1e-12
    # and K = m* L^2 theta' is constant all along
    K = d.angular_momentum
    assert np.max(np.abs(K / K[0] - 1)) < 1e-12


def test_with_gravity_close_to_angular_momentum_estimate():
    d = design(BASE)
    om = BASE.orbit.rate
    est = 4.0 * math.sqrt((om + 15.0) / (om + 1.0))
    assert abs(d.scalars["final_length"] - est) / est < 1e-5


@pytest.mark.parametrize("turns", [55.0, 70.0, 85.0])
def test_energy_balance_reel_work_equals_kinetic_energy_drop(turns):
    d = design(NO_GRAVITY.with_overrides({"deployment.turns": turns}))
    m = 5.0
    ke = 0.5 * m * (d.length_rate**2 + d.length**2 * d.spin_rate**2)
    assert abs(d.scalars["reel_work"] - (ke[0] - ke[-1])) < 1e-6 * ke[0]
    # independent of the route: 1/2 m* (L0^2 w0^2 - LF^2 wF^2)
    LF = d.scalars["final_length"]
    assert abs(d.scalars["reel_work"] - 0.5 * m * (16 * 225 - LF**2)) < 1e-6 * ke[0]


def test_tension_matches_equation_20_and_limits():
    d = design(BASE)
    om = BASE.orbit.rate
    W = om + d.spin_rate
    T = 5.0 * (-d.length_accel + d.length * (W**2 + 3 * om**2 * np.cos(d.pitch) ** 2 - om**2))
    np.testing.assert_allclose(d.tension, T, rtol=1e-11)
    # rigid-body limits at both ends (L'' = 0): T = m* L (omega + theta')^2 + gravity
    assert abs(d.scalars["initial_tension"] - 5.0 * 4.0 * ((om + 15) ** 2 + 2 * om**2)) < 1e-9
    LF = d.scalars["final_length"]
    assert abs(d.scalars["final_tension"] - 5.0 * LF * ((om + 1) ** 2 + 2 * om**2)) < 1e-6


def test_reel_command_and_elongation():
    d = design(BASE)
    EF = 2.6e5
    np.testing.assert_allclose(d.reel_length * (1 + d.tension / EF), d.length, rtol=1e-14)
    np.testing.assert_allclose(d.elongation, d.tension * d.reel_length / EF, rtol=1e-12)
    assert 0.05 < d.scalars["max_elongation"] < 0.09  # "several centimetres"


def test_gravity_torque_and_momentum_definitions():
    d = design(BASE)
    om = BASE.orbit.rate
    M = -3 * om**2 * 5.0 * d.length**2 * np.sin(d.pitch) * np.cos(d.pitch)
    np.testing.assert_allclose(d.gravity_torque, M, rtol=1e-10, atol=1e-15)
    # dK/dt = M (the law is built from the pitch equation): central differences
    t, h = np.linspace(1.0, 49.0, 97), 1e-4
    dK = (d.evaluate(t + h)["angular_momentum"] - d.evaluate(t - h)["angular_momentum"]) / (2 * h)
    np.testing.assert_allclose(dK, d.evaluate(t)["gravity_torque"], rtol=0, atol=1e-5 * np.max(
        np.abs(M)) + 1e-8)


def test_retrieval_and_overshoot_against_fine_sampling():
    s = BASE.with_overrides({"deployment.turns": 85.0})
    d = design(s)
    fine = design(s, samples=200_001)
    r_fine = np.sum(np.maximum(0.0, -np.diff(fine.length)))
    assert d.scalars["retrieval_length"] > 0.05
    assert abs(d.scalars["retrieval_length"] - r_fine) < 1e-7
    s45 = BASE.with_overrides({"deployment.turns": 45.0})
    d45, f45 = design(s45), design(s45, samples=200_001)
    assert abs(d45.scalars["overshoot"] - (f45.length.max() - f45.length[-1])) < 1e-7


def test_infeasible_design_reports_violations_with_numbers():
    d = design(BASE.with_overrides({"deployment.turns": 45, "limits.max_reel_speed": 1.0}))
    assert not d.feasible
    text = " ".join(d.violations)
    assert "retrieve" in text and "limits.retrieval_tolerance" in text
    assert "reel speed" in text and "limits.max_reel_speed = 1 m/s" in text
    assert "t = " in text
    s = d.summary()
    assert s["feasible"] is False and len(s["violations"]) == 2


def test_tension_limits_reported():
    d = design(BASE.with_overrides({"limits.max_tension": 4000, "limits.min_tension": 100}))
    text = " ".join(d.violations)
    assert "above limits.max_tension = 4000 N" in text
    assert "below limits.min_tension = 100 N" in text


def test_singular_law_raises_with_time():
    with pytest.raises(SingularLawError, match=r"reaches zero at t = \d+\.\d+ s"):
        design(BASE.with_overrides({"deployment.turns": 10}))


def test_batch_equals_single_designs_and_keeps_going_on_singular_points():
    turns = [10.0, 45.0, 70.0, 88.0]
    scen = [BASE.with_overrides({"deployment.turns": n}) for n in turns]
    out = design_batch(scen)
    assert out["status"].tolist() == [2, 1, 0, 1]
    assert "singular" in out["reason"][0] and out["reason"][2] == ""
    assert np.isnan(out["final_length"][0])
    for i, s in enumerate(scen[1:], start=1):
        d = design(s)
        for k, v in d.summary().items():
            if isinstance(v, float):
                assert out[k][i] == pytest.approx(v, rel=1e-13, abs=1e-13), k


def test_summary_keys_are_the_cli_contract():
    keys = set(design(BASE).summary())
    assert {
        "final_length", "initial_tension", "final_tension", "min_tension", "max_tension",
        "max_elongation", "max_reel_speed", "retrieval_length", "overshoot", "reel_work",
        "pitch_coefficients", "feasible", "violations",
    } <= keys




@settings(max_examples=40, deadline=None)
@given(scenarios)
def test_properties_over_random_valid_scenarios(s):
    om = s.orbit.rate
    d = s.deployment
    c = closed_form_coefficients(d.initial_spin_rate, d.final_spin_rate, d.turns,
                                 d.duration, om)
    if spin_zero_crossing(c, om, d.duration) is not None:
        with pytest.raises(SingularLawError):
            design(s)
        return
    try:
        des = design(s)
    except CableModelError as exc:  # |T| >= EF somewhere: outside the cable model
        ef = s.tether.axial_stiffness
        assert exc.scalars["max_tension"] >= ef or exc.scalars["min_tension"] <= -ef
        assert "linear-elastic cable model" in str(exc)
        return
    summ = des.summary()
    for k, v in summ.items():
        if isinstance(v, float):
            assert math.isfinite(v), k
    assert np.all(des.length > 0)
    assert abs(des.length_rate[0]) < 1e-8 * d.initial_length * d.initial_spin_rate
    # angular momentum sets the final length to within the gravity-torque correction,
    # bounded by integral |3 omega^2 sin 2theta / (4 (omega + theta'))| dt
    est = d.initial_length * math.sqrt((om + d.initial_spin_rate) / (om + d.final_spin_rate))
    bound = 3 * om**2 * d.duration / (4 * np.min(np.abs(om + des.spin_rate)))
    # plus rounding: theta'(T_F) sums terms up to `cond` times larger than itself (7000
    # for T = 11 s, w0 = 3 rad/s, wF = 0.06 rad/s), and ln L_F carries half its error
    cond = sum(abs(i * c[i] * d.duration ** (i - 1)) for i in range(1, 8)) / abs(
        om + d.final_spin_rate)
    rounding = 1e-12 + 8 * np.finfo(float).eps * cond
    assert abs(math.log(summ["final_length"] / est)) <= bound * (1 + 1e-9) + rounding
    assert summ["feasible"] == (not summ["violations"])
    assert summ["retrieval_length"] >= 0 and summ["overshoot"] >= 0
    assert summ["overshoot"] <= summ["retrieval_length"] + 1e-9
