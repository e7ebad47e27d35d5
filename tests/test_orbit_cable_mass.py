"""The law of a cable with mass in a Kepler orbit (docs/method.md, "The law in an elliptic
orbit", "Cable with mass"), by independent routes:

* on a circle, core/orbit_law's NumPy solve (plain fixed-point sweeps over all times at
  once) against the compiled law (a Taylor predictor and Newton-scaled sweeps, sample by
  sample), at two true anomalies;
* in the ellipse, the length against a ``solve_ivp`` solution of the angular-momentum
  equation ``d/dt [I psi'] = -(3/2) (mu/r^3) I sin 2theta`` with the moment of inertia of
  the designed paid-out length by Gauss-Legendre along the cable;
* ``rho -> 0``: the massless orbit law, the difference linear in ``rho``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tetherdeploy as td
from tetherdeploy.core.orbit_law import orbit_law
from tetherdeploy.core.orbit_motion import orbit_state
from tetherdeploy.feedforward import orbit_programs
from tetherdeploy.scenario import Scenario

#: the slow deployment of issue 17 (10 m -> 21 m, 0.02 -> 0.004 rad/s in 1500 s)
SLOW = {"deployment.initial_length": 10.0, "deployment.initial_spin_rate": 0.02,
        "deployment.final_spin_rate": 0.004, "deployment.turns": 3,
        "deployment.duration": 1500.0, "tether.end_mass": 10.0,
        "tether.axial_stiffness": 100.0, "orbit.radius": 7.0e6}
ELLIPSE = {**SLOW, "orbit.eccentricity": 0.05, "orbit.true_anomaly": 2.0,
           "tether.linear_density": 0.05}
PROGRAMS = ("length", "length_rate", "length_accel", "tension", "tension_rate",
            "reel_length", "reel_speed", "reel_accel", "tension_far", "tension_max_along",
            "tension_min_along", "deployer_mass", "cable_mass", "angular_momentum")


def _law(s: Scenario, **over):
    o, dep, tt = s.orbit, s.deployment, s.tether
    kw = dict(initial_length=dep.initial_length, initial_spin_rate=dep.initial_spin_rate,
              final_spin_rate=dep.final_spin_rate, turns=dep.turns, duration=dep.duration,
              reduced_mass=tt.end_mass / 2, axial_stiffness=tt.axial_stiffness,
              semi_major_axis=o.radius, eccentricity=o.eccentricity, mu=o.mu,
              true_anomaly=o.true_anomaly, linear_density=tt.linear_density)
    return orbit_law(**{**kw, **over})


@pytest.mark.parametrize("over, samples", [
    ({"tether.linear_density": 0.2}, None),  # 2001: the compiled solve's Taylor predictor
    ({**SLOW, "tether.linear_density": 0.05}, 501),  # steps beyond it: its other guess
])
@pytest.mark.parametrize("nu0", [0.0, 2.0])
def test_on_a_circle_it_is_the_compiled_law(over, samples, nu0):
    """Two solves of one law (measured 8e-14 of each program's scale; limit 1e-12)."""
    s = Scenario.default().with_overrides({**over, "orbit.true_anomaly": nu0})
    d = td.design(s, samples=samples)
    ev = orbit_programs(_law(s), d.t)
    for k in PROGRAMS:
        scale = np.max(np.abs(d.programs[k]))
        assert np.max(np.abs(ev[k] - d.programs[k])) <= 1e-12 * scale, k


def _inertia(L, l, m, rho, l0):
    """Moment of inertia about the centre of mass by 4-point Gauss-Legendre along the cable
    (exact for the uniform rod), from the bodies' masses of the push-off bookkeeping."""
    x, wq = np.polynomial.legendre.leggauss(4)
    L, l = np.asarray(L, float)[..., None], np.asarray(l, float)[..., None]
    s = 0.5 * L * (1 + x)
    w = 0.5 * L * wq * rho * l / L
    m1 = m - rho * (l - l0)
    M = m1 + m + np.sum(w, axis=-1, keepdims=True)
    xc = (m * L + np.sum(w * s, axis=-1, keepdims=True)) / M
    return (m1 * xc**2 + m * (L - xc) ** 2 + np.sum(w * (s - xc) ** 2, axis=-1,
                                                    keepdims=True))[..., 0]


def test_in_the_ellipse_the_length_keeps_the_angular_momentum_law():
    """I(L, l) psi' from the design against DOP853 of the torque equation (measured
    8e-12 relative; limit 1e-10, the solver's rtol 1e-12 over 1500 s)."""
    s = Scenario.default().with_overrides(ELLIPSE)
    d = td.design(s, samples=1001)
    o, m, rho = s.orbit, s.tether.end_mass, s.tether.linear_density
    kw = dict(semi_major_axis=o.radius, eccentricity=o.eccentricity, mu=o.mu,
              true_anomaly=o.true_anomaly)
    c = np.polynomial.polynomial
    dc = c.polyder(np.asarray(d.coefficients, float))

    def rhs(t, y):  # y = I psi'
        orb = orbit_state(np.array([t]), **kw)
        th = c.polyval(t, d.coefficients)
        psi1 = orb.nu_dot[0] + c.polyval(t, dc)
        return [-1.5 * orb.gradient[0] * np.sin(2 * th) * y[0] / psi1]

    l0 = d.reel_length[0]
    orb = orbit_state(d.t, **kw)
    psi1 = orb.nu_dot + d.spin_rate
    K0 = _inertia(d.length[0], l0, m, rho, l0) * psi1[0]
    sol = solve_ivp(rhs, (0.0, d.t[-1]), [K0], method="DOP853", rtol=1e-12, atol=0,
                    dense_output=True)
    I_ode = sol.sol(d.t)[0] / psi1
    I_law = _inertia(d.length, d.reel_length, m, rho, l0)
    assert np.max(np.abs(I_law / I_ode - 1)) < 1e-10
    assert np.max(np.abs(d.angular_momentum / (I_ode * psi1) - 1)) < 1e-10
    # and the mass matters: the massless law's length differs by 0.21 m
    light = td.design(s.with_overrides({"tether.linear_density": 0.0}), samples=1001)
    assert np.max(np.abs(light.length - d.length)) > 1e-3


def test_the_massless_orbit_law_is_its_limit():
    """rho -> 0: the programs tend to the massless law's, linearly in rho: the first
    order is of relative size rho l / m (measured 2e-7 to 4e-7 at 1e-6 kg/m), the second
    order rho l / m of the first (measured 5.5e-6 of it; limit 2e-5)."""
    s = Scenario.default().with_overrides(ELLIPSE)
    t = np.linspace(0.0, 1500.0, 301)
    P0 = _law(s, linear_density=0.0).evaluate(t)
    P1 = _law(s, linear_density=1e-6).evaluate(t)
    P2 = _law(s, linear_density=2e-6).evaluate(t)
    for k in ("length", "tension", "reel_length", "reel_speed", "length_rate"):
        d1, d2 = P1[k] - P0[k], P2[k] - P0[k]
        scale = np.max(np.abs(P0[k]))
        assert 0 < np.max(np.abs(d1)) < 1e-5 * scale, k
        assert np.max(np.abs(d2 - 2 * d1)) < 2e-5 * np.max(np.abs(d1)), k
