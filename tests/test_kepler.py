"""core/kepler.py against the two-body problem integrated by SciPy, and its invariants.

The integration's own error sets the bound: the closed form must agree with the finest
DOP853 run (rtol 2.3e-14, SciPy's floor) within a tenth of the error of a run at rtol 1e-11, so
what is left is the integrator's error, not the closed form's.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tetherdeploy.core.kepler import Elements, frame_rate, orbital_frames, states

MU = 3.986004418e14


def _two_body(y0, t, rtol):
    def f(_, y):
        return np.r_[y[3:], -MU * y[:3] / np.linalg.norm(y[:3]) ** 3]

    sol = solve_ivp(f, (0.0, t[-1]), y0, method="DOP853", rtol=rtol, atol=1e-9, t_eval=t)
    assert sol.success
    return sol.y[:3]


@pytest.mark.parametrize("e", [0.0, 0.1, 0.5])
def test_closed_form_is_the_integrated_two_body_orbit(e):
    el = Elements(7.2e6, e, 0.9, 0.4, 1.1, 0.7, MU)
    t = np.linspace(0.0, 2.0 * 2.0 * np.pi / el.mean_motion, 121)  # two orbits
    r, v = states(el, t)
    y0 = np.r_[r[:, 0], v[:, 0]]
    with np.errstate(all="ignore"), pytest.warns(UserWarning, match="rtol"):
        fine = _two_body(y0, t, 1e-16)  # raised to SciPy's floor, 100 eps
    coarse = _two_body(y0, t, 1e-11)
    closed = np.max(np.linalg.norm(r - fine, axis=0))
    integ = np.max(np.linalg.norm(coarse - fine, axis=0))
    assert closed <= 0.1 * integ, (closed, integ)


@pytest.mark.parametrize("e", [0.0, 0.3, 0.9])
def test_invariants_and_elements(e):
    a, nu0 = 7.0e6, 2.5
    el = Elements(a, e, 0.3, -1.0, 4.0, nu0, MU)
    t = np.linspace(0.0, 20000.0, 777)
    r, v = states(el, t)
    rn = np.linalg.norm(r, axis=0)
    energy = 0.5 * np.sum(v * v, axis=0) - MU / rn
    np.testing.assert_allclose(energy, -MU / (2 * a), rtol=1e-12)  # vis-viva
    h = np.linalg.norm(np.cross(r, v, axis=0), axis=0)
    np.testing.assert_allclose(h, np.sqrt(MU * a * (1 - e * e)), rtol=1e-12)
    p = a * (1 - e * e)
    assert rn[0] == pytest.approx(p / (1 + e * np.cos(nu0)), rel=1e-13)
    # the period
    r1, _ = states(el, [2 * np.pi / el.mean_motion])
    np.testing.assert_allclose(r1[:, 0], r[:, 0], rtol=0, atol=1e-7 * a)
    # frames: orthonormal, x radial, z along the angular momentum, rate h / r^2
    Q = orbital_frames(r, v)
    np.testing.assert_allclose(Q @ Q.transpose(0, 2, 1), np.broadcast_to(np.eye(3), Q.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(Q), 1.0, atol=1e-14)
    np.testing.assert_allclose(Q[:, :, 0].T, r / rn, atol=1e-15)
    np.testing.assert_allclose(frame_rate(r, v), h / rn**2, rtol=1e-15)
