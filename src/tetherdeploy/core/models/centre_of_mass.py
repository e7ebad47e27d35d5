"""Centre of mass: its drift from the spacecraft (Clohessy-Wiltshire on a circle, two
Kepler orbits in an ellipse), and the clearance.

The tether's centre of mass C leaves the spacecraft with the separation speed ``v0``
along a chosen direction of the orbital frame (x local vertical, y along the velocity,
z orbit normal) and then moves freely relative to the spacecraft on its circular orbit,
by the closed-form solution of the Clohessy-Wiltshire equations (the same linearised
relative motion as the cartesian model, without the cable)::

    x'' = 2 omega y' + 3 omega^2 x,   y'' = -2 omega x',   z'' = -omega^2 z

In an elliptic orbit (:func:`kepler_drift`) the spacecraft flies the scenario's Kepler
orbit and the centre of mass its own, from the same point with the separation velocity
added: the drift is the difference of the two (exact two-body motion, the rounding of
the difference of two positions of ``a`` metres: about ``1e-16 a``, 1e-9 m at 7000 km)
in the spacecraft's orbital frame. On a circle the Clohessy-Wiltshire solution stays
(today's numbers); the two differ by the linearisation, of order ``|drift|^2 / a``.

The clearance is the distance from the spacecraft (the origin) to the straight segment
joining the two end bodies, ``C - (m2 / M) r`` and ``C + (m1 / M) r`` with ``r`` the
relative vector from the first (lower) to the second (upper) body.

References
----------
.. [1] W. H. Clohessy, R. S. Wiltshire, "Terminal guidance system for satellite
       rendezvous", J. Aerospace Sci. 27 (1960) 653-658, eq. (10).
"""

from __future__ import annotations

import math

import numpy as np

from tetherdeploy.core.orbit_motion import eccentric_anomaly, orbit_state

__all__ = ["body_positions", "clearance", "cw_position", "kepler_drift", "segment_distance"]


def cw_position(t, position0, velocity0, omega: float) -> np.ndarray:
    """Return the Clohessy-Wiltshire position at times ``t``, shape ``(3, len(t))``, m.

    Parameters
    ----------
    t : array_like
        Times since separation, s.
    position0 : array_like, shape (3,)
        Initial position relative to the spacecraft, m.
    velocity0 : array_like, shape (3,)
        Initial velocity relative to the spacecraft, m/s.
    omega : float
        Orbital rate, rad/s (0: straight-line motion).
    """
    t = np.asarray(t, dtype=float)
    x0, y0, z0 = (float(v) for v in position0)
    u0, v0, w0 = (float(v) for v in velocity0)
    if omega == 0.0:
        return np.stack([x0 + u0 * t, y0 + v0 * t, z0 + w0 * t])
    n = float(omega)
    s = np.sin(n * t)
    c = np.cos(n * t)
    # 1 - cos(nt) as 2 sin^2(nt/2): no cancellation over the short times of a deployment.
    one_minus_c = 2.0 * np.sin(0.5 * n * t) ** 2
    x = x0 + 3.0 * x0 * one_minus_c + u0 * s / n + 2.0 * v0 * one_minus_c / n
    y = (y0 + 6.0 * x0 * (s - n * t) - 2.0 * u0 * one_minus_c / n
         + v0 * (4.0 * s - 3.0 * n * t) / n)
    z = z0 * c + w0 * s / n
    return np.stack([x, y, z])


def _kepler_positions(t: np.ndarray, r0: np.ndarray, v0: np.ndarray, mu: float) -> np.ndarray:
    """Positions (3, m) at ``t`` of the Kepler orbit through ``r0``, ``v0`` (m, m/s).

    Lagrange's ``f`` and ``g``: ``r(t) = f r0 + g v0`` with ``f = 1 - (a/r0)(1 - cos dE)``,
    ``g = (a sigma0/sqrt(mu))(1 - cos dE) + r0 sqrt(a/mu) sin dE``, ``sigma0 = r0.v0 /
    sqrt(mu)`` and ``dE`` the change of the eccentric anomaly, from Kepler's equation
    (:func:`~tetherdeploy.core.orbit_motion.eccentric_anomaly`) with ``e cos E0 = 1 -
    r0/a`` and ``e sin E0 = sigma0 / sqrt(a)`` (Battin, *An Introduction to the
    Mathematics and Methods of Astrodynamics*, 1999, sec. 4.3).
    """
    rn = math.sqrt(float(r0 @ r0))
    a = 1.0 / (2.0 / rn - float(v0 @ v0) / mu)
    if not a > 0.0:
        raise ValueError("the orbit is not closed (a hyperbolic separation)")
    sigma0 = float(r0 @ v0) / math.sqrt(mu)
    ec, es = 1.0 - rn / a, sigma0 / math.sqrt(a)
    e = math.hypot(ec, es)
    E0 = math.atan2(es, ec)
    n = math.sqrt(mu / a**3)
    dE = eccentric_anomaly(E0 - e * math.sin(E0) + n * t, e) - E0
    omc = 2.0 * np.sin(0.5 * dE) ** 2  # 1 - cos dE, without cancellation
    f = 1.0 - (a / rn) * omc
    g = (a * sigma0 / math.sqrt(mu)) * omc + rn * math.sqrt(a / mu) * np.sin(dE)
    return f * r0[:, None] + g * v0[:, None]


