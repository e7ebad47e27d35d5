"""The feedforward law in a Kepler orbit (massless cable or one with mass).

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
on each interval) on intervals no wider than an eighth of a period of ``sin 2theta``,
compiled (Numba), Kepler's equation at each node solved from the root at the node before.
The jets and the cable's fixed point are NumPy.
The derivatives (``L'`` to ``L''''``, ``T'``, ``l'``, ``l''``) come from jets
(truncated Taylor series) of these formulas, the orbit's from the jet of
``r'' = h^2/r^3 - mu/r^2``: no differencing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from tetherdeploy.core.orbit_motion import (
    OrbitState,
    kepler_newton,
    kepler_newton_from,
    orbit_constants,
    orbit_state,
)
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
    #: cable mass per unstretched metre, kg/m (0: massless); the end bodies are equal,
    #: ``2 m*`` each at push-off
    linear_density: float = 0.0
    #: unstretched length paid out at push-off, ``l(0)``, m (NaN on a massless cable)
    initial_paid_out: float = math.nan

    def _orbit(self, t):
        return orbit_state(t, semi_major_axis=self.semi_major_axis,
                           eccentricity=self.eccentricity, mu=self.mu,
                           true_anomaly=self.true_anomaly)

    def gravity_integral(self, t) -> np.ndarray:
        """``G_g(t)`` (dimensionless): the table plus Gauss-Legendre from the node below."""
        t = np.asarray(t, dtype=float)
        flat = np.ascontiguousarray(t).ravel()
        out = np.empty(flat.size)
        _gravity_at(np.ascontiguousarray(self.coefficients, dtype=float), flat, self.t_grid,
                    self.gravity_table, _orbit_row(self), _GL_X, _GL_W, out)
        return out.reshape(t.shape)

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
        return self.evaluate_with_orbit(t)[0]

    def evaluate_with_orbit(self, t) -> tuple[dict[str, np.ndarray], OrbitState]:
        """:meth:`evaluate` and the orbit's state at ``t`` it was computed from (one
        Kepler solve for both)."""
        t = np.asarray(t, dtype=float)
        if np.any((t < 0) | (t > self.duration)):
            raise ValueError(f"t must lie in [0, {self.duration:g}] s (the deployment)")
        K = _ORDER if self.linear_density == 0.0 else MASS_ORDER
        th, nu1, psi1, k, L, B, G, cos2, o = self._jets(t, K)
        if self.linear_density != 0.0:
            return self._evaluate_cable(t, th, nu1, psi1, L, B, G, o), o
        LB = _mul(L, B)
        T = [self.reduced_mass * (-(j + 1) * (j + 2) * L[j + 2] + LB[j]) for j in range(K - 1)]
        inv_EF = 1.0 / self.axial_stiffness
        reel = _div(L[:K - 1], [1.0 + T[0] * inv_EF] + [x * inv_EF for x in T[1:]])
        return {"pitch": th[0], "spin_rate": th[1], "spin_accel": 2.0 * th[2], "length": L[0],
                "length_rate": L[1], "length_accel": 2.0 * L[2], "tension": T[0],
                "tension_rate": T[1], "elongation": L[0] - reel[0], "reel_length": reel[0],
                "reel_speed": reel[1], "reel_accel": 2.0 * reel[2], "true_anomaly": o.nu,
                "orbit_rate": nu1[0], "gravity_integral": G,
                "moment_of_inertia": self.reduced_mass * L[0] ** 2}, o

    def _jets(self, t: np.ndarray, K: int) -> tuple:
        """Jets to order ``K`` at ``t``: the pitch (to ``K + 1``), ``nu'``, ``psi'``,
        ``k = mu/r^3``, the massless length, ``B = psi'^2 + k (3 cos^2 theta - 1)``, and
        ``G_g`` (values), ``cos 2theta`` and the orbit's state."""
        th = pitch_jet(self.coefficients, t, K + 1)  # theta^(k)/k!
        o = self._orbit(t)
        nu1, k = self._orbit_jets(t, K, o)
        psi1 = [nu1[j] + (j + 1) * th[j + 1] for j in range(K + 1)]  # psi'
        sin2, cos2 = _sin_cos([2.0 * th[j] for j in range(K + 1)])
        f = _mul([0.75 * x for x in k], _div(sin2, psi1))  # G_g'
        G = self.gravity_integral(t)
        G_jet = [-G] + [-f[j - 1] / j for j in range(1, K + 1)]
        psi0 = float(self.coefficients[1]) + float(self._orbit_jets(np.zeros(1), 0)[0][0][0])
        C = self.initial_length * math.sqrt(psi0)
        L = [C * x for x in _mul(_power(psi1, -0.5), _exp(G_jet))]
        B = _add(_mul(psi1, psi1), _mul(k, [0.5 + 1.5 * cos2[0]] + [1.5 * x for x in cos2[1:]]))
        return th, nu1, psi1, k, L, B, G, cos2, o

    def _evaluate_cable(self, t, th, nu1, psi1, E, B, G, orbit) -> dict[str, np.ndarray]:
        """:meth:`evaluate` on a cable with mass, from the jets of the massless length
        ``E``, of ``B = psi'^2 + k (3 cos^2 theta - 1)`` and of the pitch."""
        m, rho = 2.0 * self.reduced_mass, self.linear_density
        c = cable_constants(m, rho, self.initial_paid_out)
        tau = 1.0 / (2.0 * np.abs(psi1[0]) + 1e-300)
        l, o = solve_cable(E, B, c, 1.0 / self.axial_stiffness, tau)
        X, Y = o["X"], o["Y"]
        # the tension along the cable from the far body: m X + rho X s - rho Y s^2 / 2
        T_dep = [m * x + rho * y - 0.5 * rho * z
                 for x, y, z in zip(X[:2], o["lX"][:2], o["llY"][:2], strict=True)]
        T_far = m * X[0]
        hi, lo = np.maximum(T_far, T_dep[0]), np.minimum(T_far, T_dep[0])
        with np.errstate(all="ignore"):  # a peak inside, at s = X/Y (the centre of mass)
            sv = X[0] / Y[0]
            Tv = m * X[0] + 0.5 * rho * X[0] * sv
        inside = (Y[0] != 0.0) & (sv > 0.0) & (sv < l[0])
        hi = np.where(inside & (Y[0] > 0.0), np.maximum(hi, Tv), hi)
        lo = np.where(inside & (Y[0] < 0.0), np.minimum(lo, Tv), lo)
        L = o["L"]
        return {"pitch": th[0], "spin_rate": th[1], "spin_accel": 2.0 * th[2], "length": L[0],
                "length_rate": L[1], "length_accel": 2.0 * L[2], "tension": T_dep[0],
                "tension_rate": T_dep[1], "elongation": L[0] - l[0], "reel_length": l[0],
                "reel_speed": l[1], "reel_accel": 2.0 * l[2],
                "true_anomaly": orbit.nu, "orbit_rate": nu1[0],
                "gravity_integral": G, "moment_of_inertia": L[0] ** 2 * o["J"],
                "tension_deployer": T_dep[0], "tension_far": T_far,
                "tension_max_along": hi, "tension_min_along": lo,
                "deployer_mass": m - rho * (l[0] - self.initial_paid_out),
                "cable_mass": rho * l[0]}

    def _orbit_jets(self, t: np.ndarray, K: int, o: OrbitState | None = None
                    ) -> tuple[list, list]:
        """Jets of ``nu'`` and ``k = mu/r^3`` to order ``K`` at the times ``t``.

        ``r`` from its equation of motion ``r'' = h^2/r^3 - mu/r^2`` (a jet recurrence
        from ``r``, ``r'`` of the Kepler solution); ``nu' = h/r^2``. On a circle the
        rate of :meth:`tetherdeploy.scenario.Orbit.rate`, constant. ``o``: the orbit's
        state at ``t`` when known.
        """
        o = self._orbit(t) if o is None else o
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

