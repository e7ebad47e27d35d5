"""The Kepler orbit: classical elements -> inertial state, and the orbital frame on it.

Elements: semi-major axis ``a`` (m), eccentricity ``e`` in ``[0, 1)``, inclination
``i``, right ascension of the ascending node ``raan``, argument of periapsis ``argp``
and the true anomaly ``nu0`` at ``t = 0`` (rad), gravitational parameter ``mu``
(m^3/s^2). The motion in the orbit's plane, ``r(t)`` and ``nu(t)`` by Kepler's
equation, is that of :mod:`tetherdeploy.core.orbit_motion` (the one the simulations
fly); in the perifocal frame

    r_pf = r (cos nu, sin nu, 0),   v_pf = r' (cos nu, sin nu, 0) + r nu' (-sin nu, cos nu, 0),

turned into the inertial frame by ``Rz(raan) Rx(i) Rz(argp)``. The orbital frame is
that of the simulations: ``x`` along the radius (local vertical, up), ``z`` along the
orbit normal (the angular momentum), ``y = z x x`` (along the velocity on a circle); it
turns about ``z`` at the true anomaly's rate ``nu' = h / r^2`` with ``h = sqrt(mu a (1 - e^2))``.

References
----------
.. [1] D. A. Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013),
       algorithm 10 (COE2RV).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tetherdeploy.core.orbit_motion import orbit_state

__all__ = ["Elements", "frame_rate", "orbital_frames", "rotation", "states"]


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


def rotation(el: Elements) -> np.ndarray:
    """Return ``Rz(raan) Rx(i) Rz(argp)``: perifocal -> inertial (3, 3)."""
    def rz(a: float) -> np.ndarray:
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    c, s = np.cos(el.inclination), np.sin(el.inclination)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return rz(el.raan) @ rx @ rz(el.argument_of_periapsis)


def states(el: Elements, t) -> tuple[np.ndarray, np.ndarray]:
    """Return the inertial position (m) and velocity (m/s) at times ``t`` (s), each (3, n).

    The in-plane motion ``r(t)``, ``nu(t)`` and their rates are those the simulations
    fly (:func:`tetherdeploy.core.orbit_motion.orbit_state`, Kepler's equation by
    Newton's method): in the perifocal frame ``r (cos nu, sin nu, 0)`` and
    ``r' (cos nu, sin nu, 0) + r nu' (-sin nu, cos nu, 0)``.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    o = orbit_state(t, semi_major_axis=el.semi_major_axis, eccentricity=el.eccentricity,
                    mu=el.mu, true_anomaly=el.true_anomaly)
    c, s = np.cos(o.nu), np.sin(o.nu)
    zero = np.zeros_like(c)
    pos = o.r * np.stack([c, s, zero])
    vel = o.r_dot * np.stack([c, s, zero]) + o.r * o.nu_dot * np.stack([-s, c, zero])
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
