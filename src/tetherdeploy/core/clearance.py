"""The clearance from the spacecraft to the tether along a run, in one compiled loop.

The same quantities as :mod:`tetherdeploy.core.models.centre_of_mass` (the
Clohessy-Wiltshire drift of the centre of mass from the spacecraft, the positions of
the two bodies, the distance from the spacecraft to the segment between them), computed
sample by sample without the temporaries of the vectorised form: a Monte Carlo run has
tens of thousands of samples and the vectorised form would cost more than the run's
integration. The same formulas as the vectorised functions, without their zero terms
(the centre starts at the spacecraft) and with one division by the orbit rate: the
numbers agree to rounding (tests/test_simulate.py). In an elliptic orbit the drift is
given (:func:`~tetherdeploy.core.models.centre_of_mass.kepler_drift`, the difference
of two Kepler orbits) and the distance is the vectorised one.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["clearance_series"]


@numba.njit(cache=True)
def _series(t, L, theta, phi, u0, v0, w0, n, m1, m2, out):
    total = m1 + m2
    f_low = m2 / total
    f_up = m1 / total
    # The Clohessy-Wiltshire drift of a centre starting at the spacecraft (zero initial
    # offset, so the offset terms of the general solution vanish), per unit 1/n.
    inv_n = 1.0 / n if n != 0.0 else 0.0
    for k in range(t.size):
        tk = t[k]
        if n == 0.0:
            cx, cy, cz = u0 * tk, v0 * tk, w0 * tk
        else:
            s = math.sin(n * tk)
            omc = 2.0 * math.sin(0.5 * n * tk) ** 2
            cx = (u0 * s + 2.0 * v0 * omc) * inv_n
            cy = (-2.0 * u0 * omc + v0 * (4.0 * s - 3.0 * n * tk)) * inv_n
            cz = w0 * s * inv_n
        cp = math.cos(phi[k])
        rx = L[k] * cp * math.cos(theta[k])
        ry = L[k] * cp * math.sin(theta[k])
        rz = L[k] * math.sin(phi[k])
        ax, ay, az = cx - f_low * rx, cy - f_low * ry, cz - f_low * rz
        bx, by, bz = cx + f_up * rx, cy + f_up * ry, cz + f_up * rz
        abx, aby, abz = bx - ax, by - ay, bz - az
        apx, apy, apz = 0.0 - ax, 0.0 - ay, 0.0 - az
        denom = abx * abx + aby * aby + abz * abz
        s_seg = (apx * abx + apy * aby + apz * abz) / denom if denom > 0 else 0.0
        if s_seg < 0.0:
            s_seg = 0.0
        elif s_seg > 1.0:
            s_seg = 1.0
        dx = 0.0 - (ax + s_seg * abx)
        dy = 0.0 - (ay + s_seg * aby)
        dz = 0.0 - (az + s_seg * abz)
        out[k] = math.sqrt(dx * dx + dy * dy + dz * dz)


def clearance_series(t, length, pitch, roll, velocity, omega: float, m1: float,
                     m2: float, *, centre=None) -> np.ndarray:
    """Return the distance from the spacecraft to the tether at the samples, m.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Times since push-off, s.
    length, pitch, roll : ndarray, shape (m,)
        ``L`` (m), ``theta`` and ``phi`` (rad) of the relative vector from the lower
        (first) to the upper (second) body.
    velocity : sequence of 3 floats
        Velocity of the centre of mass at push-off relative to the spacecraft (orbital
        frame), m/s; the centre starts at the spacecraft.
    omega : float
        Orbital rate, rad/s.
    m1, m2 : float
        Masses of the lower and upper body, kg.
    centre : ndarray, shape (3, m), optional
        The drift of the centre of mass from the spacecraft, m, where it is not the
        Clohessy-Wiltshire one of ``velocity`` and ``omega`` (an elliptic orbit).
    """
    if centre is not None:
        from tetherdeploy.core.models.centre_of_mass import body_positions, segment_distance

        L, th, ph = (np.asarray(x, dtype=float) for x in (length, pitch, roll))
        rel = np.stack([L * np.cos(ph) * np.cos(th), L * np.cos(ph) * np.sin(th),
                        L * np.sin(ph)])
        lower, upper = body_positions(np.asarray(centre, dtype=float), rel, m1, m2)
        return segment_distance(np.zeros(3), lower, upper)
    t = np.ascontiguousarray(t, dtype=float)
    out = np.empty(t.size)
    u0, v0, w0 = (float(x) for x in velocity)
    _series(t, np.ascontiguousarray(length, dtype=float),
            np.ascontiguousarray(pitch, dtype=float), np.ascontiguousarray(roll, dtype=float),
            u0, v0, w0, float(omega), float(m1), float(m2), out)
    return out
