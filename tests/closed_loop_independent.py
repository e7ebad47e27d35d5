"""The closed loop of the massless elastic model, written independently: the test route.

Plain Python and NumPy on the equations of docs/method.md and docs/simulation.md, no
code of the package: each re-plan's pitch polynomial is ``numpy.linalg.solve`` of the
8x8 boundary conditions (pitch and its first three derivatives at the re-plan instant
and at ``T_F``); the reel program is the massless law in closed form
(``L = L_k sqrt((omega + w_k)/(omega + theta')) exp(-G_g)``, ``L''`` from ``L' = L g``,
``T = m* (L ((omega + theta')^2 + omega^2 (3 cos^2 theta - 1)) - L'')``,
``l = L / (1 + T / EF_hat)``), flown exactly instead of tabulated; the plant (the 3-D
equations of the elastic model, an ideal reel) is integrated by scipy's ``solve_ivp``
(DOP853) between re-plans, with the plan's gravity integral ``G_g`` as an extra state.
Re-planning as the module notes of ``core/closed_loop.py`` describe it, for no
measurement noise, no damping, no reel lag, no refused plan, ``length_source="reel"``,
``length_rate="plan"`` and ``hold="length"``. In a Kepler orbit (:class:`Kepler`) the
same loop takes ``nu'(t)`` for ``omega`` in the law of docs/method.md ("The law in an
elliptic orbit": ``psi' = nu' + theta'``, ``g = (2 psi'' + 3 k sin 2theta)/(4 psi')``),
in the pitch equation (with ``-nu''``) and in the end conditions at ``T_F``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import polynomial as P
from scipy.integrate import quad, solve_ivp


def plan_coefficients(start, end, tau):
    """The pitch polynomial ``sum c_i s^i`` (s from the re-plan instant) meeting the
    value and three derivatives ``start`` at ``s = 0`` and ``end`` at ``s = tau``."""
    A = np.zeros((8, 8))
    b = np.zeros(8)
    for m in range(4):  # in x = s / tau, then scaled back
        A[m, m] = math.factorial(m)
        b[m] = start[m] * tau**m
        for i in range(m, 8):
            A[4 + m, i] = math.factorial(i) / math.factorial(i - m)
        b[4 + m] = end[m] * tau**m
    return np.linalg.solve(A, b) / tau ** np.arange(8)


def _derivatives(c):
    """The coefficient lists of the pitch polynomial ``c`` and its first three
    derivatives (plain floats: the plant's right-hand side is called ~10^5 times)."""
    out = [np.asarray(c, float)]
    for _ in range(3):
        out.append(P.polyder(out[-1]))
    return tuple(tuple(float(v) for v in d) for d in out)


def _horner(d, s):
    acc = 0.0
    for v in reversed(d):
        acc = acc * s + v
    return acc


def _pitch(ds, s):
    """Pitch and its first three derivatives at ``s`` (``ds`` of :func:`_derivatives`)."""
    return [_horner(d, s) for d in ds]


class Circle:
    """The circular orbit of rate ``omega`` (rad/s): ``(nu', nu'', nu''', k, k')``."""

    def __init__(self, omega):
        self.omega = omega

    def __call__(self, t):
        return self.omega, 0.0, 0.0, self.omega**2, 0.0


class Kepler:
    """The Kepler orbit of semi-major axis ``a`` (m), eccentricity ``e``, ``mu``
    (m^3/s^2) and true anomaly ``nu0`` (rad, in (-pi, pi)) at ``t = 0``:
    ``(nu', nu'', nu''', k, k')`` at ``t`` (s), ``k = mu/r^3``; Kepler's equation by
    Newton's method, ``nu' = h/r^2``, ``r' = (mu/h) e sin nu``, ``r'' = (mu/h) e cos nu
    nu'`` and their derivatives."""

    def __init__(self, a, e, mu, nu0):
        self.a, self.e, self.mu = a, e, mu
        self.n = math.sqrt(mu / a**3)
        self.h = math.sqrt(mu * a * (1.0 - e * e))
        E0 = 2.0 * math.atan(math.sqrt((1.0 - e) / (1.0 + e)) * math.tan(nu0 / 2.0))
        self.M0 = E0 - e * math.sin(E0)

    def __call__(self, t):
        a, e, mu, h = self.a, self.e, self.mu, self.h
        M = self.M0 + self.n * t
        E = M
        for _ in range(60):
            step = (E - e * math.sin(E) - M) / (1.0 - e * math.cos(E))
            E -= step
            if abs(step) < 1e-15 * (1.0 + abs(E)):
                break
        r = a * (1.0 - e * math.cos(E))
        nu = 2.0 * math.atan2(math.sqrt(1.0 + e) * math.sin(E / 2.0),
                              math.sqrt(1.0 - e) * math.cos(E / 2.0))
        w = h / r**2
        r1 = mu / h * e * math.sin(nu)
        r2 = mu / h * e * math.cos(nu) * w
        w1 = -2.0 * w * r1 / r
        w2 = -2.0 * (w1 * r1 + w * r2) / r + 2.0 * w * r1 * r1 / r**2
        k = mu / r**3
        return w, w1, w2, k, -3.0 * k * r1 / r


def _gravity_rate(ds, s, orbit, t0=0.0):
    th, th1 = _horner(ds[0], s), _horner(ds[1], s)
    w, _, _, k, _ = orbit(t0 + s)
    return 3.0 * k * math.sin(2.0 * th) / (4.0 * (w + th1))


def law(plan, s, G, orbit, m_star, EF, t0=0.0):
    """Reel length ``l`` (m) and tension ``T`` (N) of ``plan`` (pitch derivatives,
    initial length and spin rate) at local time ``s`` where its gravity integral is
    ``G``; the plan starts at ``t0`` (s) of the ``orbit``."""
    c, L0, w0 = plan
    th, th1, th2, th3 = _pitch(c, s)
    n1, n2, n3, k, k1 = orbit(t0 + s)
    psi1, psi2, psi3 = n1 + th1, n2 + th2, n3 + th3
    E = L0 * math.sqrt((orbit(t0)[0] + w0) / psi1) * math.exp(-G)
    N = 3.0 * k * math.sin(2.0 * th) + 2.0 * psi2
    dN = 3.0 * k1 * math.sin(2.0 * th) + 6.0 * k * math.cos(2.0 * th) * th1 + 2.0 * psi3
    D, dD = 4.0 * psi1, 4.0 * psi2
    g = -N / D
    dg = -(dN * D - N * dD) / (D * D)
    Ldd = E * (g * g + dg)
    T = m_star * (E * (psi1**2 + k * (3.0 * math.cos(th) ** 2 - 1.0)) - Ldd)
    return E / (1.0 + T / EF), T


def _plant(t, y, plan, t0, orbit, m_star, EF_hat, EF):
    L, Ld, th, thd, ph, phd, _ = y
    s = t - t0
    l, _ = law(plan, s, y[6], orbit, m_star, EF_hat, t0)
    T = max(EF * (L - l) / l, 0.0) if L > l else 0.0
    n1, n2, _, oo, _ = orbit(t)
    w = thd + n1
    st, ct, sp, cp = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
    return [Ld,
            L * (phd * phd + w * w * cp * cp + oo * (3.0 * ct * ct * cp * cp - 1.0))
            - T / m_star,
            thd,
            -2.0 * w * (Ld / L - phd * sp / cp) - 3.0 * oo * st * ct - n2,
            phd,
            -2.0 * Ld / L * phd - (w * w + 3.0 * oo * ct * ct) * sp * cp,
            _gravity_rate(plan[0], s, orbit, t0)]


def fly(y0, *, times, T_F, omega, m_star, EF, turns, final_length, design_coefficients,
        reel_length0, tension0, rtol=1e-10, atol=1e-11, orbit=None):
    """Fly the closed loop from ``y0`` (the elastic model's 6 states) to ``T_F``.

    ``times`` are the re-plan instants (s); ``EF`` the plant's stiffness (N); ``orbit``
    a :class:`Kepler` (default the circle of rate ``omega``). Returns the dense
    solutions, one per segment, as ``(t_start, t_end, OdeSolution)``.
    """
    orbit = Circle(omega) if orbit is None else orbit
    c_nom = _derivatives(design_coefficients)
    G_total = quad(lambda t: _gravity_rate(c_nom, t, orbit), 0.0, T_F, limit=500,
                   epsabs=1e-14, epsrel=1e-13)[0]
    w_end, n2_end, n3_end, k_end, _ = orbit(T_F)
    plan, plan_t0 = (c_nom, float(y0[0]), float(y0[3])), 0.0  # only its pitch is read
    y = np.asarray(y0, float)
    cmd, T_plan = reel_length0, tension0
    sum_te = sum_ee = 0.0
    G_nom, t_prev = 0.0, 0.0
    pieces = []
    for k, t_k in enumerate(times):
        G_nom += quad(lambda t: _gravity_rate(c_nom, t, orbit), t_prev, t_k, limit=200,
                      epsabs=1e-15, epsrel=1e-13)[0]
        t_prev = t_k
        th_m, sp_m, L_m = y[2], y[3], y[0]
        T_meas = max(EF * (L_m - cmd) / cmd, 0.0)
        strain = (L_m - cmd) / cmd
        if strain > 0.0 and T_meas > 0.0:
            sum_te += T_meas * strain
            sum_ee += strain * strain
        EF_hat = sum_te / sum_ee if sum_ee > 0.0 else EF
        n1, n2, _, kk, _ = orbit(t_k)
        K = (n1 + sp_m) * L_m**2  # the slow length and spin
        L_m = cmd * (1.0 + T_plan / EF_hat)
        sp_m = K / L_m**2 - n1
        th_p, w_p, a_p, jerk = _pitch(plan[0], t_k - plan_t0)
        Ld_m = -L_m * (3.0 * kk * math.sin(2.0 * th_p) + 2.0 * (n2 + a_p)) / (
            4.0 * (n1 + w_p))
        r = L_m * math.exp(-(G_total - G_nom)) / final_length
        wF = (n1 + sp_m) * r * r - w_end
        accel = -2.0 * (n1 + sp_m) * Ld_m / L_m - 1.5 * kk * math.sin(2.0 * th_m) - n2
        c = plan_coefficients((th_m, sp_m, accel, jerk),
                              (2.0 * math.pi * turns, wF, -n2_end,
                               -n3_end - 3.0 * k_end * wF), T_F - t_k)
        plan, plan_t0 = (_derivatives(c), L_m, sp_m), t_k
        t_next = times[k + 1] if k + 1 < len(times) else T_F
        sol = solve_ivp(_plant, (t_k, t_next), [*y[:6], 0.0], method="DOP853",
                        rtol=rtol, atol=atol, dense_output=True,
                        args=(plan, plan_t0, orbit, m_star, EF_hat, EF))
        assert sol.success, sol.message
        pieces.append((t_k, t_next, sol.sol))
        y = sol.y[:, -1]
        cmd, T_plan = law(plan, t_next - t_k, y[6], orbit, m_star, EF_hat, t_k)
    return pieces


def at(pieces, t):
    """The 6 states of the flown pieces at the times ``t`` (within ``[0, T_F]``)."""
    out = np.empty((len(t), 6))
    for i, ti in enumerate(t):
        for t0, t1, sol in pieces:
            if t0 <= ti <= t1:
                out[i] = sol(ti)[:6]
                break
    return out