#: Jet order of the law on a cable with mass (the compiled law's ``MASS_ORDER``): the
#: fixed point ties ``l_k`` to ``l_(k+2)``; the two top orders are closed by the stretch
#: at order 0.
MASS_ORDER = 6

#: Largest number of fixed-point sweeps; they stop when ``l`` to ``l'''`` change by less
#: than 1e-15 of ``l`` (in units of ``tau^k``, ``tau = 1 / (2 psi')``) at every time.
MASS_ITER = 200


def cable_constants(m: float, rho: float, l0: float) -> dict:
    """The push-off bookkeeping of a cable with mass (docs/method.md, "A cable with mass").

    ``m`` (kg) each body at push-off, ``rho`` (kg/m), ``l0 = l(0)`` (m). Returns ``m``,
    ``rho``, ``M = 2 m + rho l0``, ``a = m + rho l0`` and ``J0 = J(l0)`` (kg), with
    ``J M = a m + rho (a - 2 m) l / 3 - rho^2 l^2 / 4`` (``m1 = a - rho l``,
    ``m_c = rho l``).
    """
    M = 2.0 * m + rho * l0
    a = m + rho * l0
    c = {"m": m, "rho": rho, "M": M, "a": a, "l0": l0}
    c["J0"] = float(inertia(c, [np.asarray(l0, float)])[0])
    return c


