"""The closed loop in a Kepler orbit: re-planning with the orbit's law.

The slow deployment of tests/test_orbit_flight.py (10 m -> 21 m, 0.02 -> 0.004 rad/s in
1500 s) in the ellipse of eccentricity 0.05 from true anomaly 2 rad, where the orbit
matters (the circle's law ends 0.09 rad off the vertical there), re-planned at 1 Hz
(1499 plans). The compiled pieces are checked against the NumPy law of
:mod:`tetherdeploy.core.orbit_law` and the orbit's closed forms of
:mod:`tetherdeploy.core.orbit_motion`; the hold-length target against angular momentum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tetherdeploy import Scenario, design
from tetherdeploy.core.deployment_law import segment_law
from tetherdeploy.core.orbit_motion import mean_anomaly_at, orbit_state
from tetherdeploy.core.orbit_segment import orbit_jets, segment_law_orbit
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.simulation import PITCH_TOLERANCE, fly, prepare_flight

SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}
ELLIPSE = Scenario.default().with_overrides({**SLOW, "orbit.eccentricity": 0.05,
                                             "orbit.true_anomaly": 2.0,
                                             "control.replan_rate": 1.0})
D = design(ELLIPSE)
T_F = 1500.0
XQ, WQ = np.polynomial.legendre.leggauss(8)


def _orbit(s):
    o = s.orbit
    return (o.eccentricity, math.sqrt(o.mu / o.radius**3),
            mean_anomaly_at(o.eccentricity, o.true_anomaly))


def _segment(s, d, t, t0=0.0):
    out = np.empty((8, t.size))
    dep = s.deployment
    segment_law_orbit(np.asarray(d.coefficients, float), t - t0, t0, *_orbit(s),
                      dep.initial_length, dep.initial_spin_rate, s.tether.end_mass / 2.0,
                      s.tether.axial_stiffness, XQ, WQ, out)
    return out


ROWS = {0: "reel_length", 1: "reel_speed", 2: "reel_accel", 4: "tension",
        5: "tension_rate", 7: "length"}


def test_the_compiled_segment_law_is_the_orbit_law():
    """Against the NumPy law of the design (core/orbit_law.py: other jets, another
    quadrature): measured 7e-16 of each program's scale; 1e-12 asserted. A plan flown
    from a later node (its gravity integral from its start) is the same law."""
    out = _segment(ELLIPSE, D, D.t)
    for row, name in ROWS.items():
        want = D.programs[name]
        assert np.max(np.abs(out[row] - want)) <= 1e-12 * np.max(np.abs(want)), name
    j = D.t.size // 3
    late = np.empty((8, D.t.size - j))
    dep = ELLIPSE.deployment
    segment_law_orbit(np.asarray(D.coefficients, float), D.t[j:], 0.0, *_orbit(ELLIPSE),
                      dep.initial_length, dep.initial_spin_rate, 5.0, 100.0, XQ, WQ, late)
    np.testing.assert_allclose(late, out[:, j:], rtol=1e-12, atol=1e-15)
    # the reel's jerk (the lead of a lagging reel takes it) against the accel's slope
    slope = np.gradient(out[2], D.t)
    assert np.max(np.abs(slope[5:-5] - out[3, 5:-5])) < 1e-3 * np.max(np.abs(out[3]))


def test_on_a_circle_it_is_the_circles_segment_law():
    s = Scenario.default()
    d = design(s)
    out = _segment(s, d, d.t)
    want = np.empty_like(out)
    dep = s.deployment
    segment_law(np.asarray(d.coefficients, float), d.t, s.orbit.rate, dep.initial_length,
                dep.initial_spin_rate, s.tether.end_mass / 2.0, s.tether.axial_stiffness,
                XQ, WQ, want)
    for row in range(8):  # measured 1.4e-15 of the row's scale
        assert np.max(np.abs(out[row] - want[row])) <= 1e-12 * np.max(np.abs(want[row]))


def test_orbit_jets_are_the_orbits_derivatives():
    """nu', nu'', nu''' and mu/r^3 of the jets against orbit_motion's closed forms, and
    the fourth and fifth Taylor coefficients against differences of the third."""
    e, n, M0 = _orbit(ELLIPSE)
    t = np.linspace(0.0, 6000.0, 7)
    o = orbit_state(t, semi_major_axis=ELLIPSE.orbit.radius, eccentricity=e,
                    mu=ELLIPSE.orbit.mu, true_anomaly=ELLIPSE.orbit.true_anomaly)
    nu, k = np.empty(6), np.empty(6)
    for i, ti in enumerate(t):
        orbit_jets(ti, e, n, M0, nu, k)
        assert nu[0] == pytest.approx(o.nu_dot[i], rel=1e-14)
        assert nu[1] == pytest.approx(o.nu_ddot[i], rel=1e-12)
        assert 2.0 * nu[2] == pytest.approx(o.nu_dddot[i], rel=1e-12)
        assert k[0] == pytest.approx(o.gradient[i], rel=1e-14)
        h = 1.0  # s: central differences of nu''' (error h^2 nu^(5) / 6, ~1e-7 relative)
        up, down = np.empty(6), np.empty(6)
        orbit_jets(ti + h, e, n, M0, up, k)
        orbit_jets(ti - h, e, n, M0, down, k)
        assert 24.0 * nu[4] == pytest.approx(6.0 * (up[3] - down[3]) / (2.0 * h), rel=1e-5)


def _fly(mode, errors=None):
    return fly(prepare_flight(ELLIPSE, mode=mode, design=D, model="elastic", t_end=T_F),
               errors)


def test_without_errors_the_closed_loop_flies_the_design():
    """No noise, no errors: every plan is the design from where it is. Measured: 9.5e-12
    m off the design's length over the deployment (the open loop 2.5e-10: the
    integrator's restarts every second, rtol 1e-10, are all that differs), pitch at
    T_F 4e-14 rad off 2 pi n; asserted 100 times that."""
    closed, open_ = _fly("closed"), _fly("open")
    assert closed.report.replans == 1499 and closed.report.rejected == 0
    assert closed.report.max_command_jump < 1e-9  # m
    dep = closed.time <= T_F
    assert np.max(np.abs(closed.length[dep] - closed.design_length[dep])) < 1e-9  # m
    assert np.max(np.abs(closed.length[dep] - open_.length[dep])) < 3e-8  # m
    assert abs(closed.pitch[-1] - 6.0 * math.pi) < 1e-11  # rad
    assert closed.spin_rate[-1] == pytest.approx(0.004, abs=1e-10)
    assert closed.report.final_spin_target == pytest.approx(0.004, abs=1e-12)


@pytest.mark.parametrize("errors", [{"spin_rate": 0.01},
                                    {"spin_rate": -0.01, "stiffness": -0.1,
                                     "reel_lag": 0.02}])
def test_with_errors_the_closed_loop_corrects_them(errors):
    """A push-off spin error (and a stiffness error with a lagging reel): the open loop
    ends 0.2 rad off the vertical; the closed loop aligned (measured 5e-14 and 2.4e-7
    rad) at the design length (1.1e-7 and 2.0e-4 m), within the requirement's
    tolerances."""
    closed, open_ = _fly("closed", errors), _fly("open", errors)
    assert abs(open_.pitch[-1] - 6.0 * math.pi) > 0.15  # rad
    s = closed.summary()
    assert abs(s["pitch_error_at_end"]) < 1e-5 < PITCH_TOLERANCE  # rad
    assert abs(closed.length[-1] - D.scalars["final_length"]) < LENGTH_TOLERANCE  # m
    assert s["slack_events"] == 0 and closed.report.rejected == 0


def test_hold_length_aims_at_the_spin_angular_momentum_allows():
    """+1 % push-off spin: the target is the absolute spin ``nu' + theta'`` carried from
    push-off to the design length by ``psi' L^2 exp(2 G_g)`` (the orbit's rates from
    orbit_motion's closed forms), less ``nu'(T_F)``; the run ends at that spin. Measured:
    the last plan's target 3.8e-6 rad/s off (each plan takes the design's gravity
    integral over the time left, not the one the errors fly: module notes of
    core/replan.py), 1e-5 asserted; the circle's formula (the mean motion for ``nu'``)
    is 8.6e-5 off. The spin flown meets the target to 6e-14 rad/s (1e-10 asserted)."""
    run = _fly("closed", {"spin_rate": 0.01})
    o = orbit_state(np.array([0.0, T_F]), semi_major_axis=ELLIPSE.orbit.radius,
                    eccentricity=0.05, mu=ELLIPSE.orbit.mu, true_anomaly=2.0)
    G = float(D.programs["gravity_integral"][-1])
    r = 10.0 * math.exp(-G) / D.scalars["final_length"]
    want = (o.nu_dot[0] + 0.02 * 1.01) * r * r - o.nu_dot[1]
    target = run.report.final_spin_target
    assert target == pytest.approx(want, abs=1e-5)
    n = math.sqrt(ELLIPSE.orbit.mu / ELLIPSE.orbit.radius**3)
    assert abs((n + 0.02 * 1.01) * r * r - n - want) > 5e-5  # the circle's formula
    assert run.spin_rate[-1] == pytest.approx(target, abs=1e-10)
    assert target - 0.004 > 4e-5  # the error it answers for


# The independent route in the orbit (tests/closed_loop_independent.py with its own
# Kepler orbit: NumPy re-plans, the orbit's law in closed form flown untabulated, scipy's
# DOP853 between re-plans), re-planning every 20 s (75 plans), +1 % spin and +10 %
# stiffness. Measured: 2.3e-8 m, 2.0e-11 rad, 2.7e-11 rad/s; asserted about 20 times.
INDEPENDENT = {"length": 5e-7, "pitch": 4e-10, "spin_rate": 5e-10}


@pytest.mark.slow
def test_closed_loop_in_the_orbit_agrees_with_an_independent_route():
    import closed_loop_independent as independent

    from tetherdeploy.core.closed_loop import replan_times
    from tetherdeploy.simulation import REPLAN_STOP

    rate = 0.05
    s = ELLIPSE.with_overrides({"control.replan_rate": rate})
    errors = {"spin_rate": 0.01, "stiffness": 0.1}
    run = fly(prepare_flight(s, mode="closed", design=D, model="elastic", t_end=T_F), errors)
    assert run.status == 0 and run.report.rejected == 0 and run.report.replans == 75
    names = ["length", "length_rate", "pitch", "spin_rate", "roll", "roll_rate"]
    o = s.orbit
    pieces = independent.fly(
        np.array([run.states[n][0] for n in names]),
        times=replan_times(rate, T_F, REPLAN_STOP), T_F=T_F, omega=o.rate, m_star=5.0,
        EF=100.0 * 1.1, turns=3, final_length=float(D.scalars["final_length"]),
        design_coefficients=D.coefficients,
        reel_length0=float(D.programs["reel_length"][0]),
        tension0=float(D.programs["tension"][0]),
        orbit=independent.Kepler(o.radius, o.eccentricity, o.mu, o.true_anomaly))
    pick = np.linspace(0, run.time.size - 1, 200).astype(int)
    want = independent.at(pieces, run.time[pick])
    for i, name in ((0, "length"), (2, "pitch"), (3, "spin_rate")):
        np.testing.assert_allclose(run.states[name][pick], want[:, i], rtol=0.0,
                                   atol=INDEPENDENT[name], err_msg=name)
