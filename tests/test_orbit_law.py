"""The law in a Kepler orbit (core/orbit_law.py): the circle gives today's compiled law,
the ellipse meets its end conditions and the angular-momentum balance it comes from."""

from __future__ import annotations

import math
from fractions import Fraction
from math import factorial

import numpy as np
import pytest

import tetherdeploy as td
from tetherdeploy.core.orbit_law import orbit_law
from tetherdeploy.core.orbit_motion import orbit_state
from tetherdeploy.core.pitch_program import PITCH_RTOL
from tetherdeploy.scenario import Scenario

MU, A = 3.986004418e14, 7.0e6
#: the slow deployment of issue 17: 10 m -> 21 m, 0.02 -> 0.004 rad/s in 1500 s
SLOW = dict(initial_length=10.0, initial_spin_rate=0.02, final_spin_rate=0.004, turns=3,
            duration=1500.0, reduced_mass=5.0, axial_stiffness=2.6e5, semi_major_axis=A,
            mu=MU)
NAMES = ("pitch", "spin_rate", "spin_accel", "length", "length_rate", "length_accel",
         "tension", "tension_rate", "reel_length", "reel_speed", "reel_accel")


@pytest.fixture(scope="module")
def circle():
    s = Scenario.default().with_overrides({"deployment.duration": 20.0,
                                           "deployment.turns": 25})
    return s, td.design(s)


@pytest.mark.parametrize("nu0", [0.0, 1.3, -2.9])
def test_circular_orbit_keeps_todays_law(circle, nu0):
    """e = 0 at any true anomaly: today's coefficients bit for bit and every program
    within 1e-12 of its scale (measured: 4e-16)."""
    s, d = circle
    dep, teth = s.deployment, s.tether
    law = orbit_law(initial_length=dep.initial_length, initial_spin_rate=dep.initial_spin_rate,
                    final_spin_rate=dep.final_spin_rate, turns=dep.turns,
                    duration=dep.duration, reduced_mass=teth.end_mass / 2,
                    axial_stiffness=teth.axial_stiffness, semi_major_axis=s.orbit.radius,
                    eccentricity=0.0, mu=s.orbit.mu, true_anomaly=nu0)
    assert np.array_equal(law.coefficients, d.coefficients)
    t = np.linspace(0.0, dep.duration, 301)
    new, today = law.evaluate(t), d.evaluate(t)
    for k in NAMES:
        scale = np.max(np.abs(today[k]))
        assert np.max(np.abs(new[k] - today[k])) <= 1e-12 * scale, k


def _exact_solve(start, end, T) -> list[Fraction]:
    """The eight conditions solved in rational arithmetic from the same floats."""
    T = Fraction(T)
    rows, rhs = [], []
    for at, values in ((Fraction(0), start), (T, end)):
        for k, v in enumerate(values):
            rows.append([Fraction(factorial(i), factorial(i - k)) * at ** (i - k) if i >= k
                         else Fraction(0) for i in range(8)])
            rhs.append(Fraction(float(v)))
    n = 8
    for c in range(n):  # Gauss-Jordan, exact
        p = next(r for r in range(c, n) if rows[r][c] != 0)
        rows[c], rows[p], rhs[c], rhs[p] = rows[p], rows[c], rhs[p], rhs[c]
        for r in range(n):
            if r != c and rows[r][c] != 0:
                f = rows[r][c] / rows[c][c]
                rows[r] = [x - f * y for x, y in zip(rows[r], rows[c], strict=True)]
                rhs[r] -= f * rhs[c]
    return [rhs[i] / rows[i][i] for i in range(n)]


@pytest.mark.parametrize("nu0", [0.0, 2.0])
def test_elliptic_law_meets_its_end_conditions(nu0):
    law = orbit_law(eccentricity=0.05, true_anomaly=nu0, **SLOW)
    T = SLOW["duration"]
    o = orbit_state(np.array([0.0, T]), semi_major_axis=A, eccentricity=0.05, mu=MU,
                    true_anomaly=nu0)
    start = (0.0, 0.02, -o.nu_ddot[0], -o.nu_dddot[0] - 3 * o.gradient[0] * 0.02)
    end = (2 * math.pi * 3, 0.004, -o.nu_ddot[1], -o.nu_dddot[1] - 3 * o.gradient[1] * 0.004)
    exact = _exact_solve(start, end, T)
    # the requirement on the pitch program: theta' within PITCH_RTOL of the smaller end
    # spin psi' (measured: 2e-14 rad/s of 5e-3 rad/s, the solve's rounding)
    spin = min(o.nu_dot[0] + 0.02, o.nu_dot[1] + 0.004)
    for x in np.linspace(0.0, T, 31):
        X = Fraction(float(x))
        err = sum((Fraction(law.coefficients[i]) - c) * i * X ** (i - 1)
                  for i, c in enumerate(exact) if i)
        assert abs(float(err)) <= PITCH_RTOL * spin
    p = law.evaluate(np.array([0.0, T]))
    assert abs(p["pitch"][1] - 6 * math.pi) < 1e-12 and abs(p["spin_rate"][1] - 0.004) < 1e-15
    # L' = L'' = 0 at both ends (scale of the middle: L'/L ~ 1e-3 /s, L''/L ~ 1e-5 /s^2)
    assert np.all(np.abs(p["length_rate"]) < 1e-12) and np.all(np.abs(p["length_accel"]) < 1e-14)
    assert p["length"][0] == SLOW["initial_length"]