def inertia(c: dict, l: list) -> list:
    """Jet of ``J(l) = [m1 m2 + (m1 + m2) m_c/3 + m_c^2/12] / M`` (kg) from the jet of ``l``."""
    m, rho, M, a = c["m"], c["rho"], c["M"], c["a"]
    ll = _mul(l, l)
    J = [(rho * (a - 2.0 * m) / 3.0 * x - 0.25 * rho * rho * y) / M
         for x, y in zip(l, ll, strict=True)]
    J[0] = J[0] + a * m / M
    return J


def _sweep(l: list, E: list, B: list, c: dict, inv_EF: float) -> tuple[list, dict]:
    """One sweep of the fixed point: the new ``l`` (orders ``0..K-2``) from the guess ``l``.

    ``L = E (J(l)/J0)^(-1/2)`` (angular momentum), ``P = L (m1 + m_c/2)/M`` and
    ``Q = L/l``, ``X = B P - P''``, ``Y = B Q - Q''``, the mean tension over the
    unstretched cable ``Tbar = m X + rho l X/2 - rho l^2 Y/6`` and ``l = L/(1 + Tbar/EF)``.
    """
    K = len(l) - 1
    m, rho, M, a = c["m"], c["rho"], c["M"], c["a"]
    J = inertia(c, l)
    L = _mul(E, _power([x / c["J0"] for x in J], -0.5))
    A = [-0.5 * rho / M * x for x in l]
    A[0] = A[0] + a / M
    P = _mul(L, A)
    Q = _div(L, l)
    BP, BQ = _mul(B[:K - 1], P[:K - 1]), _mul(B[:K - 1], Q[:K - 1])
    X = [BP[j] - (j + 1) * (j + 2) * P[j + 2] for j in range(K - 1)]
    Y = [BQ[j] - (j + 1) * (j + 2) * Q[j + 2] for j in range(K - 1)]
    lX, llY = _mul(l[:K - 1], X), _mul(_mul(l, l)[:K - 1], Y)
    TB = [(m * x + 0.5 * rho * y - rho / 6.0 * z) * inv_EF
          for x, y, z in zip(X, lX, llY, strict=True)]
    TB[0] = TB[0] + 1.0
    return _div(L[:K - 1], TB), {"L": L, "X": X, "Y": Y, "lX": lX, "llY": llY, "TB": TB,
                                 "J": J[0]}