def kepler_drift(t, velocity0, *, semi_major_axis: float, eccentricity: float, mu: float,
                 true_anomaly: float = 0.0) -> np.ndarray:
    """Return the drift of a body leaving the spacecraft, in the spacecraft's orbital
    frame, shape ``(3, len(t))``, m: the difference of two Kepler orbits.

    The spacecraft flies the orbit ``semi_major_axis`` (m), ``eccentricity``, ``mu``
    (m^3/s^2), at ``true_anomaly`` (rad) at ``t = 0``; the body starts at it with
    ``velocity0`` (m/s, in its orbital frame: x radial, y = z x x, z the orbit normal).
    Both orbits by :func:`_kepler_positions` from the same point, so a body at rest
    relative to the spacecraft drifts by exactly zero; the orbital frame at ``t`` is
    that the models fly (:func:`~tetherdeploy.core.orbit_motion.orbit_state`).
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    a, e, mu = float(semi_major_axis), float(eccentricity), float(mu)
    o = orbit_state(np.zeros(1), semi_major_axis=a, eccentricity=e, mu=mu,
                    true_anomaly=true_anomaly)
    nu0 = float(o.nu[0])
    x0 = np.array([math.cos(nu0), math.sin(nu0), 0.0])
    y0 = np.array([-math.sin(nu0), math.cos(nu0), 0.0])
    r0 = float(o.r[0]) * x0
    v0 = float(o.r_dot[0]) * x0 + float(o.r[0] * o.nu_dot[0]) * y0
    u = np.asarray(velocity0, dtype=float)
    dv = u[0] * x0 + u[1] * y0 + np.array([0.0, 0.0, u[2]])
    rc = _kepler_positions(t, r0, v0, mu)
    rel = _kepler_positions(t, r0, v0 + dv, mu) - rc
    x = rc / np.sqrt(np.sum(rc * rc, axis=0))
    y = np.stack([-x[1], x[0], np.zeros_like(x[0])])  # z x x, z = (0, 0, 1)
    return np.stack([np.sum(rel * x, axis=0), np.sum(rel * y, axis=0), rel[2]])


def body_positions(centre, relative, m1: float, m2: float):
    """Return the positions of the lower (first) and upper (second) body, each (3, m), m.

    Parameters
    ----------
    centre : ndarray, shape (3, m)
        Centre of mass, m.
    relative : ndarray, shape (3, m)
        Vector from the first to the second body, m.
    m1, m2 : float
        Masses of the first and second body, kg.
    """
    total = m1 + m2
    return centre - (m2 / total) * relative, centre + (m1 / total) * relative


def segment_distance(point, a, b) -> np.ndarray:
    """Return the distance from ``point`` (3,) to the segments ``a``-``b`` (each (3, m)), m."""
    p = np.asarray(point, dtype=float).reshape(3, 1)
    ab = b - a
    ap = p - a
    denom = np.sum(ab * ab, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(denom > 0, np.sum(ap * ab, axis=0) / denom, 0.0)
    s = np.clip(s, 0.0, 1.0)
    closest = a + s * ab
    return np.sqrt(np.sum((p - closest) ** 2, axis=0))


def clearance(t, distance) -> tuple[float, float, bool]:
    """Return the smallest clearance after separation, its time, and whether it recedes.

    The tether starts in contact with the spacecraft (the clearance grows from zero at
    push-off), so the minimum over the whole run would always be that contact. The
    closest approach is therefore sought from the first local maximum of the clearance
    on: the first time the tether turns back towards the spacecraft. When the clearance
    grows throughout, the tether never comes back and the value at the last time is
    returned.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Sample times, s.
    distance : ndarray, shape (m,)
        Clearance at the samples, m.

    Returns
    -------
    min_clearance : float
        m.
    time : float
        s.
    recedes : bool
        True when the clearance never decreases over the run.
    """
    d = np.asarray(distance, dtype=float)
    if d.size == 0:
        return float("nan"), float("nan"), True
    falling = np.flatnonzero(np.diff(d) < 0.0)
    if falling.size == 0:
        return float(d[-1]), float(t[-1]), True
    start = int(falling[0])
    k = start + int(np.argmin(d[start:]))
    return float(d[k]), float(t[k]), False


def keep_out_clearance(t, distance, radius: float) -> tuple[float, float, float, bool]:
    """Return the closest approach after the tether leaves the keep-out sphere.

    The tether starts in contact with the spacecraft, so the run's minimum would always
    be that contact. The closest approach is taken from the first sample at which the
    clearance reaches ``radius`` (the tether has left the keep-out sphere) to the end:
    a minimum over an interval whose start moves continuously with the inputs, so the
    result does too (about ``radius`` when the tether only recedes). Coming back inside
    the sphere after leaving it is a recontact.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Sample times, s.
    distance : ndarray, shape (m,)
        Clearance at the samples, m.
    radius : float
        Keep-out radius around the spacecraft, m.

    Returns
    -------
    min_clearance : float
        m (NaN when the tether never leaves the sphere).
    time : float
        Its time, s (NaN likewise).
    exit_time : float
        First time the clearance reaches ``radius``, s (NaN when never).
    recontact : bool
        True when the clearance falls below ``radius`` after ``exit_time``.
    """
    d = np.asarray(distance, dtype=float)
    outside = np.flatnonzero(d >= radius)
    if outside.size == 0:
        return float("nan"), float("nan"), float("nan"), False
    start = int(outside[0])
    k = start + int(np.argmin(d[start:]))
    return float(d[k]), float(t[k]), float(t[start]), bool(d[k] < radius)

