"""The programs of a re-planned law over one short segment, in compiled code.

Closed-loop re-planning tabulates a new law every tenth of a second on a handful of
nodes. :func:`tetherdeploy.core.replan.plan_programs` does that with the vectorised
jets of :mod:`tetherdeploy.core.jets`, whose fixed NumPy overhead (about 0.5 ms a call)
would be most of a closed-loop run. This module evaluates the same law (SPEC.md, the
feedforward law, items 2 to 4) with the same truncated Taylor arithmetic node by node
in one compiled loop: the length ``L = L0 exp(-int g)`` with
``g = (3 omega^2 sin 2theta + 2 theta'') / (4 (omega + theta'))``, the in-plane tension
``T = m* {-L'' + L [(omega + theta')^2 + 3 omega^2 cos^2 theta - omega^2]}`` and the
unstretched length ``l = L / (1 + T / EF)``, each with its derivatives to rounding
error; the gravity part of the integral by Gauss-Legendre quadrature on each interval,
as :func:`tetherdeploy.core.length_program.gravity_integral_table` does.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.length_program import DEFAULT_NODES

__all__ = ["segment_programs"]

_X, _W = np.polynomial.legendre.leggauss(DEFAULT_NODES)

#: Orders: the length jet to L^(5) gives the reel command to its third derivative.
_LORDER = 5


@numba.njit(cache=True, inline="always")
def _poly(c, s, k):
    """Return the k-th derivative of sum c_i s^i at s."""
    acc = 0.0
    for i in range(7, k - 1, -1):
        f = 1.0
        for j in range(k):
            f *= i - j
        acc = acc * s + f * c[i]
    return acc


@numba.njit(cache=True, inline="always")
def _gravity_integrand(c, omega, s):
    th = _poly(c, s, 0)
    w = _poly(c, s, 1)
    return 3.0 * omega * omega * math.sin(2.0 * th) / (4.0 * (omega + w))


@numba.njit(cache=True)
def _segment(c, s, omega, L0, w0, m_star, EF, xq, wq, out):
    n = s.size
    K = _LORDER
    th = np.empty(K + 2)
    s2 = np.empty(K)
    c2 = np.empty(K)
    num = np.empty(K)
    den = np.empty(K)
    g = np.empty(K)
    G = np.empty(K + 1)
    E = np.empty(K + 1)
    spin = np.empty(K - 1)
    sp2 = np.empty(K - 1)
    br = np.empty(K - 1)
    T = np.empty(K - 1)
    lj = np.empty(K - 1)
    dj = np.empty(K - 1)
    grav = 0.0
    prev = 0.0
    for m in range(n):
        sm = s[m]
        # Gravity part of the integral: one Gauss-Legendre piece per interval.
        half = 0.5 * (sm - prev)
        if half != 0.0:
            mid = 0.5 * (sm + prev)
            acc = 0.0
            for q in range(xq.size):
                acc += wq[q] * _gravity_integrand(c, omega, mid + half * xq[q])
            grav += half * acc
        prev = sm
        # Pitch jet theta^(k)/k!, k = 0..K+1.
        fact = 1.0
        for k in range(K + 2):
            if k > 0:
                fact *= k
            th[k] = _poly(c, sm, k) / fact
        # sin and cos of 2 theta (jets of order K-1).
        s2[0] = math.sin(2.0 * th[0])
        c2[0] = math.cos(2.0 * th[0])
        for k in range(1, K):
            a = 0.0
            b = 0.0
            for j in range(1, k + 1):
                a += j * 2.0 * th[j] * c2[k - j]
                b += j * 2.0 * th[j] * s2[k - j]
            s2[k] = a / k
            c2[k] = -b / k
        # g = (3 omega^2 sin 2theta + 2 theta'') / (4 (omega + theta')).
        for k in range(K):
            num[k] = 3.0 * omega * omega * s2[k] + 2.0 * (k + 1) * (k + 2) * th[k + 2]
            den[k] = 4.0 * (k + 1) * th[k + 1]
        den[0] += 4.0 * omega
        for k in range(K):
            a = num[k]
            for j in range(1, k + 1):
                a -= den[j] * g[k - j]
            g[k] = a / den[0]
        # G = int g with G(s) = 1/2 ln((omega + theta') / (omega + w0)) + G_grav.
        G[0] = 0.5 * math.log((omega + th[1]) / (omega + w0)) + grav
        for k in range(1, K + 1):
            G[k] = g[k - 1] / k
        # L = L0 exp(-G).
        E[0] = math.exp(-G[0])
        for k in range(1, K + 1):
            a = 0.0
            for j in range(1, k + 1):
                a += j * (-G[j]) * E[k - j]
            E[k] = a / k
        # Tension jet (K - 1 entries): m* (-L'' + L [(omega + theta')^2 + 1.5 o2 c2 + 0.5 o2]).
        nT = K - 1
        o2 = omega * omega
        for k in range(nT):
            spin[k] = (k + 1) * th[k + 1]
        spin[0] += omega
        for k in range(nT):
            a = 0.0
            for j in range(k + 1):
                a += spin[j] * spin[k - j]
            sp2[k] = a
            br[k] = sp2[k] + 1.5 * o2 * c2[k]
        br[0] += 0.5 * o2
        for k in range(nT):
            a = 0.0
            for j in range(k + 1):
                a += L0 * E[j] * br[k - j]
            T[k] = m_star * (-(k + 1) * (k + 2) * L0 * E[k + 2] + a)
        # Reel jet l = L / (1 + T / EF).
        for k in range(nT):
            dj[k] = T[k] / EF
        dj[0] += 1.0
        for k in range(nT):
            a = L0 * E[k]
            for j in range(1, k + 1):
                a -= dj[j] * lj[k - j]
            lj[k] = a / dj[0]
        out[0, m] = lj[0]
        out[1, m] = lj[1]
        out[2, m] = 2.0 * lj[2]
        out[3, m] = 6.0 * lj[3]
        out[4, m] = T[0]
        out[5, m] = T[1]
        out[6, m] = 2.0 * T[2]
        out[7, m] = L0 * E[0]


def segment_programs(coefficients, s, *, omega: float, initial_length: float,
                     initial_spin_rate: float, reduced_mass: float,
                     axial_stiffness: float) -> dict:
    """Return the reel and tension programs of a plan at local times ``s`` (from 0).

    Parameters
    ----------
    coefficients : ndarray, shape (8,)
        The plan's pitch polynomial in local time (rad/s^i).
    s : ndarray, shape (n,)
        Local times, s, increasing from ``s[0] >= 0``; the gravity integral starts at 0.
    omega, initial_length, initial_spin_rate, reduced_mass, axial_stiffness : float
        rad/s, m, rad/s, kg, N (the plan's ``L`` and ``theta'`` at ``s = 0``).

    Returns
    -------
    dict of str to ndarray, shape (n,)
        ``reel_length`` m, ``reel_speed`` m/s, ``reel_accel`` m/s^2, ``reel_jerk``
        m/s^3, ``tension`` N, ``tension_rate`` N/s, ``tension_accel`` N/s^2, ``length``
        m.
    """
    s = np.ascontiguousarray(s, dtype=float)
    out = np.empty((8, s.size))
    _segment(np.ascontiguousarray(coefficients, dtype=float), s, float(omega),
             float(initial_length), float(initial_spin_rate), float(reduced_mass),
             float(axial_stiffness), _X, _W, out)
    names = ("reel_length", "reel_speed", "reel_accel", "reel_jerk", "tension",
             "tension_rate", "tension_accel", "length")
    return dict(zip(names, out, strict=True))