def solve_cable(E: list, B: list, c: dict, inv_EF: float, tau) -> tuple[list, dict]:
    """Solve the jet of the paid-out length ``l`` at every time by fixed-point sweeps.

    From ``l = E`` (the massless length), every sweep (:func:`_sweep`) gives orders
    ``0..K-2``; the two top orders are the length's over ``1 + Tbar/EF`` (the stretch
    at order 0). Plain sweeps, all times at once, stopped as the compiled law's were
    before its predictor (at least ``K/2 + 2``, then one more at the converged jet): the
    independent route of the compiled law's solve. ``tau`` (s, per time) weighs the
    orders of the stopping test. Returns the jet of ``l`` and the sweep's jets at it
    (``L``, ``X``, ``Y``, ``lX``, ``llY``, ``TB`` and ``J(l)``, kg); raises
    ``ArithmeticError`` where it does not converge.
    """
    K = len(E) - 1
    # arrays (one entry per time) or Python floats (one time: a tenth of the cost)
    l = [np.array(x, dtype=float) if isinstance(x, np.ndarray) else float(x) for x in E]
    for it in range(MASS_ITER):
        new, o = _sweep(l, E, B, c, inv_EF)
        delta = sum(abs(new[j] - l[j]) * tau ** j for j in range(min(4, K - 1)))
        l[:K - 1] = new
        r = 1.0 / o["TB"][0]
        l[K - 1], l[K] = o["L"][K - 1] * r, o["L"][K] * r
        if np.all(delta <= 1e-15 * abs(l[0])) and it >= K // 2 + 2:
            return l, _sweep(l, E, B, c, inv_EF)[1]
    raise ArithmeticError("the fixed point of the cable with mass did not converge")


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


@numba.njit(cache=True, error_model="numpy", inline="always")
def _integrand_at(c, x, orbit, warm):
    """``3 k sin 2theta / (4 psi')`` at one time ``x`` (s).

    The pitch and its rate by :func:`~tetherdeploy.core.pitch_program.pitch_jet`'s Horner
    sums; the orbit (``orbit``: ``a, e, mu, n, M0``) by Kepler's equation solved from
    the root at the time before (``warm``: that time's mean and eccentric anomalies,
    updated; :func:`~tetherdeploy.core.orbit_motion.kepler_newton_from`), then
    ``nu' = h / r^2`` and ``k = mu / r^3`` as
    :func:`~tetherdeploy.core.orbit_motion.orbit_state` (on a circle ``nu' = n``,
    ``k = n^2``).
    """
    th = 0.0
    th1 = 0.0
    for i in range(7, -1, -1):
        th = th * x + c[i]
    for i in range(7, 0, -1):
        th1 = th1 * x + i * c[i]
    a, e, mu, n = orbit[0], orbit[1], orbit[2], orbit[3]
    if e == 0.0:
        nu1, k = n, n * n
    else:
        M = orbit[4] + n * x
        E = warm[1]
        E = kepler_newton_from(M, e, E + (M - warm[0]) / (1.0 - e * math.cos(E)))
        warm[0], warm[1] = M, E
        r = a * (1.0 - e * math.cos(E))
        nu1, k = math.sqrt(mu * a * (1.0 - e * e)) / (r * r), mu / r**3
    return 0.75 * k * math.sin(2.0 * th) / (nu1 + th1)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _gl_piece(c, lo, hi, orbit, warm, xq, wq):
    """Gauss-Legendre on ``[lo, hi]`` of :func:`_integrand_at`."""
    half, mid = 0.5 * (hi - lo), 0.5 * (lo + hi)
    acc = 0.0
    for j in range(xq.size):
        acc += _integrand_at(c, mid + half * xq[j], orbit, warm) * wq[j]
    return half * acc


@numba.njit(cache=True, error_model="numpy", inline="always")
def _warm_start(orbit, t):
    """The anomalies ``(M, E)`` at the time ``t`` (s): where :func:`_integrand_at` starts."""
    M = orbit[4] + orbit[3] * t
    return np.array([M, kepler_newton(M, orbit[1]) if orbit[1] > 0.0 else M])


