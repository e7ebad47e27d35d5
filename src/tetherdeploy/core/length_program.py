"""Length program: the feedforward law ``L(t)`` and its exact derivatives.

From the in-plane pitch equation, ``L'/L = -g`` with
``g = (3 omega^2 sin 2theta + 2 theta'') / (4 (omega + theta'))``, so

    L(t) = L0 exp(-G(t)),   G(t) = integral_0^t g dtau.

The ``theta''`` part integrates in closed form, ``(1/2) ln((omega + theta')/(omega + w0))``
(conservation of angular momentum); only the gravity-gradient part
``G_g = integral 3 omega^2 sin 2theta / (4 (omega + theta')) dtau`` needs a quadrature,
done by composite Gauss-Legendre on the sample intervals. Derivatives of ``L`` come
from Taylor-jet arithmetic on ``L = L0 exp(-G)``, ``G' = g``: exact, no differencing.

References
----------
Paper eqs. (2), (3) and (11); SPEC.md, "The feedforward law", item 2.
"""

from __future__ import annotations

import numpy as np

from tetherdeploy.core import jets
from tetherdeploy.core.pitch_program import pitch_jet

#: Gauss-Legendre nodes per sample interval (exact for degree 15 polynomials).
DEFAULT_NODES = 8


def gravity_integrand(coeffs: np.ndarray, omega, t) -> np.ndarray:
    """Return ``3 omega^2 sin(2 theta) / (4 (omega + theta'))`` at ``t``, 1/s."""
    th = pitch_jet(coeffs, t, 1)
    return 3.0 * np.asarray(omega) ** 2 * np.sin(2.0 * th[0]) / (4.0 * (omega + th[1]))


def gravity_integral_table(
    coeffs: np.ndarray, omega, t_grid: np.ndarray, nodes: int = DEFAULT_NODES
) -> np.ndarray:
    """Return ``G_g`` at every grid time (cumulative Gauss-Legendre quadrature).

    Parameters
    ----------
    coeffs : ndarray, shape (8, ...)
        Pitch coefficients; trailing axes broadcast with ``t_grid[..., 0]``.
    omega : array_like
        Orbital rate, rad/s (broadcasts like a coefficient).
    t_grid : ndarray, shape (..., N)
        Increasing times starting at 0, s.
    nodes : int
        Gauss-Legendre nodes per interval.

    Returns
    -------
    ndarray, shape (..., N)
        ``G_g(t_grid)``, dimensionless.
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    a, b = t_grid[..., :-1], t_grid[..., 1:]
    half = 0.5 * (b - a)
    tq = (0.5 * (a + b))[..., None] + half[..., None] * x  # (..., N-1, q)
    cq = coeffs[..., None, None]
    om = np.asarray(omega)[..., None, None]
    fq = gravity_integrand(cq, om, tq)
    pieces = half * np.sum(fq * w, axis=-1)
    zero = np.zeros(pieces.shape[:-1] + (1,))
    return np.concatenate([zero, np.cumsum(pieces, axis=-1)], axis=-1)


def gravity_integral_at(
    t, t_grid: np.ndarray, table: np.ndarray, coeffs: np.ndarray, omega, nodes: int = DEFAULT_NODES
) -> np.ndarray:
    """Return ``G_g(t)`` at arbitrary times of one design from its grid table.

    Parameters
    ----------
    t : array_like
        Times in ``[0, T]``, s.
    t_grid, table : ndarray, shape (N,)
        The grid and ``gravity_integral_table`` on it.
    coeffs : ndarray, shape (8,)
    omega : float
    """
    t = np.asarray(t, dtype=float)
    i = np.clip(np.searchsorted(t_grid, t, side="right") - 1, 0, len(t_grid) - 2)
    a = t_grid[i]
    x, w = np.polynomial.legendre.leggauss(nodes)
    half = 0.5 * (t - a)
    tq = (0.5 * (a + t))[..., None] + half[..., None] * x
    fq = gravity_integrand(coeffs[(...,) + (None,) * tq.ndim], omega, tq)
    return table[i] + half * np.sum(fq * w, axis=-1)


def length_jet(
    coeffs: np.ndarray, omega, initial_length, initial_spin_rate, t, gravity_integral, order: int
) -> tuple[np.ndarray, np.ndarray]:
    """Return the jets of ``L`` and of ``theta`` at ``t``.

    Parameters
    ----------
    coeffs : ndarray, shape (8, ...)
        Pitch coefficients, broadcasting with ``t``.
    omega, initial_length, initial_spin_rate : array_like
        Orbital rate (rad/s), ``L0`` (m), ``w0`` (rad/s), broadcasting with ``t``.
    t : array_like
        Times, s.
    gravity_integral : array_like
        ``G_g(t)`` from :func:`gravity_integral_table` or :func:`gravity_integral_at`.
    order : int
        Highest derivative of ``L``.

    Returns
    -------
    L_jet : ndarray, shape (order + 1, ...)
        ``L^(k) / k!``, m/s^k.
    theta_jet : ndarray, shape (order + 2, ...)
        ``theta^(k) / k!``, rad/s^k.
    """
    omega = np.asarray(omega, dtype=float)
    th = pitch_jet(coeffs, t, order + 1)
    s2, _ = jets.sin_cos(2.0 * th[:order])
    spin = jets.derivative(th)  # theta' jet, order `order`
    accel = jets.derivative(spin)  # theta'' jet, order `order - 1`
    num = 3.0 * omega**2 * s2 + 2.0 * accel
    den = 4.0 * spin[:order]
    den[0] = den[0] + 4.0 * omega
    g = jets.div(num, den)
    G0 = 0.5 * np.log((omega + spin[0]) / (omega + initial_spin_rate)) + gravity_integral
    G = jets.integral(g, G0)
    return initial_length * jets.exp(-G), th
