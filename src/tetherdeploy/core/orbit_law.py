"""The feedforward law in a Kepler orbit (massless cable), in NumPy.

docs/method.md ("The law in an elliptic orbit"): with the pitch ``theta`` from the local
vertical, ``nu`` the true anomaly, ``psi = nu + theta`` the absolute angle of the tether
in the orbit plane and ``k = mu / r^3``, the angular momentum about the centre of mass
gives

    L'/L = -g,   g = (2 psi'' + 3 k sin 2theta) / (4 psi')

so ``L = L0 sqrt(psi'(0) / psi'(t)) exp(-G_g)``, ``G_g = integral_0^t 3 k sin 2theta /
(4 psi')``, and the tension of the radial equation is
``T = m* {-L'' + L [psi'^2 + k (3 cos^2 theta - 1)]}``. The pitch program is the
degree-7 polynomial of :func:`~tetherdeploy.core.pitch_program.orbit_boundary_conditions`;
on a circle (``e = 0``) it is the closed form of today, bit for bit, and every program
equals the compiled law's (:mod:`tetherdeploy.core.deployment_law`) to its rounding.

``G_g`` is tabulated by composite 8-node Gauss-Legendre quadrature (exact to degree 15
on each interval) on intervals no wider than an eighth of a period of ``sin 2theta``.
The derivatives (``L'`` to ``L''''``, ``T'``, ``l'``, ``l''``) come from jets
(truncated Taylor series) of these formulas, the orbit's from the jet of
``r'' = h^2/r^3 - mu/r^2``: no differencing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tetherdeploy.core.orbit_motion import orbit_state
from tetherdeploy.core.pitch_program import (
    closed_form_one,
    orbit_boundary_conditions,
    pitch_jet,
    solve_coefficients,
)

__all__ = ["OrbitLaw", "orbit_law"]

_NODES = 8
_GL_X, _GL_W = np.polynomial.legendre.leggauss(_NODES)


@dataclass(frozen=True)
class OrbitLaw:
    """A massless-cable law in a Kepler orbit, callable at any time of ``[0, T_F]``.

    All quantities SI: lengths m, times s, angles rad, masses kg, forces N.
    """

    coefficients: np.ndarray  #: pitch polynomial c0..c7 in t, rad/s^i
    initial_length: float  #: L0, m
    duration: float  #: T_F, s
    reduced_mass: float  #: m* = m/2, kg
    axial_stiffness: float  #: EF, N
    semi_major_axis: float  #: a, m
    eccentricity: float  #: e
    mu: float  #: gravitational parameter, m^3/s^2
    true_anomaly: float  #: nu0 at push-off, rad
    t_grid: np.ndarray  #: nodes of the G_g table, s
    gravity_table: np.ndarray  #: G_g at t_grid

    def _orbit(self, t):
        return orbit_state(t, semi_major_axis=self.semi_major_axis,
                           eccentricity=self.eccentricity, mu=self.mu,
                           true_anomaly=self.true_anomaly)

    def gravity_integral(self, t) -> np.ndarray:
        """``G_g(t)`` (dimensionless): the table plus Gauss-Legendre from the node below."""
        t = np.asarray(t, dtype=float)
        h = self.t_grid[1] - self.t_grid[0]
        j = np.clip(np.floor(t / h).astype(int), 0, self.t_grid.size - 2)
        return self.gravity_table[j] + _gl(self, self.t_grid[j], t)

    def evaluate(self, t) -> dict[str, np.ndarray]:
        """Every program at the times ``t`` in ``[0, T_F]`` (s).

        Keys: ``pitch`` (rad), ``spin_rate`` (rad/s, relative to the orbital frame),
        ``spin_accel`` (rad/s^2), ``length`` (m), ``length_rate`` (m/s),
        ``length_accel`` (m/s^2), ``tension`` (N), ``tension_rate`` (N/s),
        ``elongation`` (m), ``reel_length`` (m, the unstretched length
        ``L / (1 + T/EF)``), ``reel_speed`` (m/s), ``reel_accel`` (m/s^2),
        ``true_anomaly`` (rad), ``orbit_rate`` (``nu'``, rad/s), ``gravity_integral``.
        The derivatives come from the jets (truncated Taylor series) of the law's
        formulas, not from differences.
        """
        t = np.asarray(t, dtype=float)
        if np.any((t < 0) | (t > self.duration)):
            raise ValueError(f"t must lie in [0, {self.duration:g}] s (the deployment)")
        K = _ORDER
        th = pitch_jet(self.coefficients, t, K + 1)  # theta^(k)/k!
        nu1, k = self._orbit_jets(t, K)
        psi1 = [nu1[j] + (j + 1) * th[j + 1] for j in range(K + 1)]  # psi'
        sin2, cos2 = _sin_cos([2.0 * th[j] for j in range(K + 1)])
        f = _mul([0.75 * x for x in k], _div(sin2, psi1))  # G_g'
        G = self.gravity_integral(t)
        G_jet = [-G] + [-f[j - 1] / j for j in range(1, K + 1)]
        psi0 = float(self.coefficients[1]) + float(self._orbit_jets(np.zeros(1), 0)[0][0][0])
        C = self.initial_length * math.sqrt(psi0)
        L = [C * x for x in _mul(_power(psi1, -0.5), _exp(G_jet))]
        B = _add(_mul(psi1, psi1), _mul(k, [0.5 + 1.5 * cos2[0]] + [1.5 * x for x in cos2[1:]]))
        LB = _mul(L, B)
        T = [self.reduced_mass * (-(j + 1) * (j + 2) * L[j + 2] + LB[j]) for j in range(K - 1)]
        inv_EF = 1.0 / self.axial_stiffness
        reel = _div(L[:K - 1], [1.0 + T[0] * inv_EF] + [x * inv_EF for x in T[1:]])
        nu = self._orbit(t).nu
        return {"pitch": th[0], "spin_rate": th[1], "spin_accel": 2.0 * th[2], "length": L[0],
                "length_rate": L[1], "length_accel": 2.0 * L[2], "tension": T[0],
                "tension_rate": T[1], "elongation": L[0] - reel[0], "reel_length": reel[0],
                "reel_speed": reel[1], "reel_accel": 2.0 * reel[2], "true_anomaly": nu,
                "orbit_rate": nu1[0], "gravity_integral": G}

    def _orbit_jets(self, t: np.ndarray, K: int) -> tuple[list, list]:
        """Jets of ``nu'`` and ``k = mu/r^3`` to order ``K`` at the times ``t``.

        ``r`` from its equation of motion ``r'' = h^2/r^3 - mu/r^2`` (a jet recurrence
        from ``r``, ``r'`` of the Kepler solution); ``nu' = h/r^2``. On a circle the
        rate of :meth:`tetherdeploy.scenario.Orbit.rate`, constant.
        """
        o = self._orbit(t)
        if self.eccentricity == 0.0:
            zero = np.zeros_like(t)
            return ([o.nu_dot] + [zero] * K, [o.gradient] + [zero] * K)
        a, e, mu = self.semi_major_axis, self.eccentricity, self.mu
        h2 = mu * a * (1.0 - e * e)
        r = [o.r, o.r_dot]
        for j in range(K - 1):
            p3, p2 = _power(r[:j + 1], -3.0)[j], _power(r[:j + 1], -2.0)[j]
            r.append((h2 * p3 - mu * p2) / ((j + 2) * (j + 1)))
        r = r[:K + 1]
        return ([math.sqrt(h2) * x for x in _power(r, -2.0)], [mu * x for x in _power(r, -3.0)])


#: Order of the length jet: the tension takes L'', its rate and the reel's
#: acceleration the fourth derivative.
_ORDER = 4


# --- jets: lists of Taylor coefficients f^(k)/k! (Griewank & Walther, ch. 13) ---------
def _add(f: list, g: list) -> list:
    return [x + y for x, y in zip(f, g, strict=False)]


def _mul(f: list, g: list) -> list:
    n = min(len(f), len(g))
    return [sum(f[j] * g[k - j] for j in range(k + 1)) for k in range(n)]


def _div(f: list, g: list) -> list:
    n = min(len(f), len(g))
    q: list = []
    for k in range(n):
        q.append((f[k] - sum(g[j] * q[k - j] for j in range(1, k + 1))) / g[0])
    return q


def _power(f: list, a: float) -> list:
    h = [f[0] ** a]
    for k in range(1, len(f)):
        h.append(sum((a * j - (k - j)) * f[j] * h[k - j] for j in range(1, k + 1))
                 / (k * f[0]))
    return h


def _exp(f: list) -> list:
    h = [np.exp(f[0])]
    for k in range(1, len(f)):
        h.append(sum(j * f[j] * h[k - j] for j in range(1, k + 1)) / k)
    return h


def _sin_cos(f: list) -> tuple[list, list]:
    s, c = [np.sin(f[0])], [np.cos(f[0])]
    for k in range(1, len(f)):
        s.append(sum(j * f[j] * c[k - j] for j in range(1, k + 1)) / k)
        c.append(-sum(j * f[j] * s[k - j] for j in range(1, k + 1)) / k)
    return s, c


def _integrand(law: OrbitLaw, x: np.ndarray) -> np.ndarray:
    """``3 k sin 2theta / (4 psi')`` at the times ``x``."""
    th = pitch_jet(law.coefficients, x, 1)
    o = law._orbit(x)
    return 0.75 * o.gradient * np.sin(2.0 * th[0]) / (o.nu_dot + th[1])


def _gl(law: OrbitLaw, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """8-node Gauss-Legendre integral of :func:`_integrand` over each ``[a, b]``."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    half, mid = 0.5 * (b - a), 0.5 * (a + b)
    x = mid[..., None] + half[..., None] * _GL_X
    return half * (_integrand(law, x) @ _GL_W)


def orbit_law(*, initial_length: float, initial_spin_rate: float, final_spin_rate: float,
              turns: float, duration: float, reduced_mass: float, axial_stiffness: float,
              semi_major_axis: float, eccentricity: float, mu: float,
              true_anomaly: float = 0.0, intervals: int | None = None) -> OrbitLaw:
    """Design the massless-cable law in a Kepler orbit (SI units, as :class:`OrbitLaw`).

    ``initial_spin_rate`` ``w0`` and ``final_spin_rate`` ``wF`` are relative to the
    orbital frame (rad/s); ``turns`` ``n`` whole turns relative to it; ``intervals``
    the Gauss-Legendre intervals of the ``G_g`` table (default: at least 2000 and 16
    per turn of the fastest spin).
    """
    w0, wF, n, T = (float(x) for x in (initial_spin_rate, final_spin_rate, turns, duration))
    a, e, mu = float(semi_major_axis), float(eccentricity), float(mu)
    if e == 0.0:  # today's closed form, bit for bit
        coeffs = closed_form_one(w0, wF, n, T, math.sqrt(mu / a**3))
    else:
        o = orbit_state(np.array([0.0, T]), semi_major_axis=a, eccentricity=e, mu=mu,
                        true_anomaly=true_anomaly)
        start, end = orbit_boundary_conditions(
            w0, wF, n, (o.nu_ddot[0], o.nu_dddot[0], o.gradient[0]),
            (o.nu_ddot[1], o.nu_dddot[1], o.gradient[1]))
        coeffs = solve_coefficients(start, end, T)
    if intervals is None:
        rate = max(abs(w0), abs(wF), abs(2 * math.pi * n / T), 1e-12)
        intervals = max(2000, math.ceil(T * rate * 16 / (2 * math.pi)))
    t_grid = np.linspace(0.0, T, intervals + 1)
    law = OrbitLaw(coefficients=np.asarray(coeffs, float), initial_length=float(initial_length),
                   duration=T, reduced_mass=float(reduced_mass),
                   axial_stiffness=float(axial_stiffness), semi_major_axis=a, eccentricity=e,
                   mu=mu, true_anomaly=float(true_anomaly), t_grid=t_grid,
                   gravity_table=np.zeros(0))
    o = orbit_state(t_grid, semi_major_axis=a, eccentricity=e, mu=mu, true_anomaly=true_anomaly)
    spin = o.nu_dot + pitch_jet(law.coefficients, t_grid, 1)[1]
    if not np.all(spin > 0):  # the law divides by psi' (docs/method.md: singular)
        j = int(np.argmax(~(spin > 0)))
        raise ValueError(f"the absolute spin nu' + theta' reaches zero near t = {t_grid[j]:g}"
                         f" s: the law is singular (choose other turns or spin rates)")
    table = np.concatenate([[0.0], np.cumsum(_gl(law, t_grid[:-1], t_grid[1:]))])
    return OrbitLaw(**{**law.__dict__, "gravity_table": table})
