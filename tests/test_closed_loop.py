"""Closed-loop re-planning: equals the open loop without errors, holds what it is asked.

Tolerances in physical units. The final spin under ``hold = "length"`` is checked
against angular momentum; the identified reel lag and cable stiffness against the
plant's; the compiled segment programs against the vectorised law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from closed_loop_reference import plan_programs

from tetherdeploy import Scenario, design, simulate
from tetherdeploy.core.closed_loop import identify_lag, replan_times
from tetherdeploy.core.deployment_law import segment_programs
from tetherdeploy.core.jets import derivatives
from tetherdeploy.core.pitch_program import pitch_jet
from tetherdeploy.core.replan import final_spin_for_length, replan
from tetherdeploy.errors import ScenarioError
from tetherdeploy.simulation import fly, prepare_flight

BASE = Scenario.default()
D = design(BASE)
CLOSED = BASE.with_overrides({"control.mode": "closed"})
OM = BASE.orbit.rate
G_TOTAL = float(D.programs["gravity_integral"][-1])


def _pair(errors=None, scenario=BASE):
    return (fly(prepare_flight(scenario, mode="open", design=D), errors),
            fly(prepare_flight(scenario, mode="closed", design=D), errors))


def test_closed_loop_without_errors_equals_open_loop():
    op, cl = _pair()
    a, b = op.summary(), cl.summary()
    # Tolerance: the closed loop restarts the integrator every 0.1 s (rtol = 1e-10).
    dep = op.time <= 50.0
    assert np.max(np.abs(cl.length[dep] - op.length[dep])) < 1e-7  # m
    assert np.max(np.abs(cl.pitch[dep] - op.pitch[dep])) < 1e-8  # rad
    assert abs(b["final_length_mean"] - a["final_length_mean"]) < 1e-8  # m
    assert abs(b["spin_rate_mean"] - a["spin_rate_mean"]) < 1e-9  # rad/s
    assert abs(b["pitch_error_at_end"]) < 1e-9  # rad
    assert b["max_tension"] == pytest.approx(a["max_tension"], rel=1e-9)
    assert b["slack_events"] == a["slack_events"] == 0
    assert b["replans"] == len(replan_times(10.0, 50.0, 1.0)) == 490
    assert cl.report.max_command_jump < 1e-9  # m
    assert b["follows_design"]


def test_hold_length_with_a_spin_error():
    """+1 % spin: the final length is held and the spin is what momentum allows."""
    w0 = 15.0 * 1.01
    f = simulate(CLOSED, errors={"spin_rate": 0.01}, design=D)
    s = f.summary()
    assert abs(s["final_length_error"]) < 1e-6  # m (measured: 1e-7; ten times that)
    expect = final_spin_for_length(w0, 4.0, D.scalars["final_length"], OM, G_TOTAL)
    assert s["final_spin_target"] == pytest.approx(expect, abs=1e-7)
    assert abs(s["spin_rate_mean"] - expect) < 1e-4  # rad/s (ripple ~1e-6)
    assert abs(s["pitch_error_at_end"]) < 1e-6  # rad: aligned with 2 pi n
    assert s["slack_events"] == 0
    # The open loop misses the alignment by radians.
    assert abs(simulate(BASE, errors={"spin_rate": 0.01}, design=D).summary()
               ["pitch_error_at_end"]) > 1.0


def test_hold_spin_with_a_spin_error_lets_the_length_follow():
    s = CLOSED.with_overrides({"control.hold": "spin"})
    f = simulate(s, errors={"spin_rate": 0.01}, design=D).summary()
    assert abs(f["spin_rate_mean"] - 1.0) < 1e-4  # rad/s
    want = 4.0 * math.sqrt((OM + 15.15) / (OM + 1.0)) * math.exp(-G_TOTAL)
    assert abs(f["final_length_mean"] - want) < 1e-3  # m
    assert f["final_length_mean"] > D.scalars["final_length"] + 0.05


@pytest.mark.parametrize("lag", [0.02, 0.1])
def test_reel_lag_is_identified_and_led(lag):
    op, cl = _pair({"reel_lag": lag})
    assert cl.report.lag_estimate == pytest.approx(lag, rel=1e-6)
    a, b = op.summary(), cl.summary()
    assert abs(b["pitch_error_at_end"]) < 1e-6 < abs(a["pitch_error_at_end"])
    assert abs(b["final_length_error"]) < 1e-4  # m
    assert b["max_length_deviation"] < 0.01  # m: the lead pays out the plan


def test_stiffness_error_is_identified():
    op, cl = _pair({"stiffness": -0.12})
    assert cl.report.stiffness_estimate == pytest.approx(2.6e5 * 0.88, rel=1e-9)
    # The push-off rings the cable (pre-stretched for the nominal stiffness) and nothing
    # damps it: late in the deployment it slackens the cable in both loops.
    assert op.summary()["slack_events"] > 0 and cl.summary()["slack_events"] > 0
    s = BASE.with_overrides({"control.tension_feedback": 1e-3})
    damped = fly(prepare_flight(s, mode="closed", design=D), {"stiffness": -0.12})
    assert damped.report.stiffness_estimate == pytest.approx(2.6e5 * 0.88, rel=1e-6)
    assert damped.summary()["slack_events"] == 0
    assert abs(damped.summary()["pitch_error_at_end"]) < 1e-6  # rad


def test_combined_errors_with_tension_feedback():
    s = BASE.with_overrides({"control.tension_feedback": 1e-3})
    errors = {"spin_rate": -0.012, "pitch": 0.0367, "roll": 0.0045, "roll_rate": -0.0342,
              "stiffness": -0.1212, "mass_mismatch": 0.0359, "reel_lag": 0.0197}
    f = fly(prepare_flight(s, mode="closed", design=D), errors).summary()
    assert f["status"] == 0 and f["slack_events"] == 0
    assert abs(f["pitch_error_at_end"]) < 1e-3  # rad
    assert abs(f["final_length_error"]) < 1e-3  # m
    assert f["final_length_amplitude"] < 1e-3  # m


def test_replanning_reports_plans_beyond_the_reel_speed_limit():
    """A reel limited to the design's own top speed refuses the plans that need more."""
    s = BASE.with_overrides({"reel.max_speed": 0.8})
    f = fly(prepare_flight(s, mode="closed", design=design(s))).summary()
    assert f["replans_rejected"] > 0 and math.isfinite(f["first_rejected_time"])
    assert any("re-planning could not respect the reel speed limit" in m
               for m in f["misses"])


