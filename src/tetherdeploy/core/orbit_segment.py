"""The closed loop's re-planning pieces in a Kepler orbit, compiled (massless cable).

The law of docs/method.md ("The law in an elliptic orbit"), in the form the compiled
closed loop (:mod:`tetherdeploy.core.closed_loop`) needs between two re-plans: with
``psi' = nu' + theta'`` the tether's absolute rate and ``k = mu / r^3``,

    L'/L = -g,   g = (2 psi'' + 3 k sin 2theta) / (4 psi'),
    L = L0 sqrt(psi'(0) / psi'(s)) exp(-G_g),   G_g = integral_0^s 3 k sin 2theta / (4 psi'),
    T = m* {-L'' + L [psi'^2 + k (3 cos^2 theta - 1)]},   l = L / (1 + T / EF),

over a plan's local time ``s`` from its start ``t0``. The orbit is the one the models
fly: :func:`tetherdeploy.core.orbit_motion.kepler_frame` at each node gives ``nu'``,
``nu''`` and ``k``; their higher derivatives come from the jet (truncated Taylor series)
of ``q = r / a`` by its equation of motion ``q'' = n^2 ((1 - e^2) / q^3 - 1 / q^2)``
(``nu' = n sqrt(1 - e^2) / q^2``, ``k = n^2 / q^3``), no differencing. ``G_g`` is
8-node Gauss-Legendre on each node interval (the nodes of the closed loop are a design's
spacing apart, a few hundredths of a second: the integrand is a smooth function of a
phase that moves a fraction of a radian over one). On a circle the closed loop keeps
its own law (:func:`tetherdeploy.core.deployment_law.segment_law`), bit for bit; these
functions are for ``e > 0`` (on ``e = 0`` they give that law to its rounding).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.orbit_motion import kepler_frame

__all__ = ["orbit_jets", "plan_length_rate", "segment_law_orbit"]

#: Order of the orbit's and the pitch's jets: the reel's third derivative takes ``L`` to
#: order 5, hence ``g`` to order 4 and ``psi'`` to order 5.
ORDER = 5

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
_jit_inline = numba.njit(cache=True, inline="always", error_model="numpy")


@_jit_inline
def orbit_jets(t, e, n, M0, nu1, k):
    """Fill ``nu1`` and ``k`` with the jets ``f^(j)/j!``, ``j = 0..ORDER``, of ``nu'`` and
    ``mu / r^3`` at time ``t`` (s) of the Kepler orbit (``e``, mean motion ``n`` rad/s,
    mean anomaly ``M0`` rad at ``t = 0``, as :func:`kepler_frame` takes them)."""
    _, w, w1, kk = kepler_frame(t, e, n, M0)
    s = math.sqrt(1.0 - e * e)
    q = np.empty(ORDER + 1)
    p2 = np.empty(ORDER + 1)  # q^-2
    p3 = np.empty(ORDER + 1)  # q^-3
    q[0] = math.sqrt(n * s / w)
    q[1] = -0.5 * q[0] * w1 / w  # r'/r = -nu'' / (2 nu')
    p2[0] = 1.0 / (q[0] * q[0])
    p3[0] = p2[0] / q[0]
    n2 = n * n
    for j in range(ORDER + 1):
        if j > 0:  # the power jets' order j takes q to order j
            a2 = 0.0
            a3 = 0.0
            for i in range(1, j + 1):
                a2 += (-1.0 * i - j) * q[i] * p2[j - i]
                a3 += (-2.0 * i - j) * q[i] * p3[j - i]
            p2[j] = a2 / (j * q[0])
            p3[j] = a3 / (j * q[0])
        if j + 2 <= ORDER:
            q[j + 2] = n2 * ((1.0 - e * e) * p3[j] - p2[j]) / ((j + 2) * (j + 1))
    ns = n * s
    for j in range(ORDER + 1):
        nu1[j] = ns * p2[j]
        k[j] = n2 * p3[j]
    # the values themselves as kepler_frame gives them (what the plant flies)
    nu1[0] = w
    k[0] = kk


@_jit_inline
def _pitch_jet(c, x, th):
    """``th[j] = theta^(j)(x) / j!``, ``j = 0..ORDER + 1``, of the polynomial ``c`` (8,)."""
    for j in range(ORDER + 2):
        acc = 0.0
        for i in range(7, j - 1, -1):
            acc = acc * x + _binom(i, j) * c[i]
        th[j] = acc


@_jit_inline
def _binom(i, j):
    out = 1.0
    for m in range(j):
        out = out * (i - m) / (m + 1)
    return out


@_jit_inline
def _integrand(c, t0, e, n, M0, u):
    """``3 k sin 2theta / (4 psi')`` at local time ``u`` of the plan ``c`` started at ``t0``."""
    th = ((((((c[7] * u + c[6]) * u + c[5]) * u + c[4]) * u + c[3]) * u + c[2]) * u
          + c[1]) * u + c[0]
    sp = (((((7.0 * c[7] * u + 6.0 * c[6]) * u + 5.0 * c[5]) * u + 4.0 * c[4]) * u
           + 3.0 * c[3]) * u + 2.0 * c[2]) * u + c[1]
    _, w, _, kk = kepler_frame(t0 + u, e, n, M0)
    return 0.75 * kk * math.sin(2.0 * th) / (w + sp)


@_jit_inline
def _gl(c, t0, e, n, M0, a, b, xq, wq):
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    acc = 0.0
    for i in range(xq.size):
        acc += _integrand(c, t0, e, n, M0, mid + half * xq[i]) * wq[i]
    return half * acc


@_jit
def plan_length_rate(c, x, length, nu1, nu2, k):
    """Return ``L' = -L g`` of the plan ``c`` at local time ``x``, m/s, where the orbit
    has ``nu' = nu1`` (rad/s), ``nu'' = nu2`` (rad/s^2) and ``mu/r^3 = k`` (1/s^2)."""
    th = 0.0
    w = 0.0
    a = 0.0
    xp = 1.0
    for i in range(8):
        th += c[i] * xp
        if i + 1 < 8:
            w += (i + 1) * c[i + 1] * xp
        if i + 2 < 8:
            a += (i + 2) * (i + 1) * c[i + 2] * xp
        xp *= x
    return -length * (2.0 * (nu2 + a) + 3.0 * k * math.sin(2.0 * th)) / (4.0 * (nu1 + w))


@_jit
def segment_law_orbit(c, s, t0, e, n, M0, L0, w0, m_star, EF, xq, wq, out):
    """Fill ``out`` (8, n) with the reel and tension programs of a plan in a Kepler orbit.

    The plan ``c`` (8,), a pitch polynomial in the local time ``s = t - t0`` (``t0``
    its start, s), starts at length ``L0`` (m) and spin rate ``w0`` (rad/s, relative to
    the orbital frame); ``s`` (increasing from ``s[0] >= 0``) are the nodes. The orbit:
    ``e``, mean motion ``n`` (rad/s), mean anomaly ``M0`` (rad) at ``t = 0``. ``G_g``
    from ``s = 0``: Gauss-Legendre (nodes ``xq``, weights ``wq``) on ``[0, s[0]]`` in
    pieces no wider than the first node interval, then on each node interval. Rows as
    :func:`tetherdeploy.core.deployment_law.segment_law`'s: reel_length m, reel_speed
    m/s, reel_accel m/s^2, reel_jerk m/s^3, tension N, tension_rate N/s, tension_accel
    N/s^2, length m.
    """
    m = s.size
    if m == 0:
        return
    K = ORDER
    th = np.empty(K + 2)
    nu1 = np.empty(K + 1)
    kj = np.empty(K + 1)
    W = np.empty(K + 1)  # psi'
    S = np.empty(K + 1)  # sin 2theta
    C = np.empty(K + 1)  # cos 2theta
    g = np.empty(K)
    E = np.empty(K + 1)  # L
    B = np.empty(4)
    T = np.empty(4)
    lj = np.empty(4)
    _, w_start, _, _ = kepler_frame(t0, e, n, M0)
    psi0 = w_start + w0
    G = 0.0
    if s[0] > 0.0:
        width = s[1] - s[0] if m > 1 else s[0]
        pieces = 1
        if width > 0.0 and s[0] > width:
            pieces = int(math.ceil(s[0] / width))
        for p in range(pieces):
            G += _gl(c, t0, e, n, M0, s[0] * p / pieces, s[0] * (p + 1) / pieces, xq, wq)
    inv_EF = 1.0 / EF
    for jn in range(m):
        x = s[jn]
        if jn > 0:
            G += _gl(c, t0, e, n, M0, s[jn - 1], x, xq, wq)
        _pitch_jet(c, x, th)
        orbit_jets(t0 + x, e, n, M0, nu1, kj)
        for j in range(K + 1):
            W[j] = nu1[j] + (j + 1) * th[j + 1]
        # sin and cos of f = 2 theta: (S)' = f' C, (C)' = -f' S
        S[0] = math.sin(2.0 * th[0])
        C[0] = math.cos(2.0 * th[0])
        for j in range(1, K + 1):
            a_s = 0.0
            a_c = 0.0
            for i in range(1, j + 1):
                fi = i * 2.0 * th[i]
                a_s += fi * C[j - i]
                a_c += fi * S[j - i]
            S[j] = a_s / j
            C[j] = -a_c / j
        # g = (2 psi'' + 3 k sin 2theta) / (4 psi'), to order K - 1
        for j in range(K):
            num = 2.0 * (j + 1) * W[j + 1]
            for i in range(j + 1):
                num += 3.0 * kj[i] * S[j - i]
            for i in range(1, j + 1):
                num -= 4.0 * W[i] * g[j - i]
            g[j] = num / (4.0 * W[0])
        # L = L0 sqrt(psi'(0) / psi') exp(-G_g), L' = -g L
        E[0] = L0 * math.sqrt(psi0 / W[0]) * math.exp(-G)
        for j in range(K):
            acc = 0.0
            for i in range(j + 1):
                acc += g[i] * E[j - i]
            E[j + 1] = -acc / (j + 1)
        # B = psi'^2 + k (3 cos^2 theta - 1) = psi'^2 + k (0.5 + 1.5 cos 2theta)
        for j in range(4):
            acc = 0.0
            for i in range(j + 1):
                acc += W[i] * W[j - i] + kj[i] * ((0.5 if j - i == 0 else 0.0)
                                                  + 1.5 * C[j - i])
            B[j] = acc
        for j in range(4):
            acc = -(j + 1) * (j + 2) * E[j + 2]
            for i in range(j + 1):
                acc += E[i] * B[j - i]
            T[j] = m_star * acc
        # l (1 + T / EF) = L
        rr = 1.0 / (1.0 + T[0] * inv_EF)
        for j in range(4):
            acc = E[j]
            for i in range(1, j + 1):
                acc -= T[i] * inv_EF * lj[j - i]
            lj[j] = acc * rr
        out[0, jn] = lj[0]
        out[1, jn] = lj[1]
        out[2, jn] = 2.0 * lj[2]
        out[3, jn] = 6.0 * lj[3]
        out[4, jn] = T[0]
        out[5, jn] = T[1]
        out[6, jn] = 2.0 * T[2]
        out[7, jn] = E[0]
