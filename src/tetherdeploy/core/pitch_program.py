"""Pitch program: the 7th-degree polynomial law ``theta(t) = sum c_i t^i``.

Two independent routes to the coefficients: the paper's closed form (19), corrected
(a polynomial in ``t``, ``c1 = w0``; docs/method.md and the README's errata table), and
a linear solve of the eight boundary conditions, which also serves re-planning from an
arbitrary state. The compiled law (:mod:`tetherdeploy.core.deployment_law`) evaluates
the polynomial with the Horner steps of :func:`pitch_jet`, bit for bit.
All functions broadcast over the parameter arrays; coefficient arrays carry the
coefficient index on their leading axis, shape ``(8, ...)``.
"""

from __future__ import annotations

import math
from math import comb, factorial

import numpy as np

DEGREE = 7


def closed_form_coefficients(w0, wF, turns, duration, omega) -> np.ndarray:
    """Return ``c0..c7`` of the pitch law by the closed form.

    Parameters
    ----------
    w0, wF : array_like
        Initial and final spin rates relative to the orbital frame, rad/s.
    turns : array_like
        Whole turns ``n`` during deployment.
    duration : array_like
        Deployment time ``T_F``, s.
    omega : array_like
        Orbital rate, rad/s.

    Returns
    -------
    ndarray, shape (8, ...)
        Coefficients of the polynomial in ``t`` (units rad/s^i).

    References
    ----------
    Paper eq. (19), corrected (docs/method.md; the README's errata table).
    """
    w0, wF, n, T, om = np.broadcast_arrays(*map(np.asarray, (w0, wF, turns, duration, omega)))
    w0, wF, n, T, om = (np.asarray(a, dtype=float) for a in (w0, wF, n, T, om))
    c = np.zeros((8,) + w0.shape)
    for i, value in enumerate(_closed_form(w0, wF, n, T, om, *(T**k for k in (3, 4, 5, 6, 7)))):
        c[i] = value
    return c


def _closed_form(w0, wF, n, T, om, T3, T4, T5, T6, T7) -> tuple:
    """``c0..c7`` from the inputs and the powers ``T^3 .. T^7``: Python floats or
    arrays alike (the same IEEE operations either way; the one formula of the law's
    pitch coefficients, paper eq. (19) corrected)."""
    npi = n * math.pi
    o2 = om * om
    return (
        0.0, w0, 0.0, -o2 * w0 / 2,
        -(-140 * npi + 40 * w0 * T + 30 * wF * T - 4 * o2 * w0 * T3 - o2 * wF * T3) / (2 * T4),
        -3 * (112 * npi - 30 * w0 * T - 26 * wF * T + 2 * o2 * w0 * T3 + o2 * wF * T3)
        / (2 * T5),
        -(-280 * npi + 72 * w0 * T + 68 * wF * T - 4 * o2 * w0 * T3 - 3 * o2 * wF * T3)
        / (2 * T6),
        -(80 * npi - 20 * w0 * T - 20 * wF * T + o2 * w0 * T3 + o2 * wF * T3) / (2 * T7),
    )


def boundary_conditions(w0, wF, turns, omega) -> tuple[tuple, tuple]:
    """Return the start and end states ``(theta, theta', theta'', theta''')`` of the law.

    ``theta'''`` follows from ``L'' = 0`` at both ends (paper (13), (17) corrected).
    """
    o2 = np.asarray(omega, dtype=float) ** 2
    start = (0.0 * o2, np.asarray(w0, float), 0.0 * o2, -3 * o2 * w0)
    end = (2 * np.pi * np.asarray(turns, float), np.asarray(wF, float), 0.0 * o2, -3 * o2 * wF)
    return start, end


def orbit_boundary_conditions(w0, wF, turns, start, end) -> tuple[tuple, tuple]:
    """Return the start and end states ``(theta, theta', theta'', theta''')`` in an orbit.

    ``L' = L'' = 0`` at both ends of the law in a Kepler orbit
    (``L'/L = -(2 nu'' + 2 theta'' + 3 (mu/r^3) sin 2theta) / (4 (nu' + theta'))``,
    docs/method.md) ask for ``theta'' = -nu''`` and
    ``theta''' = -nu''' - 3 (mu/r^3) theta'`` there (``sin 2theta = 0`` at both ends).
    On a circle the values are those of :func:`boundary_conditions`.

    Parameters
    ----------
    w0, wF, turns : float
        As :func:`closed_form_coefficients`.
    start, end : tuple of 3 float
        ``(nu'', nu''', mu / r^3)`` of the orbit at ``t = 0`` and at ``t = T``:
        rad/s^2, rad/s^3, 1/s^2.
    """
    (a2, a3, k0), (b2, b3, kF) = start, end
    return ((0.0, float(w0), -a2, -a3 - 3 * k0 * w0),
            (2 * np.pi * float(turns), float(wF), -b2, -b3 - 3 * kF * wF))


