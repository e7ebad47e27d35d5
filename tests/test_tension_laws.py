"""law.kind friction and tension: the cable pays out under the law's tension.

The independent routes: the tension law's length error against its closed form
``(x0 + (v0 + w_n x0) t) exp(-w_n t)``; the brake and the flown payout model against
``solve_ivp`` of the in-plane equations written here from the issue's formulas (not
from tetherdeploy). Each ends at ``L_F`` within LENGTH_TOLERANCE.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdeploy.comparison import cannot_fly
from tetherdeploy.core.tension_law import (
    PlanarStart,
    TensionLaw,
    brake_law,
    fly_planar,
    tension_gains,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.laws import TENSION_LAWS, design_law
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.scenario import LAW_KINDS, Scenario
from tetherdeploy.simulation import simulate

BASE = Scenario.default()
OMEGA = BASE.orbit.rate
#: The baseline's deployment, shortened to 5 s (the same L0, L_F and spins).
SHORT = PlanarStart(omega=OMEGA, reduced_mass=5.0, initial_length=4.0,
                    initial_length_rate=0.0, initial_spin_rate=15.0,
                    final_length=15.484152998889883, duration=5.0)


def _planar(start: PlanarStart, tension, t_eval):
    """The in-plane equations, written from the issue: theta, theta', L, L'."""
    om, ms = start.omega, start.reduced_mass

    def rhs(t, y):
        th, thd, L, Ld = y
        centrifugal = L * ((om + thd) ** 2 + om**2 * (3.0 * math.cos(th) ** 2 - 1.0))
        return (thd, -2.0 * (om + thd) * Ld / L - 3.0 * om**2 * math.sin(th) * math.cos(th),
                Ld, centrifugal - tension(y, centrifugal) / ms)

    sol = solve_ivp(rhs, (0.0, start.duration), [0.0, start.initial_spin_rate,
                                                 start.initial_length,
                                                 start.initial_length_rate],
                    method="LSODA", t_eval=t_eval, rtol=1e-11, atol=1e-11)
    assert sol.status == 0
    return sol.y


def test_the_kinds_are_scenario_choices():
    for kind in TENSION_LAWS:
        assert kind in LAW_KINDS
        assert Scenario.from_dict({"law": {"kind": kind}}).law.kind == kind


def test_the_tension_law_follows_its_closed_form_and_ends_at_the_final_length():
    law = tension_gains(SHORT, LENGTH_TOLERANCE)
    ms, wn = SHORT.reduced_mass, law.natural_frequency
    assert law.stiffness == pytest.approx(ms * wn**2, rel=1e-15)
    assert law.damping == pytest.approx(2.0 * ms * wn, rel=1e-15)
    t = np.linspace(0.0, SHORT.duration, 201)
    y = fly_planar(SHORT, law, t)
    x0 = SHORT.initial_length - SHORT.final_length
    closed = (x0 + wn * x0 * t) * np.exp(-wn * t)
    # the integration's error (rtol 1e-10 of ~15 m), measured 1e-10 m
    assert np.max(np.abs(y[2] - SHORT.final_length - closed)) < 1e-7
    assert abs(y[2, -1] - SHORT.final_length) <= LENGTH_TOLERANCE
    # against the issue's equations with T = k1 (L - L_F) + k2 L' + m* (centrifugal)
    ref = _planar(SHORT, lambda s, c: (ms * c + law.stiffness * (s[2] - SHORT.final_length)
                                       + law.damping * s[3]), t)
    assert np.max(np.abs(ref[2] - y[2])) < 1e-6


def test_the_brake_stops_the_cable_at_the_final_length():
    fit = brake_law(SHORT, LENGTH_TOLERANCE)
    Tc, c = fit.law.offset, fit.law.damping
    assert Tc > 0.0 and c > 0.0 and fit.law.stiffness == 0.0
    y = _planar(SHORT, lambda s, cen: Tc + c * s[3], np.array([SHORT.duration]))
    assert abs(y[2, -1] - SHORT.final_length) <= LENGTH_TOLERANCE
    assert abs(y[3, -1]) * SHORT.duration <= LENGTH_TOLERANCE
    assert abs(fit.length_miss) <= LENGTH_TOLERANCE


def test_a_law_too_stiff_for_the_explicit_integrator_is_refused():
    law = TensionLaw(kind="friction", offset=0.0, stiffness=0.0, damping=1e9,
                     final_length=SHORT.final_length, feed_forward=False)
    with pytest.raises(ValueError, match=r"too stiff for the explicit integrator"):
        fly_planar(SHORT, law, [SHORT.duration])


def test_the_payout_model_flies_the_tension_law_like_solve_ivp():
    s = BASE.with_overrides({"law.kind": "tension"})
    d = design_law(s)
    assert d.feasible and d.law.kind == "tension"
    TF, LF = s.deployment.duration, d.law.final_length
    r = simulate(s, model="payout", design=d, t_end=TF + 5.0)
    assert r.status == 0 and r.slack_events == 0
    dep = r.time <= TF
    assert abs(r.length[dep][-1] - LF) <= LENGTH_TOLERANCE
    start = PlanarStart(OMEGA, 5.0, 4.0, 0.0, s.deployment.initial_spin_rate, LF, TF)
    law = d.law
    ref = _planar(start, lambda y, c: (5.0 * c + law.stiffness * (y[2] - LF)
                                       + law.damping * y[3]), r.time[dep])
    assert np.max(np.abs(r.length[dep] - ref[2])) < 1e-6
    assert np.max(np.abs(r.pitch[dep] - ref[0])) < 1e-5  # over 70 turns
    # the reel locks at T_F: the length is held
    assert np.ptp(r.length[~dep]) == 0.0 and np.all(r.reel_speed[~dep] == 0.0)
    T = d.evaluate(r.time[dep])["tension"]
    assert np.max(np.abs(r.tension[dep] - T)) < 1e-6 * np.max(T)


def test_a_length_model_refuses_a_tension_law_and_the_payout_model_a_length_program():
    with pytest.raises(ScenarioError, match=r"^law\.kind = 'friction' is not allowed: its "
                       r"output is the tension.*model = 'rigid'.*expected model = "
                       r"'elastic' or 'payout'") as info:
        simulate(BASE.with_overrides({"law.kind": "friction"}), model="rigid")
    assert "\n" not in str(info.value)
    with pytest.raises(ScenarioError, match=r"^law\.kind = 'paper' is not allowed: model "
                       r"= 'payout' flies a law whose output is the tension") as info:
        simulate(BASE, model="payout")
    assert "\n" not in str(info.value)
    assert cannot_fly("tension", "rigid", BASE) is not None
    assert cannot_fly("tension", "elastic", BASE) is None  # it flies elastic_reel's reel
    assert cannot_fly("smoothstep", "payout", BASE) is not None
    assert cannot_fly("friction", "payout", BASE) is None


def test_the_tension_law_lands_the_length_despite_a_push_off_rate_error():
    """The feed-forward cancels the forcing: the flown length error is the closed form
    ``(x0 + (v0 + w_n x0) t) exp(-w_n t)`` with the perturbed ``v0``."""
    s = BASE.with_overrides({"law.kind": "tension", "initial_errors.length_rate": 0.01})
    d = design_law(s)
    r = simulate(s, model="payout", design=d, t_end=s.deployment.duration)
    t, wn, LF = r.time, d.law.natural_frequency, d.law.final_length
    x0 = s.deployment.initial_length - LF
    closed = (x0 + (0.01 + wn * x0) * t) * np.exp(-wn * t)
    assert r.length_rate[0] == pytest.approx(0.01, rel=1e-12)
    assert np.max(np.abs(r.length - LF - closed)) < 1e-6
    assert abs(r.length[-1] - LF) <= LENGTH_TOLERANCE
