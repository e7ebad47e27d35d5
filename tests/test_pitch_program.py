"""Pitch program: closed form against the linear solve and the eight conditions."""

import numpy as np
import pytest

from tetherdeploy.core.jets import derivatives
from tetherdeploy.core.pitch_program import (
    boundary_conditions,
    closed_form_coefficients,
    pitch_jet,
    solve_coefficients,
    spin_zero_crossing,
)

OMEGA = np.sqrt(3.986004418e14 / 7.0e6**3)


@pytest.mark.parametrize("n", [45.0, 60.0, 70.0, 80.0, 90.0])
@pytest.mark.parametrize("T", [30.0, 50.0, 80.0])
def test_closed_form_equals_linear_solve(n, T):
    c = closed_form_coefficients(15.0, 1.0, n, T, OMEGA)
    start, end = boundary_conditions(15.0, 1.0, n, OMEGA)
    c2 = solve_coefficients(start, end, T)
    # compare the contribution of each term over [0, T] (rad)
    scale = T ** np.arange(8)
    assert np.max(np.abs((c - c2) * scale)) < 1e-9


@pytest.mark.parametrize("w0,wF,n,T,om", [
    (15.0, 1.0, 70.0, 50.0, OMEGA),
    (-3.0, -0.5, -10.0, 40.0, OMEGA),
    (8.0, 2.0, 33.3, 25.0, 0.0),
    (15.0, 1.0, 70.0, 50.0, 1e-2),
])
def test_eight_conditions_hold(w0, wF, n, T, om):
    c = closed_form_coefficients(w0, wF, n, T, om)
    d = derivatives(pitch_jet(c, np.array([0.0, T]), 3))
    want_start = [0.0, w0, 0.0, -3 * om**2 * w0]
    want_end = [2 * np.pi * n, wF, 0.0, -3 * om**2 * wF]
    for k in range(4):
        assert abs(d[k, 0] - want_start[k]) < 1e-9
        assert abs(d[k, 1] - want_end[k]) < 1e-9 * max(1.0, abs(want_end[k]))


def test_jet_matches_polynomial_derivatives():
    c = closed_form_coefficients(15.0, 1.0, 70.0, 50.0, OMEGA)
    t = np.linspace(0, 50, 7)
    d = derivatives(pitch_jet(c, t, 5))
    p = np.polynomial.Polynomial(c)
    for k in range(6):
        np.testing.assert_allclose(d[k], p.deriv(k)(t), rtol=1e-12, atol=1e-12)


def test_spin_zero_crossing_found_between_samples():
    # few turns: the spin must reverse, omega + theta' crosses zero
    c = closed_form_coefficients(15.0, 1.0, 10.0, 50.0, OMEGA)
    t0 = spin_zero_crossing(c, OMEGA, 50.0)
    assert t0 is not None and 0 < t0 < 50
    spin = derivatives(pitch_jet(c, np.array([t0]), 1))[1, 0]
    assert abs(OMEGA + spin) < 1e-9
    assert spin_zero_crossing(closed_form_coefficients(15.0, 1.0, 70.0, 50.0, OMEGA),
                              OMEGA, 50.0) is None
