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
    npi = n * np.pi
    o2 = om**2
    T3 = T**3
    c = np.zeros((8,) + w0.shape)
    c[1] = w0
    c[3] = -o2 * w0 / 2
    c[4] = -(-140 * npi + 40 * w0 * T + 30 * wF * T - 4 * o2 * w0 * T3 - o2 * wF * T3) / (2 * T**4)
    c[5] = -3 * (112 * npi - 30 * w0 * T - 26 * wF * T + 2 * o2 * w0 * T3 + o2 * wF * T3) / (
        2 * T**5
    )
    c[6] = -(-280 * npi + 72 * w0 * T + 68 * wF * T - 4 * o2 * w0 * T3 - 3 * o2 * wF * T3) / (
        2 * T**6
    )
    c[7] = -(80 * npi - 20 * w0 * T - 20 * wF * T + o2 * w0 * T3 + o2 * wF * T3) / (2 * T**7)
    return c


def boundary_conditions(w0, wF, turns, omega) -> tuple[tuple, tuple]:
    """Return the start and end states ``(theta, theta', theta'', theta''')`` of the law.

    ``theta'''`` follows from ``L'' = 0`` at both ends (paper (13), (17) corrected).
    """
    o2 = np.asarray(omega, dtype=float) ** 2
    start = (0.0 * o2, np.asarray(w0, float), 0.0 * o2, -3 * o2 * w0)
    end = (2 * np.pi * np.asarray(turns, float), np.asarray(wF, float), 0.0 * o2, -3 * o2 * wF)
    return start, end


def _condition_matrix() -> np.ndarray:
    """Return the 8x8 matrix of d^k/dtau^k tau^i at tau = 0 and tau = 1."""
    A = np.zeros((8, 8))
    for k in range(4):
        A[k, k] = factorial(k)
        for i in range(k, 8):
            A[4 + k, i] = factorial(i) / factorial(i - k)
    return A


_A = _condition_matrix()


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
    scale = np.max(np.abs(d))
    roots = np.roots(d[::-1] / scale) if np.any(d[1:]) else np.array([])
    real = roots[np.abs(roots.imag) <= 1e-7].real
    inside = np.sort(real[(real >= -1e-12) & (real <= 1 + 1e-12)])
    if inside.size:
        return float(np.clip(inside[0], 0.0, 1.0) * T)
    return None