@numba.njit(cache=True, error_model="numpy")
def _gravity_table(c, t_grid, orbit, xq, wq, table):
    """``G_g`` at the nodes ``t_grid`` into ``table``: the running sum of the pieces
    (the quadrature nodes come in order of time: each Kepler solve starts from the
    root before)."""
    warm = _warm_start(orbit, t_grid[0])
    table[0] = 0.0
    for i in range(t_grid.size - 1):
        table[i + 1] = table[i] + _gl_piece(c, t_grid[i], t_grid[i + 1], orbit, warm, xq, wq)


#: Width (in table intervals) below which a piece of ``G_g`` is the midpoint rule's: its
#: error, ``w^3 f''/24``, is then below 1e-12 of the piece, so far below the rounding of
#: ``G_g``; a sample on the grid (within rounding of a node) costs one integrand, not 8.
_TINY = 1e-6


@numba.njit(cache=True, error_model="numpy")
def _gravity_at(c, t, t_grid, table, orbit, xq, wq, out):
    """``G_g(t)`` into ``out``: the table at the node below plus the piece from it."""
    h = t_grid[1] - t_grid[0]
    top = t_grid.size - 2
    tiny = _TINY * h
    warm = _warm_start(orbit, t[0] if t.size else 0.0)
    for i in range(t.size):
        j = min(max(int(math.floor(t[i] / h)), 0), top)
        if t[i] - t_grid[j] <= tiny:  # at a node (a sample on the grid): the midpoint rule
            w = t[i] - t_grid[j]
            out[i] = table[j] + w * _integrand_at(c, t_grid[j] + 0.5 * w, orbit, warm)
        elif t_grid[j + 1] - t[i] <= tiny:  # just below the next node
            w = t_grid[j + 1] - t[i]
            out[i] = table[j + 1] - w * _integrand_at(c, t[i] + 0.5 * w, orbit, warm)
        else:
            out[i] = table[j] + _gl_piece(c, t_grid[j], t[i], orbit, warm, xq, wq)


def _orbit_row(law: OrbitLaw) -> np.ndarray:
    """The orbit as the compiled integrand takes it: ``a, e, mu, n, M0``."""
    a, e, mu = law.semi_major_axis, law.eccentricity, law.mu
    return np.array([a, e, mu, *orbit_constants(a, e, mu, law.true_anomaly)[:2]])


def orbit_law(*, initial_length: float, initial_spin_rate: float, final_spin_rate: float,
              turns: float, duration: float, reduced_mass: float, axial_stiffness: float,
              semi_major_axis: float, eccentricity: float, mu: float,
              true_anomaly: float = 0.0, intervals: int | None = None,
              linear_density: float = 0.0) -> OrbitLaw:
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
    table = np.empty(t_grid.size)
    _gravity_table(law.coefficients, t_grid, _orbit_row(law), _GL_X, _GL_W, table)
    law = OrbitLaw(**{**law.__dict__, "gravity_table": table})
    rho = float(linear_density)
    if rho == 0.0:
        return law
    return OrbitLaw(**{**law.__dict__, "linear_density": rho,
                       "initial_paid_out": _initial_paid_out(law, rho)})


def _initial_paid_out(law: OrbitLaw, rho: float) -> float:
    """``l(0)`` (m): the paid-out length at push-off, where the deployer's mass is ``m``
    and ``M = 2 m + rho l(0)``: the fixed point of the law's solve at ``t = 0`` with the
    masses of its own ``l(0)``."""
    th, _, psi1, _, E, B, _, _, _ = law._jets(np.zeros(1), MASS_ORDER)
    E, B = [float(x[0]) for x in E], [float(x[0]) for x in B]  # one time: Python floats
    tau = 1.0 / (2.0 * abs(float(psi1[0][0])))
    m, inv_EF = 2.0 * law.reduced_mass, 1.0 / law.axial_stiffness
    l0 = E[0]
    for _ in range(MASS_ITER):
        l, _ = solve_cable(E, B, cable_constants(m, rho, l0), inv_EF, tau)
        new = float(l[0])
        if abs(new - l0) <= 1e-15 * abs(l0):
            return new
        l0 = new
    raise ArithmeticError("the paid-out length at push-off did not converge")
