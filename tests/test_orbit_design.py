"""design() in an elliptic orbit: the law of core/orbit_law sampled with the circle's
diagnostics, limits and refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tetherdeploy as td
from tetherdeploy.core.orbit_law import orbit_law
from tetherdeploy.errors import Status
from tetherdeploy.scenario import Scenario

#: the slow deployment of issue 17 (10 m -> 21 m, 0.02 -> 0.004 rad/s in 1500 s)
SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}


def test_a_vanishing_eccentricity_designs_the_circles_law_by_the_other_route():
    """e = 1e-300 takes the NumPy law of core/orbit_law (Kepler's equation, jets,
    Gauss-Legendre), e = 0 the compiled closed form: two routes, one law (measured
    3e-13 relative on the programs, 1e-13 on the scalars)."""
    base = Scenario.default().with_overrides(SLOW)
    d0 = td.design(base)
    d1 = td.design(base.with_overrides({"orbit.eccentricity": 1e-300,
                                        "orbit.true_anomaly": 2.0}))
    assert d1.orbit_law is not None and d0.orbit_law is None
    for k in ("pitch", "spin_rate", "length", "length_rate", "tension", "reel_length",
              "reel_speed", "gravity_torque", "angular_momentum", "gravity_integral"):
        scale = np.max(np.abs(d0.programs[k]))
        assert np.max(np.abs(d1.programs[k] - d0.programs[k])) < 1e-11 * scale, k
    for k in ("final_length", "min_tension", "max_tension", "max_reel_speed", "reel_work",
              "payout", "retrieval_length"):
        assert d1.scalars[k] == pytest.approx(d0.scalars[k], rel=1e-11), k
    assert d0.scalars.keys() <= d1.scalars.keys()
    assert d1.summary().keys() == d0.summary().keys()


def test_the_elliptic_design_is_the_orbit_law_and_meets_its_end_conditions():
    s = Scenario.default().with_overrides({**SLOW, "orbit.eccentricity": 0.05,
                                           "orbit.true_anomaly": 2.0})
    d = td.design(s, samples=501)
    law = orbit_law(initial_length=10.0, initial_spin_rate=0.02, final_spin_rate=0.004,
                    turns=3, duration=1500.0, reduced_mass=5.0, axial_stiffness=100.0,
                    semi_major_axis=7.0e6, eccentricity=0.05, mu=s.orbit.mu,
                    true_anomaly=2.0)
    T = np.array([1500.0])
    assert d.scalars["final_length"] == law.evaluate(T)["length"][0]
    assert d.pitch[-1] == pytest.approx(6.0 * math.pi, abs=1e-12)
    assert d.spin_rate[-1] == pytest.approx(0.004, abs=1e-15)
    # L' = 0 at both ends, and the circle's law in this orbit ends elsewhere (0.11 m)
    assert abs(d.length_rate[0]) < 1e-15 and abs(d.length_rate[-1]) < 1e-12
    circle = td.design(s.with_overrides({"orbit.eccentricity": 0.0}))
    assert abs(circle.scalars["final_length"] - d.scalars["final_length"]) > 0.05
    # evaluate() between the samples is the law's
    t = np.array([0.3, 777.7])
    assert np.array_equal(d.evaluate(t)["tension"], law.evaluate(t)["tension"])
    assert d.gravity_integral_at(t) == pytest.approx(law.gravity_integral(t), rel=1e-15)
    assert d.feasible and d.summary()["feasible"]


def test_a_cable_with_mass_in_an_elliptic_orbit_is_designed():
    """The law of a cable with mass in the ellipse (tests/test_orbit_cable_mass.py checks
    its numbers): its cable programs and scalars, evaluate() between the samples."""
    s = Scenario.default().with_overrides({**SLOW, "orbit.eccentricity": 0.01,
                                           "tether.linear_density": 1e-3})
    d = td.design(s, samples=501)
    assert d.feasible and d.orbit_law.linear_density == 1e-3
    assert d.scalars["min_deployer_mass"] < 10.0  # the deployer pays its cable out
    assert d.scalars["max_tension"] >= d.scalars["deployer_tension_max"]
    t = np.array([0.3, 777.7])
    assert np.array_equal(d.evaluate(t)["tension_far"], d.orbit_law.evaluate(t)["tension_far"])


def test_the_elliptic_design_reports_violated_limits():
    s = Scenario.default().with_overrides({**SLOW, "orbit.eccentricity": 0.05,
                                           "limits.max_tension": 0.01})
    d = td.design(s, samples=501)
    assert not d.feasible
    assert any("limits.max_tension = 0.01 N" in v for v in d.violations)


def test_a_batch_designs_its_elliptic_points_as_design_does():
    base = Scenario.default().with_overrides(SLOW)
    points = [base, base.with_overrides({"orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0}),
              base.with_overrides({"orbit.eccentricity": 0.01, "tether.linear_density": 1e-3}),
              base.with_overrides({"orbit.eccentricity": 0.01, "deployment.turns": 0,
                                   "deployment.initial_spin_rate": -0.0015})]
    out = td.design_batch(points, samples=501)
    assert list(out["status"]) == [Status.OK, Status.OK, Status.OK, Status.SINGULAR]
    one = td.design(points[1], samples=501)
    assert out["final_length"][1] == one.scalars["final_length"]
    assert np.array_equal(out["tension"][1], one.programs["tension"])
    assert np.array_equal(out["coefficients"][:, 1], one.coefficients)
    assert out["margin"][1] > 0 and out["reason"][1] == ""
    massive = td.design(points[2], samples=501)  # a cable with mass in the ellipse
    assert out["final_length"][2] == massive.scalars["final_length"] and out["reason"][2] == ""
    assert "singular" in out["reason"][3] and "nu' + theta'" in out["reason"][3]
    assert np.isnan(out["final_length"][3])


def test_a_sweep_varies_the_eccentricity_and_the_true_anomaly():
    base = Scenario.default().with_overrides(SLOW)
    ds = td.sweep(base, {"orbit.eccentricity": [0.0, 0.05], "orbit.true_anomaly": [0.0, 2.0]},
                  programs=False, samples=501)
    L = ds["final_length"].values
    assert L[0, 0] == L[0, 1]  # a circle: the true anomaly changes nothing
    one = td.design(base.with_overrides({"orbit.eccentricity": 0.05,
                                         "orbit.true_anomaly": 2.0}), samples=501)
    assert L[1, 1] == one.scalars["final_length"] and abs(L[1, 1] - L[0, 0]) > 0.05