def condition_matrix() -> np.ndarray:
    """Return the 8x8 matrix of d^k/dtau^k tau^i at tau = 0 and tau = 1."""
    A = np.zeros((8, 8))
    for k in range(4):
        A[k, k] = factorial(k)
        for i in range(k, 8):
            A[4 + k, i] = factorial(i) / factorial(i - k)
    return A


_A = condition_matrix()
#: The name the tests' reference and older callers use.
_condition_matrix = condition_matrix


def solve_coefficients(start, end, duration) -> np.ndarray:
    """Return ``c0..c7`` meeting four conditions at ``t = 0`` and four at ``t = T``.

    The system is solved in the scaled time ``tau = t / T`` (well conditioned) and
    mapped back to a polynomial in ``t``.

    Parameters
    ----------
    start, end : sequence of 4 array_like
        ``(theta, theta', theta'', theta''')`` at ``t = 0`` and at ``t = T``; rad, rad/s,
        rad/s^2, rad/s^3.
    duration : array_like
        ``T``, s.

    Returns
    -------
    ndarray, shape (8, ...)
    """
    T = np.asarray(duration, dtype=float)
    conds = np.broadcast_arrays(*map(np.asarray, (*start, *end, T)))
    shape = conds[0].shape
    rhs = np.stack([np.asarray(c, dtype=float).ravel() for c in conds[:8]])
    Tf = np.asarray(conds[8], dtype=float).ravel()
    scale = np.array([Tf**k for k in range(4)] * 2)  # d/dtau = T d/dt
    a = np.linalg.solve(_A, rhs * scale)
    c = a / np.array([Tf**i for i in range(8)])
    return c.reshape((8,) + shape)


def pitch_jet(coeffs: np.ndarray, t, order: int) -> np.ndarray:
    """Return the jet ``theta^(k)(t) / k!`` for ``k = 0..order``.

    Parameters
    ----------
    coeffs : ndarray, shape (8, ...)
        Polynomial coefficients in ``t``; their trailing axes broadcast with ``t``.
    t : array_like
        Times, s.
    order : int
        Highest derivative.

    Returns
    -------
    ndarray, shape (order + 1, *broadcast(coeffs[0], t).shape)
    """
    t = np.asarray(t, dtype=float)
    out = []
    for k in range(order + 1):
        acc = np.zeros(np.broadcast(coeffs[0], t).shape)
        for i in range(DEGREE, k - 1, -1):  # Horner in t
            acc = acc * t + comb(i, k) * coeffs[i]
        out.append(acc)
    return np.stack(out)


def spin_zero_crossing(coeffs: np.ndarray, omega: float, duration: float) -> float | None:
    """Return the first time in ``[0, T]`` where ``omega + theta'`` vanishes, or None.

    The absolute spin is a degree-6 polynomial; its roots are found from the companion
    matrix in the scaled time ``tau = t / T`` (well conditioned), so a crossing between
    two samples of the program is not missed.

    Parameters
    ----------
    coeffs : ndarray, shape (8,)
        Pitch coefficients of one design.
    omega : float
        Orbital rate, rad/s.
    duration : float
        ``T``, s.
    """
    T = float(duration)
    # omega + theta'(tau T) = sum_j d_j tau^j
    d = np.array([(j + 1) * coeffs[j + 1] * T**j for j in range(7)], dtype=float)
    d[0] += omega
    if d[0] == 0.0:
        return 0.0
    if _keeps_sign(d.tolist()):  # most laws: proven without the eigenvalues (10x cheaper)
        return None
    scale = np.max(np.abs(d))
    roots = np.roots(d[::-1] / scale) if np.any(d[1:]) else np.array([])
    real = roots[np.abs(roots.imag) <= 1e-7].real
    inside = np.sort(real[(real >= -1e-12) & (real <= 1 + 1e-12)])
    if inside.size:
        return float(np.clip(inside[0], 0.0, 1.0) * T)
    return None


#: Bernstein weights ``C(k, j) / C(6, j)``: the degree-6 Bernstein coefficients on
#: ``[0, 1]`` of a polynomial are ``b_k = sum_j W[k][j] d_j`` of its power coefficients.
_BERNSTEIN = tuple(tuple(comb(k, j) / comb(6, j) for j in range(k + 1)) for k in range(7))

