"""The drift of the centre of mass from the spacecraft (and the clearance) on the Kepler
orbit: the difference of two Kepler orbits, against a numerical two-body integration
(scipy's DOP853) at e = 0.1; Clohessy-Wiltshire on a circle, as today."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tetherdeploy as td
from tetherdeploy.core.clearance import clearance_series
from tetherdeploy.core.models.centre_of_mass import cw_position, kepler_drift
from tetherdeploy.core.orbit_motion import orbit_state
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import centre_drift

MU = 3.986004418e14
T = np.linspace(0.0, 3000.0, 301)
V0 = np.array([0.05, -0.02, 0.01])  # m/s, orbital frame


def _two_body_drift(a: float, e: float, nu0: float) -> np.ndarray:
    """The spacecraft and the body integrated by DOP853 in the inertial frame (the
    body's position relative to the spacecraft as a state: no cancellation), in the
    spacecraft's orbital frame at each time."""
    o = orbit_state(np.zeros(1), semi_major_axis=a, eccentricity=e, mu=MU, true_anomaly=nu0)
    x0 = np.array([math.cos(nu0), math.sin(nu0), 0.0])
    y0 = np.array([-x0[1], x0[0], 0.0])
    r0 = float(o.r[0]) * x0
    v0 = float(o.r_dot[0]) * x0 + float(o.r[0] * o.nu_dot[0]) * y0
    dv = V0[0] * x0 + V0[1] * y0 + np.array([0.0, 0.0, V0[2]])

    def rhs(_, y):
        rc, rel = y[:3], y[6:9]
        ac = -MU * rc / np.linalg.norm(rc) ** 3
        ad = -MU * (rc + rel) / np.linalg.norm(rc + rel) ** 3
        return np.concatenate([y[3:6], ac, y[9:12], ad - ac])

    sol = solve_ivp(rhs, (0.0, T[-1]), np.concatenate([r0, v0, np.zeros(3), dv]),
                    method="DOP853", t_eval=T, rtol=1e-13, atol=1e-12)
    assert sol.success
    rc, rel = sol.y[:3], sol.y[6:9]
    x = rc / np.linalg.norm(rc, axis=0)
    y = np.cross(np.array([0.0, 0.0, 1.0]), x, axis=0)
    return np.stack([np.sum(rel * x, axis=0), np.sum(rel * y, axis=0), rel[2]])


@pytest.mark.parametrize("e, nu0", [(0.1, 2.0), (0.1, 0.0)])
def test_the_drift_in_an_ellipse_is_the_two_body_motions(e, nu0):
    """Measured 1.2e-8 m on a drift of 130 m over 3000 s (a = 8000 km); allowed 1e-6 m,
    500 times the rounding of a difference of two positions (eps a = 1.8e-9 m). The
    circle's Clohessy-Wiltshire solution misses by 24 to 49 m there."""
    a = 8.0e6
    ref = _two_body_drift(a, e, nu0)
    got = kepler_drift(T, V0, semi_major_axis=a, eccentricity=e, mu=MU, true_anomaly=nu0)
    assert np.max(np.abs(got - ref)) < 1e-6
    cw = cw_position(T, np.zeros(3), V0, math.sqrt(MU / a**3))
    assert np.max(np.abs(cw - ref)) > 10.0


def test_on_a_circle_the_two_orbits_are_clohessy_wiltshire_to_the_linearisation():
    """The difference of two circular-orbit Kepler motions against the linear solution:
    they differ by the second-order terms, of order |drift|^2 / a (measured 0.95 of it)."""
    a = 7.0e6
    got = kepler_drift(T, V0, semi_major_axis=a, eccentricity=0.0, mu=MU, true_anomaly=1.0)
    cw = cw_position(T, np.zeros(3), V0, math.sqrt(MU / a**3))
    rho = np.max(np.linalg.norm(cw, axis=0))
    assert np.max(np.abs(got - cw)) < 2.0 * rho**2 / a
    assert np.array_equal(kepler_drift(T, np.zeros(3), semi_major_axis=a, eccentricity=0.3,
                                       mu=MU, true_anomaly=1.0), np.zeros((3, T.size)))


def test_a_circle_keeps_todays_drift_and_an_ellipse_flies_the_kepler_one():
    base = Scenario.default().with_overrides({"deployment.duration": 20.0,
                                              "deployment.turns": 25})
    o = base.orbit
    assert np.array_equal(centre_drift(T, V0, o), cw_position(T, np.zeros(3), V0, o.rate))
    s = base.with_overrides({"orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0})
    traj = td.simulate(s, model="elastic", t_end=40.0)
    v = traj.plant.separation_velocity
    drift = kepler_drift(traj.time, v, semi_major_axis=s.orbit.radius,
                         eccentricity=0.05, mu=s.orbit.mu, true_anomaly=2.0)
    for i, axis in enumerate("xyz"):
        assert np.array_equal(traj.variables["centre_" + axis], drift[i])
    upper = np.stack([traj.variables["upper_" + k] for k in "xyz"])
    lower = np.stack([traj.variables["lower_" + k] for k in "xyz"])
    # the clearance is the distance from the spacecraft to the segment of the bodies
    seg = upper - lower
    u = np.clip(np.sum(-lower * seg, axis=0) / np.sum(seg * seg, axis=0), 0.0, 1.0)
    near = lower + u * seg
    assert np.allclose(traj.variables["clearance"], np.linalg.norm(near, axis=0),
                       rtol=1e-12, atol=1e-12)


def test_the_two_clearance_routes_agree_on_a_circle():
    """The compiled loop (Clohessy-Wiltshire inline) and the vectorised route with the
    drift given: one formula, to rounding."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 100.0, 501)
    L = 1.0 + 0.2 * t
    th, ph = rng.uniform(-1, 1, t.size), rng.uniform(-0.1, 0.1, t.size)
    omega = 1.078e-3
    a = clearance_series(t, L, th, ph, V0, omega, 5.0, 7.0)
    b = clearance_series(t, L, th, ph, V0, omega, 5.0, 7.0,
                         centre=cw_position(t, np.zeros(3), V0, omega))
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(L))
