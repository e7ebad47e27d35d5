"""Kepler motion of the centre of mass: ``r(t)``, ``nu(t)`` and their derivatives.

The centre of mass flies the Kepler ellipse of semi-major axis ``a``, eccentricity
``e`` (``0 <= e < 1``) and gravitational parameter ``mu``, at true anomaly ``nu0`` at
``t = 0``. Kepler's equation ``E - e sin E = M`` is solved by Newton's method; the true
anomaly follows from ``nu = E + 2 atan2(beta sin E, 1 - beta cos E)``,
``beta = e / (1 + sqrt(1 - e^2))``, continuous in ``E`` (no branch cut at apoapsis), so
``nu(t) - nu0`` is the angle swept, not its value modulo ``2 pi``.

Derivatives come from the conservation laws, not from differencing:
``nu' = h / r^2`` with ``h = sqrt(mu a (1 - e^2))``, ``r' = (mu / h) e sin nu``,
``r'' = (mu / h) e cos nu nu'``, ``nu'' = -2 nu' r' / r`` and
``nu''' = -2 (nu'' r' + nu' r'') / r + 2 nu' r'^2 / r^2``. On a circle (``e = 0``)
``nu' = sqrt(mu / a^3)`` exactly as :meth:`tetherdeploy.scenario.Orbit.rate` computes
it, and the higher derivatives are zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["OrbitState", "eccentric_anomaly", "kepler_frame", "kepler_newton",
           "kepler_newton_from", "kepler_state",
           "mean_anomaly_at", "orbit_constants", "orbit_state"]

#: Newton iterations of Kepler's equation at most (from Danby's start it converges
#: for every e < 1, quadratically near the root).
_NEWTON_MAX = 50


@dataclass(frozen=True)
class OrbitState:
    """The orbit at the times asked for (arrays of one shape, SI units)."""

    r: np.ndarray  #: distance of the centre of mass from the body's centre, m
    nu: np.ndarray  #: true anomaly, rad (continuous: nu0 plus the angle swept)
    nu_dot: np.ndarray  #: nu', rad/s (the rate of the orbital frame)
    nu_ddot: np.ndarray  #: nu'', rad/s^2
    nu_dddot: np.ndarray  #: nu''', rad/s^3
    r_dot: np.ndarray  #: r', m/s
    r_ddot: np.ndarray  #: r'', m/s^2
    gradient: np.ndarray  #: mu / r^3, 1/s^2 (the gravity-gradient factor)


def eccentric_anomaly(mean_anomaly, eccentricity: float) -> np.ndarray:
    """Solve Kepler's equation ``E - e sin E = M`` by Newton's method (rad).

    ``M`` is not reduced modulo ``2 pi``: ``E`` grows with it, one turn per turn.
    """
    M = np.asarray(mean_anomaly, dtype=float)
    e = float(eccentricity)
    if e == 0.0:
        return M.copy()
    # Newton on the reduced anomaly m in [-pi, pi) from Danby's start E = m + 0.85 e
    # sign(m) (converges for every e < 1); the turns are added back after.
    turns = np.floor((M + np.pi) / (2.0 * np.pi))
    m = M - 2.0 * np.pi * turns
    E = m + 0.85 * e * np.sign(m)
    for _ in range(_NEWTON_MAX):
        step = (E - e * np.sin(E) - m) / (1.0 - e * np.cos(E))
        E = E - step
        if np.all(np.abs(step) <= 4.0 * np.finfo(float).eps * (1.0 + np.abs(E))):
            break
    E = E + 2.0 * np.pi * turns
    return E


def _mean_anomaly_at_start(e: float, nu0: float) -> float:
    """Mean anomaly of the true anomaly ``nu0`` (rad), on the same turn as ``nu0``."""
    turns = math.floor((nu0 + math.pi) / (2.0 * math.pi))
    nu = nu0 - 2.0 * math.pi * turns  # in [-pi, pi)
    E = 2.0 * math.atan2(math.sqrt(1.0 - e) * math.sin(nu / 2.0),
                         math.sqrt(1.0 + e) * math.cos(nu / 2.0))
    return E - e * math.sin(E) + 2.0 * math.pi * turns


def orbit_state(t, *, semi_major_axis: float, eccentricity: float, mu: float,
                true_anomaly: float = 0.0) -> OrbitState:
    """Return the Kepler orbit's state at the times ``t`` (s after push-off).

    Parameters
    ----------
    t : array_like
        Times, s.
    semi_major_axis : float
        ``a``, m (the radius of a circular orbit).
    eccentricity : float
        ``e``, in ``[0, 1)``.
    mu : float
        Gravitational parameter of the central body, m^3/s^2.
    true_anomaly : float
        ``nu0`` at ``t = 0``, rad.
    """
    t = np.asarray(t, dtype=float)
    a, e, mu, nu0 = float(semi_major_axis), float(eccentricity), float(mu), float(true_anomaly)
    if not 0.0 <= e < 1.0:
        raise ValueError(f"eccentricity = {e!r} is not allowed; expected 0 <= e < 1")
    if e == 0.0:  # the circle, with the rate of Orbit.rate(), bit for bit
        rate = math.sqrt(mu / a**3)
        zero = np.zeros_like(t)
        return OrbitState(r=np.full_like(t, a), nu=nu0 + rate * t, nu_dot=np.full_like(t, rate),
                          nu_ddot=zero, nu_dddot=zero.copy(), r_dot=zero.copy(),
                          r_ddot=zero.copy(), gradient=np.full_like(t, rate * rate))
    flat = np.ascontiguousarray(t, dtype=float).ravel()
    rows = np.empty((8, flat.size))
    _kepler_rows(flat, a, e, mu, *orbit_constants(a, e, mu, nu0), rows)
    r, nu, nu1, nu2, nu3, r1, r2, k = (x.reshape(t.shape) for x in rows)
    return OrbitState(r=r, nu=nu, nu_dot=nu1, nu_ddot=nu2, nu_dddot=nu3, r_dot=r1, r_ddot=r2,
                      gradient=k)


def orbit_constants(a: float, e: float, mu: float, nu0: float) -> tuple[float, float, float]:
    """``(n, M0, nu_shift)`` of the compiled Kepler solve for the orbit ``a`` (m), ``e``,
    ``mu`` (m^3/s^2) at true anomaly ``nu0`` (rad) at ``t = 0``: the mean motion
    (rad/s), the mean anomaly at ``t = 0`` and the shift (rad) that puts the continuous
    ``nu_E`` of Kepler's equation on the turn of ``nu0`` (both continuous in ``E``)."""
    n = math.sqrt(mu / a**3)
    M0 = _mean_anomaly_at_start(e, nu0)
    if e == 0.0:
        return n, M0, 0.0
    # nu_E(0) in NumPy (the same Newton iteration from the same start: the same root),
    # no compiled entry point for the interpreter to compile
    E = float(eccentric_anomaly(np.array(M0), e))
    beta = e / (1.0 + math.sqrt(1.0 - e * e))
    return n, M0, nu0 - (E + 2.0 * math.atan2(beta * math.sin(E), 1.0 - beta * math.cos(E)))


