"""Kepler propagation (core/orbit_motion.py) against SciPy's integration of the two-body
problem, and its derivatives against differences of its own r(t), nu(t)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdeploy.core.orbit_motion import (
    eccentric_anomaly,
    kepler_frame,
    mean_anomaly_at,
    orbit_state,
)

MU = 3.986004418e14
A = 7.0e6


def _two_body(e: float, nu0: float, t: np.ndarray):
    """Cartesian two-body motion from the state at true anomaly ``nu0`` (DOP853)."""
    p = A * (1 - e * e)
    r0 = p / (1 + e * math.cos(nu0))
    vr, vt = math.sqrt(MU / p) * e * math.sin(nu0), math.sqrt(MU / p) * (1 + e * math.cos(nu0))
    c, s = math.cos(nu0), math.sin(nu0)
    y0 = [r0 * c, r0 * s, vr * c - vt * s, vr * s + vt * c]

    def rhs(_t, y):
        k = -MU / math.hypot(y[0], y[1]) ** 3
        return [y[2], y[3], k * y[0], k * y[1]]

    sol = solve_ivp(rhs, (0.0, t[-1]), y0, method="DOP853", t_eval=t, rtol=1e-13, atol=1e-6)
    x, y, vx, vy = sol.y
    r = np.hypot(x, y)
    return r, np.unwrap(np.arctan2(y, x)), (x * vx + y * vy) / r, (x * vy - y * vx) / r**2


@pytest.mark.parametrize("e, nu0", [(0.0, 0.7), (0.05, 0.0), (0.05, 2.5), (0.3, -3.0),
                                    (0.7, 3.1)])
def test_kepler_matches_the_integrated_two_body_problem(e, nu0):
    t = np.linspace(0.0, 1.6 * 2 * math.pi * math.sqrt(A**3 / MU), 400)  # 1.6 orbits
    s = orbit_state(t, semi_major_axis=A, eccentricity=e, mu=MU, true_anomaly=nu0)
    r, nu, r_dot, nu_dot = _two_body(e, nu0, t)
    # DOP853 at rtol 1e-13 over 1.6 orbits: ~1e-10 relative (measured 2e-11 on r)
    assert np.max(np.abs(s.r - r) / A) < 1e-9
    assert np.max(np.abs(s.nu - (nu - nu[0] + nu0))) < 1e-9
    assert abs(s.nu[0] - nu0) < 1e-14
    assert np.max(np.abs(s.r_dot - r_dot)) < 1e-9 * math.sqrt(MU / A)
    assert np.max(np.abs(s.nu_dot - nu_dot) / nu_dot) < 1e-9
    np.testing.assert_allclose(s.gradient, MU / s.r**3, rtol=1e-15)


@pytest.mark.parametrize("e", [0.05, 0.6])
def test_derivatives_match_differences_of_the_orbit(e):
    """nu'', nu''', r'' against 4th-order central differences of nu', r' (h = 1 s: the
    truncation ~ h^4 f^(5) is 1e-17 rad/s^3 here, the rounding ~ eps nu' / h ~ 1e-19)."""
    t = np.linspace(0.0, 6000.0, 13)
    h = 1.0
    kw = dict(semi_major_axis=A, eccentricity=e, mu=MU, true_anomaly=0.4)
    s = orbit_state(t, **kw)
    at = [orbit_state(t + k * h, **kw) for k in (-2, -1, 1, 2)]

    def diff(name):
        f = [getattr(x, name) for x in at]
        return (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h)

    scale = math.sqrt(MU / A**3)
    np.testing.assert_allclose(diff("nu"), s.nu_dot, rtol=1e-9)
    np.testing.assert_allclose(diff("nu_dot"), s.nu_ddot, atol=1e-9 * scale**2)
    np.testing.assert_allclose(diff("nu_ddot"), s.nu_dddot, atol=1e-9 * scale**3)
    np.testing.assert_allclose(diff("r"), s.r_dot, atol=1e-9 * A * scale)
    np.testing.assert_allclose(diff("r_dot"), s.r_ddot, atol=1e-9 * A * scale**2)


def test_circle_is_the_orbital_rate_of_today():
    s = orbit_state(np.array([0.0, 10.0]), semi_major_axis=A, eccentricity=0.0, mu=MU,
                    true_anomaly=1.0)
    rate = math.sqrt(MU / A**3)
    assert np.all(s.nu_dot == rate) and np.all(s.gradient == rate * rate)
    assert np.all(s.nu_ddot == 0) and np.all(s.nu_dddot == 0) and np.all(s.r == A)


def test_kepler_equation_is_solved():
    M = np.linspace(-20.0, 20.0, 1001)
    for e in (0.0, 0.1, 0.9, 0.99):
        E = eccentric_anomaly(M, e)
        assert np.max(np.abs(E - e * np.sin(E) - M)) < 1e-13
        assert np.all(np.diff(E) > 0)


def test_eccentricity_outside_the_ellipse_is_refused():
    with pytest.raises(ValueError, match="eccentricity = 1.0"):
        orbit_state(0.0, semi_major_axis=A, eccentricity=1.0, mu=MU)


@pytest.mark.parametrize("e, nu0", [(0.05, 2.0), (0.3, -3.0), (0.9, 0.5)])
def test_compiled_frame_is_the_kepler_orbit(e, nu0):
    """kepler_frame (the compiled right-hand sides' orbit) against orbit_state."""
    n = math.sqrt(MU / A**3)
    M0 = mean_anomaly_at(e, nu0)
    t = np.linspace(0.0, 9000.0, 37)
    s = orbit_state(t, semi_major_axis=A, eccentricity=e, mu=MU, true_anomaly=nu0)
    got = np.array([kepler_frame(x, e, n, M0) for x in t]).T
    assert abs(got[0][0] - nu0) < 1e-12
    np.testing.assert_allclose(got[0], s.nu, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[1], s.nu_dot, rtol=1e-13)
    np.testing.assert_allclose(got[2], s.nu_ddot, rtol=1e-12, atol=1e-14 * n * n)
    np.testing.assert_allclose(got[3], s.gradient, rtol=1e-13)


def test_compiled_frame_of_a_circle_is_todays_rate_bit_for_bit():
    n = math.sqrt(MU / A**3)
    nu, nu1, nu2, k = kepler_frame(123.0, 0.0, n, 0.7)
    assert nu1 == n and k == n * n and nu2 == 0.0 and nu == 0.7 + n * 123.0


@pytest.mark.parametrize("e, nu0", [(0.0, 1.0), (0.05, 2.0), (0.6, -2.5)])
def test_orbit_motion_agrees_with_the_export_kepler_module(e, nu0):
    """Two Kepler solvers of the package (core/kepler.py, Cartesian states for the
    ephemerides; core/orbit_motion.py, the frame for the law) on the same orbit."""
    from tetherdeploy.core import kepler

    el = kepler.Elements(semi_major_axis=A, eccentricity=e, inclination=0.0, raan=0.0,
                         argument_of_periapsis=0.0, true_anomaly=nu0, mu=MU)
    t = np.linspace(0.0, 8000.0, 41)
    pos, vel = kepler.states(el, t)
    s = orbit_state(t, semi_major_axis=A, eccentricity=e, mu=MU, true_anomaly=nu0)
    np.testing.assert_allclose(np.linalg.norm(pos, axis=0), s.r, rtol=1e-13)
    nu = np.unwrap(np.arctan2(pos[1], pos[0]))
    np.testing.assert_allclose(nu - nu[0] + nu0, s.nu, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kepler.frame_rate(pos, vel), s.nu_dot, rtol=1e-12)


@pytest.mark.parametrize(("e", "nu0"), [(0.05, 2.0), (0.3, -1.0), (0.9, 7.5)])
def test_compiled_orbit_state_is_numpys_kepler_solve(e, nu0):
    """orbit_state's compiled Kepler solve (kepler_newton_from, stopped per time) against
    eccentric_anomaly (NumPy, stopped when every time has converged) and the same
    formulas: within 1e-13 relative (measured: up to 7e-16)."""
    t = np.linspace(0.0, 3.0 * 2 * math.pi * math.sqrt(A**3 / MU), 997)
    s = orbit_state(t, semi_major_axis=A, eccentricity=e, mu=MU, true_anomaly=nu0)
    M0, n = mean_anomaly_at(e, nu0), math.sqrt(MU / A**3)
    beta = e / (1.0 + math.sqrt(1.0 - e * e))

    def nu_of(E):
        return E + 2.0 * np.arctan2(beta * np.sin(E), 1.0 - beta * np.cos(E))

    E = eccentric_anomaly(M0 + n * t, e)
    nu = nu_of(E) - nu_of(eccentric_anomaly(np.array(M0), e)) + nu0
    r = A * (1.0 - e * np.cos(E))
    nu1 = math.sqrt(MU * A * (1.0 - e * e)) / r**2
    for got, want in ((s.r, r), (s.nu, nu), (s.nu_dot, nu1), (s.gradient, MU / r**3)):
        assert np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(want))