#: Margin of :func:`_keeps_sign`, relative to ``sum |d_j|``: far above the rounding of
#: the Bernstein sums (1e-15) and the reach of the 1e-7 imaginary tolerance of the roots
#: (a root within ``r`` of ``[0, 1]`` leaves ``|p| <= 6 r sum |d_j|`` there).
_SIGN_MARGIN = 1e-5


def _keeps_sign(d: list) -> bool:
    """True when ``sum_j d_j tau^j`` (degree 6) is proven far from zero on ``[0, 1]``.

    The polynomial lies in the hull of its Bernstein coefficients: all of them beyond
    :data:`_SIGN_MARGIN` of ``sum |d_j|`` on one side of zero leave no root (nor a
    near-real complex pair) that :func:`spin_zero_crossing` would report, and no
    crossing. Only for a leading coefficient within 1e3 of the largest, where the
    companion matrix is well conditioned; False means "not proven" (use the roots).
    """
    size = max(abs(x) for x in d)
    if not (math.isfinite(size) and abs(d[6]) >= 1e-3 * size):
        return False
    margin = _SIGN_MARGIN * math.fsum(abs(x) for x in d)
    b = [math.fsum(w * x for w, x in zip(row, d[:len(row)], strict=True)) for row in _BERNSTEIN]
    return min(b) > margin or max(b) < -margin


#: Relative accuracy the pitch program must reach: the estimated rounding error of
#: ``theta'`` over ``[0, T]`` divided by ``Omega``, the smaller absolute spin
#: ``|omega + theta'|`` of the two ends. ``L = L0 sqrt((omega +
#: w0)/(omega + theta')) exp(-G_g)``, so a relative error ``e`` of the spin gives ``e/2``
#: of the length (and ``2e`` of the centrifugal tension): 1e-9 keeps ``L_F`` within the
#: 1e-9 relative that docs/method.md claims. Measured (the closed form evaluated
#: exactly in rational arithmetic from the same float inputs, tests/
#: test_hardening_numbers.py): with w0 = 15, wF = 1 rad/s, T = 50 s the error of
#: ``theta'`` is 1.6e-13 rad/s at 70 turns and grows linearly with the turns (4.7e-10
#: at 1e5, 4.5e-7 at 1e8, 1.3e-2 at 1e12, where L_F reads 15.58 m instead of 15.484 m);
#: with this tolerance the limit falls at about 1.6e4 turns for T = 50 s (1.6e3 for
#: 5 s, 1.6e5 for 500 s), 230 times the paper's largest case.
PITCH_RTOL = 1e-9

#: Safety factor of :func:`rounding_error` over the measured errors: over durations
#: 5-500 s, 0.7 to 1e13 turns and four pairs of spin rates, the measured error of
#: ``theta^(k)``, ``k = 0..3``, stayed below 0.49 of the estimate with it.
_ROUNDING_FACTOR = 2.0


def _estimate_terms(a0, aF, T, o2T3) -> tuple:
    """``S_i = A_i T^i`` of :func:`rounding_error` without the turns' part, from
    ``|w0|``, ``|wF|``, ``T`` and ``omega^2 T^3``: Python floats or arrays alike."""
    return (0.0 * T, a0 * T, 0.0 * T, o2T3 * a0 / 2,
            (40 * a0 * T + 30 * aF * T + 4 * o2T3 * a0 + o2T3 * aF) / 2,
            3 * (30 * a0 * T + 26 * aF * T + 2 * o2T3 * a0 + o2T3 * aF) / 2,
            (72 * a0 * T + 68 * aF * T + 4 * o2T3 * a0 + 3 * o2T3 * aF) / 2,
            (20 * a0 * T + 20 * aF * T + o2T3 * a0 + o2T3 * aF) / 2)


#: ``i! / (i - k)!`` (zero for ``i < k``): the ``k``-th derivative's factor of ``t^i``.
_FALLING = np.array([[factorial(i) / factorial(i - k) if i >= k else 0.0 for i in range(8)]
                     for k in range(4)])
#: The part of ``S_i`` per turn of the pitch (rad).
_PER_TURN = np.pi * np.array([0, 0, 0, 0, 70, 168, 140, 40], dtype=float)