def test_measurement_noise_is_drawn_from_the_seed():
    s = BASE.with_overrides({"control.noise_pitch": 1e-4, "control.noise_spin_rate": 1e-4,
                             "control.noise_length": 1e-4})
    s = s.with_overrides({"control.mode": "closed"})
    a = simulate(s, seed=1, design=D).numbers()
    b = simulate(s, seed=1, design=D).numbers()
    c = simulate(s, seed=2, design=D).numbers()
    assert a == b
    assert a["pitch_error_at_end"] != c["pitch_error_at_end"]
    assert abs(a["pitch_error_at_end"]) < 1e-3  # rad: noise of 1e-4 rad is re-planned out
    # The same noise on an open-loop run measures nothing: refused, not ignored.
    with pytest.raises(ScenarioError, match="control.noise_pitch = 0.0001 is not allowed: "
                       "it applies to closed-loop re-planning only"):
        simulate(s.with_overrides({"control.mode": "open"}), design=D)


def test_identify_lag():
    v = np.linspace(0.1, 0.8, 30)
    assert identify_lag(0.03 * v, v, 0.0) == pytest.approx(0.03, rel=1e-12)
    assert identify_lag(0.01 * np.cos(40.0 * v), v, 0.5) == 0.5  # not a lag: refused
    assert identify_lag(np.zeros(5), np.zeros(5), 0.2) == 0.2  # at rest: kept
    assert identify_lag(np.full(30, 0.0), v, 0.2) == 0.0  # an ideal reel


@pytest.mark.parametrize("t_k", [0.0, 20.0, 45.0])
def test_compiled_segment_programs_equal_the_law(t_k):
    e = D.evaluate(np.array([t_k]))
    jerk = derivatives(pitch_jet(D.coefficients, np.array([t_k]), 3))[3, 0]
    plan = replan(t_k, e["pitch"][0], e["spin_rate"][0] * 1.01, e["length"][0],
                  e["length_rate"][0], jerk, turns=70.0, duration=50.0, omega=OM,
                  final_spin_rate=1.0, final_length=D.scalars["final_length"], hold="length")
    s = np.linspace(0.0, 50.0 - t_k, 101)
    ref = plan_programs(plan, s, omega=OM, reduced_mass=5.0, axial_stiffness=2.6e5)
    got = segment_programs(plan.coefficients, s, omega=OM, initial_length=plan.initial_length,
                           initial_spin_rate=plan.initial_spin_rate, reduced_mass=5.0,
                           axial_stiffness=2.6e5)
    for k, tol in (("reel_length", 1e-12), ("reel_speed", 1e-13), ("reel_accel", 1e-12),
                   ("tension", 1e-9), ("tension_rate", 1e-10), ("length", 1e-12)):
        np.testing.assert_allclose(got[k], ref[k], rtol=0, atol=tol, err_msg=k)
    fine = np.linspace(0.0, 0.1, 1001)
    near = segment_programs(plan.coefficients, fine, omega=OM,
                            initial_length=plan.initial_length,
                            initial_spin_rate=plan.initial_spin_rate, reduced_mass=5.0,
                            axial_stiffness=2.6e5)
    np.testing.assert_allclose(near["reel_jerk"][1:-1],
                               np.gradient(near["reel_accel"], fine)[1:-1], rtol=0,
                               atol=1e-4 * np.max(np.abs(near["reel_jerk"])) + 1e-9)


def test_bad_closed_loop_options_are_one_line_errors():
    with pytest.raises(ScenarioError, match="replan_stop = 60"):
        prepare_flight(BASE, mode="closed", design=D, replan_stop=60.0)
    with pytest.raises(ScenarioError, match="length_rate = 'x'"):
        prepare_flight(BASE, mode="closed", design=D, length_rate="x")
    with pytest.raises(ScenarioError, match="mode = 'half'"):
        prepare_flight(BASE, mode="half", design=D)
    with pytest.raises(ScenarioError, match="control.hold"):
        BASE.with_overrides({"control.hold": "both"})
    with pytest.raises(ScenarioError, match="control.replan_rate"):
        BASE.with_overrides({"control.replan_rate": 0})