def test_elliptic_law_is_its_angular_momentum_balance():
    """Central differences of the evaluated programs (h = 0.5 s, truncation ~ h^4 f^(5)
    below 1e-11 of the scale here) against L', L'' and
    d/dt [L^2 psi'] = -(3/2) (mu/r^3) L^2 sin 2theta, the law's origin."""
    law = orbit_law(eccentricity=0.05, true_anomaly=2.0, **SLOW)
    t = np.linspace(10.0, 1490.0, 75)
    h = 0.5
    at = [law.evaluate(t + k * h) for k in (-2, -1, 0, 1, 2)]

    def diff(f):
        return (f[0] - 8 * f[1] + 8 * f[3] - f[4]) / (12 * h)

    p = at[2]
    L = p["length"]
    np.testing.assert_allclose(diff([a["length"] for a in at]), p["length_rate"],
                               atol=1e-9 * np.max(np.abs(p["length_rate"])))
    np.testing.assert_allclose(diff([a["length_rate"] for a in at]), p["length_accel"],
                               atol=1e-8 * np.max(np.abs(p["length_accel"])))
    for value, rate in (("tension", "tension_rate"), ("reel_length", "reel_speed"),
                        ("reel_speed", "reel_accel")):
        np.testing.assert_allclose(diff([a[value] for a in at]), p[rate],
                                   atol=1e-8 * np.max(np.abs(p[rate])), err_msg=rate)
    K = [a["length"] ** 2 * (a["orbit_rate"] + a["spin_rate"]) for a in at]
    k = MU / orbit_state(t, semi_major_axis=A, eccentricity=0.05, mu=MU, true_anomaly=2.0).r ** 3
    torque = -1.5 * k * L**2 * np.sin(2 * p["pitch"])
    np.testing.assert_allclose(diff(K), torque, atol=1e-8 * np.max(np.abs(torque)))


def test_orbit_jets_are_the_kepler_derivatives():
    """The jet recurrence of r'' = h^2/r^3 - mu/r^2 against orbit_motion's closed forms."""
    law = orbit_law(eccentricity=0.3, true_anomaly=1.0, **SLOW)
    t = np.linspace(0.0, 1500.0, 7)
    nu1, k = law._orbit_jets(t, 4)
    o = orbit_state(t, semi_major_axis=A, eccentricity=0.3, mu=MU, true_anomaly=1.0)
    np.testing.assert_allclose(nu1[0], o.nu_dot, rtol=1e-14)
    np.testing.assert_allclose(nu1[1], o.nu_ddot, rtol=1e-12)
    np.testing.assert_allclose(2 * nu1[2], o.nu_dddot, rtol=1e-11,
                               atol=1e-12 * np.max(np.abs(o.nu_dddot)))
    np.testing.assert_allclose(k[0], o.gradient, rtol=1e-14)
    np.testing.assert_allclose(k[1], -3 * o.gradient * o.r_dot / o.r, rtol=1e-12,
                               atol=1e-14 * np.max(np.abs(o.gradient * o.r_dot / o.r)))


def test_singular_law_is_refused():
    with pytest.raises(ValueError, match="absolute spin .* reaches zero"):
        orbit_law(eccentricity=0.05, **{**SLOW, "turns": 0.2})


def _numpy_gravity_integral(law, t: np.ndarray) -> np.ndarray:
    """``G_g(t)`` by the NumPy route the compiled table replaced: 8-node Gauss-Legendre of
    ``3 k sin 2theta / (4 psi')`` (pitch_jet, orbit_state) on the same intervals, summed,
    plus the piece from the node below."""
    from tetherdeploy.core.pitch_program import pitch_jet

    x_gl, w_gl = np.polynomial.legendre.leggauss(8)

    def pieces(a, b):
        half, mid = 0.5 * (b - a), 0.5 * (a + b)
        x = mid[..., None] + half[..., None] * x_gl
        th = pitch_jet(law.coefficients, x, 1)
        o = orbit_state(x, semi_major_axis=law.semi_major_axis, eccentricity=law.eccentricity,
                        mu=law.mu, true_anomaly=law.true_anomaly)
        return half * ((0.75 * o.gradient * np.sin(2.0 * th[0]) / (o.nu_dot + th[1])) @ w_gl)

    g = law.t_grid
    table = np.concatenate([[0.0], np.cumsum(pieces(g[:-1], g[1:]))])
    j = np.clip(np.floor(t / (g[1] - g[0])).astype(int), 0, g.size - 2)
    return table[j] + pieces(g[j], t)


@pytest.mark.parametrize(("e", "a", "nu0"), [(0.05, A, 2.0), (0.3, 2.0e7, -1.0)])
def test_compiled_gravity_integral_is_the_numpy_quadrature(e, a, nu0):
    """The compiled G_g (warm-started Kepler along the table, the midpoint rule at a
    node) against the NumPy quadrature it replaced, on the grid (samples at the nodes)
    and between: within 1e-12 of max |G_g| (measured 3e-16)."""
    law = orbit_law(eccentricity=e, true_anomaly=nu0, **{**SLOW, "semi_major_axis": a})
    T = SLOW["duration"]
    t = np.concatenate([np.linspace(0.0, T, 2001), T * np.linspace(0.0, 1.0, 2001),
                        np.random.default_rng(3).uniform(0.0, T, 200)])
    ref = _numpy_gravity_integral(law, t)
    scale = np.max(np.abs(ref))
    assert scale > 1e-3  # the gravity term is there to compare
    assert np.max(np.abs(law.gravity_integral(t) - ref)) <= 1e-12 * scale
    assert np.max(np.abs(law.gravity_table - ref[:2001])) <= 1e-12 * scale
