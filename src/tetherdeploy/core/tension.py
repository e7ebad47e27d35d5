"""Tension, elongation, reel command, gravitational torque and angular momentum.

All functions act on jets (see :mod:`tetherdeploy.core.jets`) so that the reel speed
and acceleration come out exactly.

References
----------
Paper eq. (20), with ``cos^2 phi`` (SPEC.md errata); SPEC.md items 3 to 6.
"""

from __future__ import annotations

import numpy as np

from tetherdeploy.core import jets


def tension_jet(L: np.ndarray, theta: np.ndarray, omega, reduced_mass) -> np.ndarray:
    """Return the jet of the in-plane cable tension, N.

    ``T = m* {-L'' + L [(omega + theta')^2 + 3 omega^2 cos^2 theta - omega^2]}``.

    Parameters
    ----------
    L : ndarray, shape (K + 1, ...)
        Length jet, m.
    theta : ndarray, shape (>= K, ...)
        Pitch jet, rad.
    omega : array_like
        Orbital rate, rad/s.
    reduced_mass : array_like
        ``m* = m1 m2 / (m1 + m2)``, kg.

    Returns
    -------
    ndarray, shape (K - 1, ...)
    """
    K = len(L) - 1
    o2 = np.asarray(omega, dtype=float) ** 2
    n = K - 1  # entries of the result
    spin = jets.derivative(theta)[:n].copy()
    spin[0] = spin[0] + omega
    _, c2 = jets.sin_cos(2.0 * theta[:n])
    bracket = jets.mul(spin, spin) + 1.5 * o2 * c2
    bracket[0] = bracket[0] + 1.5 * o2 - o2  # 3 cos^2 = 1.5 (1 + cos 2theta)
    accel = jets.derivative(jets.derivative(L))
    return reduced_mass * (-accel + jets.mul(L[:n], bracket))


def reel_jet(L: np.ndarray, T: np.ndarray, axial_stiffness) -> np.ndarray:
    """Return the jet of the unstretched length the reel pays out, ``l = L / (1 + T/EF)``, m."""
    n = len(T)
    den = T / axial_stiffness
    den[0] = den[0] + 1.0
    return jets.div(L[:n], den)


def gravity_torque(L, theta, omega, reduced_mass) -> np.ndarray:
    """Return the gravity-gradient torque about the orbit normal, N m.

    ``M = -3 omega^2 m* L^2 sin theta cos theta`` (SPEC.md item 5).
    """
    return -1.5 * np.asarray(omega) ** 2 * reduced_mass * L**2 * np.sin(2.0 * theta)


def angular_momentum(L, spin_rate, omega, reduced_mass) -> np.ndarray:
    """Return the relative angular momentum ``m* L^2 (omega + theta')``, kg m^2/s."""
    return reduced_mass * L**2 * (omega + spin_rate)