def rounding_error(w0, wF, turns, duration, omega) -> tuple[np.ndarray, np.ndarray]:
    """Estimate the rounding error of ``theta^(k)`` on ``[0, T]``, ``k = 0..3``.

    The closed-form coefficients are sums of terms that cancel (``140 n pi`` against
    ``40 w0 T + 30 wF T`` ...); each carries an error of about ``eps`` times the sum of
    the magnitudes of its terms, ``A_i``, and Horner's rule adds about ``eps`` times
    ``sum |c_i| t^i``. The estimate is ``2 eps sum_i A_i i!/(i-k)! T^(i-k)``; it is
    linear in ``|n|``: ``E0 + E1 |n|``.

    Parameters
    ----------
    w0, wF, turns, duration, omega : array_like
        As :func:`closed_form_coefficients`.

    Returns
    -------
    (E0, E1) : ndarray, shape (4, ...) each
        The part of the estimate that does not depend on the turns, and the part per
        turn, so that the estimate is ``E0 + E1 * |turns|``; units rad/s^k. Non-finite
        (``inf``) where the coefficients overflow.
    """
    w0, wF, n, T, om = np.broadcast_arrays(*map(np.asarray, (w0, wF, turns, duration, omega)))
    w0, wF, T, om = (np.abs(np.asarray(a, dtype=float)) for a in (w0, wF, T, om))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        o2T3 = om**2 * T**3
        # S_i = A_i T^i, split into the turns' part (per turn) and the rest.
        rest = np.stack(np.broadcast_arrays(*_estimate_terms(w0, wF, T, o2T3)))
        # sum_i i!/(i-k)! S_i / T^k for k = 0..3: a (4, 8) matrix against the S_i
        # (einsum's own loop: no threaded BLAS call for a batch of designs).
        Tk = np.stack([np.ones_like(T), T, T * T, T * T * T])
        eps = _ROUNDING_FACTOR * np.finfo(float).eps
        E0 = eps * np.einsum("ki,i...->k...", _FALLING, rest) / Tk
        E1 = eps * (_FALLING @ _PER_TURN).reshape((4,) + (1,) * T.ndim) / Tk
    return E0, E1


#: ``sum_i i!/(i-k)! x pi (70, 168, 140, 40)_i``: the per-turn sums of the estimate, rad.
_PER_TURN_SUMS = tuple(float(x) for x in _FALLING @ _PER_TURN)
#: :data:`_FALLING` as Python floats, and the estimate's ``2 eps``.
_FALLING_ROWS = tuple(tuple(float(x) for x in row) for row in _FALLING)
_EPS2 = _ROUNDING_FACTOR * float(np.finfo(float).eps)


_POWERS = np.array([3.0, 4.0, 5.0, 6.0, 7.0])


def closed_form_one(w0: float, wF: float, turns: float, duration: float,
                    omega: float) -> np.ndarray:
    """Return :func:`closed_form_coefficients` of one design, shape (8,), bit for bit.

    The same formula (:func:`_closed_form`) in Python floats, without the array
    overhead of a batch of one. The powers of ``T`` come from NumPy's ``power`` (whose
    SIMD loop rounds differently from the C library's ``pow`` that Python's ``**``
    calls), all five in one call.
    """
    T = float(duration)
    powers = np.power(np.full(5, T), _POWERS).tolist()
    return np.array(_closed_form(float(w0), float(wF), float(turns), T, float(omega),
                                 *powers))


def pitch_error_clear(w0: float, wF: float, turns: float, duration: float, omega: float,
                      coeffs) -> bool:
    """True when one design's pitch program is proven accurate enough, cheaply.

    :func:`rounding_error`'s estimate of ``theta'`` in Python floats: everything finite
    (coefficients and estimates) and the estimate within half of :data:`PITCH_RTOL` of
    the smaller end spin, so that rounding of the estimate cannot change the verdict of
    ``feedforward.precision_problems`` (False: not proven; ask it).
    """
    n, T = float(turns), abs(float(duration))
    a0, aF, om = abs(float(w0)), abs(float(wF)), abs(float(omega))
    if not all(math.isfinite(c) for c in coeffs.tolist()):
        return False
    rest = _estimate_terms(a0, aF, T, om * om * T**3)
    E0, E1 = [], []
    for k in range(4):
        Tk = T**k
        E0.append(_EPS2 * sum(f * r for f, r in zip(_FALLING_ROWS[k], rest, strict=True)) / Tk)
        E1.append(_EPS2 * _PER_TURN_SUMS[k] / Tk)
    if not all(math.isfinite(e0) and math.isfinite(e0 + e1 * n)
               for e0, e1 in zip(E0, E1, strict=True)):
        return False
    spin = min(abs(float(omega) + float(w0)), abs(float(omega) + float(wF)))
    return E0[1] + E1[1] * abs(n) <= 0.5 * PITCH_RTOL * spin