@numba.njit(cache=True, error_model="numpy", inline="always")
def kepler_newton(M, e):
    """Kepler's equation ``E - e sin E = M`` at one mean anomaly (rad), for compiled code:
    :func:`eccentric_anomaly`'s Newton iteration, stopped per anomaly."""
    turns = math.floor((M + math.pi) / (2.0 * math.pi))
    m = M - 2.0 * math.pi * turns
    E = m + 0.85 * e * (1.0 if m > 0.0 else (-1.0 if m < 0.0 else 0.0))
    for _ in range(_NEWTON_MAX):
        step = (E - e * math.sin(E) - m) / (1.0 - e * math.cos(E))
        E = E - step
        if abs(step) <= 4.0 * 2.220446049250313e-16 * (1.0 + abs(E)):
            break
    return E + 2.0 * math.pi * turns


@numba.njit(cache=True, error_model="numpy", inline="always")
def kepler_newton_from(M, e, E):
    """Kepler's equation at ``M`` (rad) by Newton's method from a guess ``E`` close to
    the root (the root of a nearby time, advanced by ``dM / (1 - e cos E)``): mostly one
    step where :func:`kepler_newton` takes four or five. It stops once the error left
    after the step, ``e sin E / (2 (1 - e cos E)) step^2``, at most
    ``e step^2 / (2 (1 - e))`` (Newton's quadratic convergence), is below half
    :func:`kepler_newton`'s stopping step: the same root to its last bits. Falls back to
    :func:`kepler_newton` when it does not settle."""
    for _ in range(8):
        step = (E - e * math.sin(E) - M) / (1.0 - e * math.cos(E))
        E = E - step
        if e * step * step <= (1.0 - e) * 4.0 * 2.220446049250313e-16 * (1.0 + abs(E)):
            return E
    return kepler_newton(M, e)


