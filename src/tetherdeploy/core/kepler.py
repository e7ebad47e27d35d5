"""The Kepler orbit: classical elements -> inertial state, and the orbital frame on it.

Elements: semi-major axis ``a`` (m), eccentricity ``e`` in ``[0, 1)``, inclination
``i``, right ascension of the ascending node ``raan``, argument of periapsis ``argp``
and the true anomaly ``nu0`` at ``t = 0`` (rad), gravitational parameter ``mu``
(m^3/s^2). The mean anomaly grows at the mean motion ``n = sqrt(mu / a^3)``; Kepler's
equation ``M = E - e sin E`` is solved for the eccentric anomaly ``E`` by Newton's
method (to the rounding of ``E``), and

    r_pf = a (cos E - e, sqrt(1 - e^2) sin E, 0),
    v_pf = sqrt(mu a) / r (-sin E, sqrt(1 - e^2) cos E, 0),   r = a (1 - e cos E)

in the perifocal frame, turned into the inertial frame by
``Rz(raan) Rx(i) Rz(argp)``. The orbital frame is that of the simulations: ``x``
along the radius (local vertical, up), ``z`` along the orbit normal (the angular
momentum), ``y = z x x`` (along the velocity on a circle); it turns about ``z`` at the
true anomaly's rate ``nu' = h / r^2`` with ``h = sqrt(mu a (1 - e^2))``.

References
----------
.. [1] D. A. Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013),
       algorithms 2 (KepEqtnE) and 10 (COE2RV).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Elements", "eccentric_from_mean", "frame_rate", "mean_from_true",
           "orbital_frames", "rotation", "states"]

#: Most Newton iterations on Kepler's equation (quadratic convergence from the start
#: below needs fewer than 10 for any e < 1 to double precision).
_NEWTON_MAX = 60


@dataclass(frozen=True)
class Elements:
    """Classical orbital elements of the centre of mass (SI units, radians)."""

    semi_major_axis: float  #: a, m
    eccentricity: float  #: e, 1, in [0, 1)
    inclination: float  #: i, rad
    raan: float  #: right ascension of the ascending node, rad
    argument_of_periapsis: float  #: rad
    true_anomaly: float  #: at t = 0, rad
    mu: float  #: gravitational parameter, m^3/s^2 (> 0)

    @property
    def mean_motion(self) -> float:
        """``n = sqrt(mu / a^3)``, rad/s."""
        return float(np.sqrt(self.mu / self.semi_major_axis**3))


def mean_from_true(nu, e: float) -> np.ndarray:
    """Return the mean anomaly of the true anomaly ``nu`` (rad), same branch of 2 pi."""
    nu = np.asarray(nu, dtype=float)
    E = 2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(0.5 * nu),
                         np.sqrt(1.0 + e) * np.cos(0.5 * nu))
    # arctan2 gives E in (-pi, pi]: put it on nu's turn
    E = E + 2.0 * np.pi * np.round((nu - E) / (2.0 * np.pi))
    return E - e * np.sin(E)


def eccentric_from_mean(M, e: float) -> np.ndarray:
    """Solve Kepler's equation ``M = E - e sin E`` for ``E`` (rad), by Newton's method."""
    M = np.asarray(M, dtype=float)
    # Vallado's start: M + e sin M, or M +- e for a high eccentricity
    E = M + e * np.sin(M) if e < 0.8 else M + e * np.where(np.sin(M) >= 0.0, 1.0, -1.0)
    for _ in range(_NEWTON_MAX):
        step = (E - e * np.sin(E) - M) / (1.0 - e * np.cos(E))
        E = E - step
        if np.all(np.abs(step) <= 4.0 * np.finfo(float).eps * np.maximum(1.0, np.abs(E))):
            break
    return E


def rotation(el: Elements) -> np.ndarray:
    """Return ``Rz(raan) Rx(i) Rz(argp)``: perifocal -> inertial (3, 3)."""
    def rz(a: float) -> np.ndarray:
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    c, s = np.cos(el.inclination), np.sin(el.inclination)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return rz(el.raan) @ rx @ rz(el.argument_of_periapsis)


def states(el: Elements, t) -> tuple[np.ndarray, np.ndarray]:
    """Return the inertial position (m) and velocity (m/s) at times ``t`` (s), each (3, n)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    e, a = el.eccentricity, el.semi_major_axis
    M = mean_from_true(el.true_anomaly, e) + el.mean_motion * t
    E = eccentric_from_mean(M, e)
    cE, sE = np.cos(E), np.sin(E)
    q = np.sqrt(1.0 - e * e)
    r = a * (1.0 - e * cE)
    zero = np.zeros_like(E)
    pos = np.stack([a * (cE - e), a * q * sE, zero])
    vel = (np.sqrt(el.mu * a) / r) * np.stack([-sE, q * cE, zero])
    R = rotation(el)
    return R @ pos, R @ vel


def orbital_frames(position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Return the orbital frames, shape (n, 3, 3): columns ``x`` (radial), ``y``, ``z``
    (orbit normal) in inertial axes, from states of shape (3, n)."""
    x = position / np.linalg.norm(position, axis=0)
    h = np.cross(position, velocity, axis=0)
    z = h / np.linalg.norm(h, axis=0)
    y = np.cross(z, x, axis=0)
    return np.stack([x, y, z], axis=1).transpose(2, 0, 1)


def frame_rate(position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Return the orbital frame's rate about its ``z`` axis, ``nu' = |r x v| / r^2``, rad/s."""
    h = np.linalg.norm(np.cross(position, velocity, axis=0), axis=0)
    return h / np.sum(position * position, axis=0)
