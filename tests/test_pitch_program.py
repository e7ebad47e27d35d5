"""Pitch program: closed form against the linear solve and the eight conditions."""

import math
from fractions import Fraction
from math import factorial

import numpy as np
import pytest

from tetherdeploy.core import pitch_program
from tetherdeploy.core.jets import derivatives
from tetherdeploy.core.pitch_program import (
    PITCH_RTOL,
    boundary_conditions,
    closed_form_coefficients,
    closed_form_one,
    pitch_error_clear,
    pitch_jet,
    rounding_error,
    solve_coefficients,
    spin_zero_crossing,
)

OMEGA = np.sqrt(3.986004418e14 / 7.0e6**3)


def _exact_coefficients(w0, wF, n, T, om) -> list[Fraction]:
    """``c0..c7`` of the eight conditions in exact rational arithmetic.

    The inputs are taken as the exact rationals of their floats (``pi`` as the float
    ``math.pi``), so that the reference carries no rounding at all: ``c0..c3`` follow
    from the start conditions and ``c4..c7`` from the four end conditions, solved by
    Gaussian elimination over the rationals.
    """
    w0, wF, n, T, om = (Fraction(float(x)) for x in (w0, wF, n, T, om))
    o2 = om * om
    head = [Fraction(0), w0, Fraction(0), -o2 * w0 / 2]
    want = [2 * Fraction(math.pi) * n, wF, Fraction(0), -3 * o2 * wF]
    rows = []
    for k in range(4):  # theta^(k)(T) = sum_i i!/(i-k)! c_i T^(i-k)
        fall = [Fraction(factorial(i), factorial(i - k)) * T ** (i - k) if i >= k else 0
                for i in range(8)]
        rhs = want[k] - sum(f * c for f, c in zip(fall[:4], head, strict=True))
        rows.append(fall[4:] + [rhs])
    for col in range(4):
        pivot = next(r for r in range(col, 4) if rows[r][col] != 0)
        rows[col], rows[pivot] = rows[pivot], rows[col]
        for r in range(4):
            if r != col and rows[r][col] != 0:
                f = rows[r][col] / rows[col][col]
                rows[r] = [a - f * b for a, b in zip(rows[r], rows[col], strict=True)]
    return head + [rows[k][4] / rows[k][k] for k in range(4)]


@pytest.mark.parametrize("n", [45.0, 60.0, 70.0, 80.0, 90.0])
@pytest.mark.parametrize("T", [30.0, 50.0, 80.0])
def test_closed_form_and_linear_solve_against_exact_coefficients(n, T):
    """Both floating-point routes against the exact rational solution.

    The bound is the conditioning of each route, not one machine's rounding. The
    closed form sums terms that cancel: its error is bounded by
    :func:`rounding_error`'s estimate ``E0 + E1 |n|`` of ``theta`` (about
    ``2 eps sum |terms|``, a few 1e-12 of ``2 pi n`` here). The linear solve's error is
    bounded by ``cond(A) eps`` times the size of the scaled right-hand side.
    """
    w0, wF = 15.0, 1.0
    exact = _exact_coefficients(w0, wF, n, T, OMEGA)
    scale = T ** np.arange(8)
    # each coefficient's contribution over [0, T] (rad), exactly
    exact_terms = np.array([float(c * Fraction(T) ** i) for i, c in enumerate(exact)])

    closed = closed_form_coefficients(w0, wF, n, T, OMEGA)
    E0, E1 = rounding_error(w0, wF, n, T, OMEGA)
    closed_bound = float(E0[0] + E1[0] * abs(n))
    assert closed_bound < 1e-10 * 2 * np.pi * n  # the estimate itself is small
    assert np.max(np.abs(closed * scale - exact_terms)) <= closed_bound

    start, end = boundary_conditions(w0, wF, n, OMEGA)
    solved = solve_coefficients(start, end, T)
    rhs = np.array([abs(float(x)) * T**k for k, x in enumerate(start)]
                   + [abs(float(x)) * T**k for k, x in enumerate(end)])
    solve_bound = 8 * np.linalg.cond(pitch_program._A) * np.finfo(float).eps * rhs.max()
    assert np.max(np.abs(solved * scale - exact_terms)) <= solve_bound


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


def _random_laws(rng, count):
    """Spin rates, turns, durations and orbit rates over many decades (both signs)."""
    for i in range(count):
        w0 = rng.choice([-1, 1]) * 10 ** rng.uniform(-3, 2)
        wF = rng.choice([-1, 1]) * 10 ** rng.uniform(-3, 2)
        if i % 7 == 0:  # end spins of opposite signs: the absolute spin may cross zero
            wF = -w0 * rng.uniform(0.5, 2)
        n = rng.choice([0.5, 1, 3, 70, 1e3, 1e5, 1e9]) * rng.uniform(0.5, 2)
        yield w0, wF, n, 10 ** rng.uniform(0, 3), rng.choice([0.0, 1.1e-3, 0.05, 1.0])


def test_one_design_closed_form_is_the_batch_bit_for_bit():
    rng = np.random.default_rng(1)
    for args in _random_laws(rng, 5000):
        with np.errstate(all="ignore"):
            batch = closed_form_coefficients(*args)
        np.testing.assert_array_equal(closed_form_one(*args), batch)


def test_pitch_error_clear_only_where_precision_holds():
    rng = np.random.default_rng(2)
    cleared = 0
    for args in _random_laws(rng, 5000):
        with np.errstate(all="ignore"):
            c = closed_form_one(*args)
            if not pitch_error_clear(*args, c):
                continue
            E0, E1 = rounding_error(*args)
        w0, wF, n, _, om = args
        assert np.all(np.isfinite(c)) and np.all(np.isfinite(E0))
        assert (E0[1] + E1[1] * abs(n)) / min(abs(om + w0), abs(om + wF)) <= 0.5 * PITCH_RTOL
        cleared += 1
    assert cleared > 1000


def test_spin_zero_crossing_sign_proof_agrees_with_the_roots():
    """The Bernstein shortcut answers None only where the companion roots do too."""
    rng = np.random.default_rng(3)
    proven = 0
    for w0, wF, n, T, om in _random_laws(rng, 5000):
        with np.errstate(all="ignore"):
            c = closed_form_coefficients(w0, wF, n, T, om)
        if not np.all(np.isfinite(c)):
            continue
        d = [(j + 1) * c[j + 1] * T**j + (om if j == 0 else 0.0) for j in range(7)]
        if not pitch_program._keeps_sign(d):
            continue
        proven += 1
        scale = max(abs(x) for x in d)
        roots = np.roots(np.array(d[::-1]) / scale)
        real = roots[np.abs(roots.imag) <= 1e-7].real
        assert not np.any((real >= -1e-12) & (real <= 1 + 1e-12))
    assert proven > 200