@numba.njit(cache=True, error_model="numpy", inline="always")
def kepler_state(E, a, e, mu, nu_shift):
    """The ellipse's state from the eccentric anomaly ``E`` (rad), for compiled code
    (``e > 0``): ``r, nu, nu', nu'', nu''', r', r'', mu/r^3`` (SI), :func:`orbit_state`'s
    formulas; ``nu_shift = nu0 - nu_E(0)`` (rad, :func:`orbit_constants`) puts ``nu`` on
    the turn of ``nu0``."""
    beta = e / (1.0 + math.sqrt(1.0 - e * e))
    nu = E + 2.0 * math.atan2(beta * math.sin(E), 1.0 - beta * math.cos(E)) + nu_shift
    r = a * (1.0 - e * math.cos(E))
    h = math.sqrt(mu * a * (1.0 - e * e))
    nu1 = h / (r * r)
    r1 = (mu / h) * e * math.sin(nu)
    r2 = (mu / h) * e * math.cos(nu) * nu1
    nu2 = -2.0 * nu1 * r1 / r
    nu3 = -2.0 * (nu2 * r1 + nu1 * r2) / r + 2.0 * nu1 * r1 * r1 / (r * r)
    return r, nu, nu1, nu2, nu3, r1, r2, mu / r**3


@numba.njit(cache=True, error_model="numpy")
def _kepler_rows(t, a, e, mu, n, M0, nu_shift, rows):
    """:func:`kepler_state` at every time of ``t`` into the rows of ``rows`` (8, n),
    Kepler's equation solved from the root of the time before
    (:func:`kepler_newton_from`: the times of a program come in order)."""
    if t.size == 0:
        return
    M_prev = M0 + n * t[0]
    E = kepler_newton(M_prev, e)
    for i in range(t.size):
        M = M0 + n * t[i]
        E = kepler_newton_from(M, e, E + (M - M_prev) / (1.0 - e * math.cos(E)))
        M_prev = M
        q = kepler_state(E, a, e, mu, nu_shift)
        for j in range(8):
            rows[j, i] = q[j]


def mean_anomaly_at(eccentricity: float, true_anomaly: float) -> float:
    """Mean anomaly ``M0`` (rad) of the true anomaly ``nu0`` on the same turn: the
    parameter :func:`kepler_frame` takes for the orbit's phase at ``t = 0``."""
    return _mean_anomaly_at_start(float(eccentricity), float(true_anomaly))


@numba.njit(cache=True, error_model="numpy", inline="always")
def kepler_frame(t, e, n, M0):
    """The orbital frame at time ``t`` (s), for compiled right-hand sides.

    The orbit as plain numbers: eccentricity ``e`` in ``[0, 1)``, mean motion
    ``n = sqrt(mu / a^3)`` (rad/s) and mean anomaly ``M0`` at ``t = 0``
    (:func:`mean_anomaly_at`). Returns ``(nu, nu', nu'', mu/r^3)``: rad, rad/s,
    rad/s^2, 1/s^2, from ``r/a = 1 - e cos E``, ``nu' = n sqrt(1 - e^2) / (r/a)^2``,
    ``mu/r^3 = n^2 / (r/a)^3`` and ``nu'' = -2 nu' r'/r`` with
    ``r'/r = n e sin E / (1 - e cos E)^2``. With ``e = 0`` it is ``(M0 + n t, n, -0.0,
    n * n)`` exactly: the circular orbit's rate and gradient, bit for bit.
    """
    M = M0 + n * t
    if e == 0.0:
        return M, n, -0.0, n * n
    turns = math.floor((M + math.pi) / (2.0 * math.pi))
    m = M - 2.0 * math.pi * turns
    E = m + 0.85 * e * (1.0 if m > 0.0 else (-1.0 if m < 0.0 else 0.0))
    for _ in range(_NEWTON_MAX):
        step = (E - e * math.sin(E) - m) / (1.0 - e * math.cos(E))
        E -= step
        if abs(step) <= 4.0 * 2.220446049250313e-16 * (1.0 + abs(E)):
            break
    E += 2.0 * math.pi * turns
    beta = e / (1.0 + math.sqrt(1.0 - e * e))
    nu = E + 2.0 * math.atan2(beta * math.sin(E), 1.0 - beta * math.cos(E))
    q = 1.0 - e * math.cos(E)  # r / a
    nu1 = n * math.sqrt(1.0 - e * e) / (q * q)
    return nu, nu1, -2.0 * nu1 * (n * e * math.sin(E) / (q * q)), n * n / (q * q * q)
