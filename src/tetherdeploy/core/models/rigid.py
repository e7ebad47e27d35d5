"""Rigid model: the paper's. The length is prescribed, pitch and roll are integrated.

The distance between the bodies follows the tabulated program ``L(t)`` exactly (with
``L'`` and ``L''``), as if the reel held an inextensible cable; the 3-D equations of
docs/method.md for pitch ``theta`` and roll ``phi`` are integrated, and the tension is the
constraint force the length equation then needs::

    theta'' = -2 (theta' + omega) (L'/L - phi' tan phi) - 3 omega^2 sin theta cos theta
    phi''   = -2 (L'/L) phi' - [(theta' + omega)^2 + 3 omega^2 cos^2 theta] sin phi cos phi
    T       = m* { L [phi'^2 + (theta' + omega)^2 cos^2 phi
                      + omega^2 (3 cos^2 theta cos^2 phi - 1)] - L'' }

State ``(theta, theta', phi, phi')``. The monitor is ``T``: a constraint that would have
to push (``T <= 0``) is a slack event. The spherical coordinates are singular at
``phi = +-90 deg``; the cartesian model has no such point.

References
----------
.. [1] docs/method.md, "System and equations of motion"; the paper's (1) in the orbit
       plane and (20).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.models.protocol import (
    P_ECCENTRICITY,
    P_H,
    P_MEAN_ANOMALY,
    P_NODES,
    P_OMEGA,
    P_REDUCED_MASS,
    P_T_FIRST,
    Capabilities,
    InitialConditions,
    Model,
)
from tetherdeploy.core.models.reel_table import program_at
from tetherdeploy.core.orbit_motion import kepler_frame

__all__ = ["MODEL", "monitor", "rhs"]


@numba.njit(cache=True, error_model="numpy")
def rhs(t, y, params, table, dydt):
    """Write the derivative of ``(theta, theta', phi, phi')`` at ``t`` (s) into ``dydt``."""
    L, Ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    # the orbital frame's rate nu', its rate nu'' and the gradient mu/r^3 (omega, 0 and
    # omega^2 exactly on a circle)
    _, omega, omega_d, oo = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                         params[P_MEAN_ANOMALY])
    theta_d = y[1]
    phi_d = y[3]
    w = theta_d + omega
    st = math.sin(y[0])
    ct = math.cos(y[0])
    sp = math.sin(y[2])
    cp = math.cos(y[2])
    rate = Ld / L
    dydt[0] = theta_d
    dydt[1] = -2.0 * w * (rate - phi_d * sp / cp) - 3.0 * oo * st * ct - omega_d
    dydt[2] = phi_d
    dydt[3] = -2.0 * rate * phi_d - (w * w + 3.0 * oo * ct * ct) * sp * cp


@numba.njit(cache=True, error_model="numpy")
def constraint_tension(t, y, params, table):
    """Return the tension that keeps the distance on its program, N (may be < 0)."""
    L, _, Ldd = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    _, omega, _, oo = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                   params[P_MEAN_ANOMALY])
    w = y[1] + omega
    ct = math.cos(y[0])
    cp = math.cos(y[2])
    centrifugal = y[3] * y[3] + w * w * cp * cp + oo * (3.0 * ct * ct * cp * cp - 1.0)
    return params[P_REDUCED_MASS] * (L * centrifugal - Ldd)


@numba.njit(cache=True, error_model="numpy")
def monitor(t, y, params, table):
    """Return the constraint tension, N: it reaching 0 is a slack event."""
    return constraint_tension(t, y, params, table)


@numba.njit(cache=True)
def _tension_series(times, Y, params, table, out):
    for k in range(times.size):
        out[k] = constraint_tension(times[k], Y[k], params, table)


@numba.njit(cache=True)
def _length_series(times, params, table, out):
    for k in range(times.size):
        L, Ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES],
                              times[k])
        out[0, k] = L
        out[1, k] = Ld


def initial_state(ic: InitialConditions, params=None, table=None) -> np.ndarray:
    """Return ``(theta, theta', phi, phi')`` at push-off; the length is prescribed."""
    return np.array([ic.pitch, ic.spin_rate, ic.roll, ic.roll_rate], dtype=float)


def tension(t, Y, params, table) -> np.ndarray:
    """Return the constraint tension at the samples, N (negative: the cable would push)."""
    t = np.ascontiguousarray(t, dtype=float)
    out = np.empty(t.size)
    _tension_series(t, np.ascontiguousarray(Y, dtype=float), params, table, out)
    return out


def spherical(t, Y, params, table, pitch0: float = 0.0) -> dict:
    """Return the common spherical view; the length comes from the program."""
    t = np.ascontiguousarray(t, dtype=float)
    lengths = np.empty((2, t.size))
    _length_series(t, params, table, lengths)
    return {
        "length": lengths[0],
        "length_rate": lengths[1],
        "pitch": Y[:, 0].copy(),
        "spin_rate": Y[:, 1].copy(),
        "roll": Y[:, 2].copy(),
        "roll_rate": Y[:, 3].copy(),
    }


MODEL = Model(
    name="rigid",
    description="prescribed length (inextensible cable), 3-D pitch and roll",
    state_names=("pitch", "spin_rate", "roll", "roll_rate"),
    state_units=("rad", "rad/s", "rad", "rad/s"),
    command="length",
    monitor_meaning="the constraint tension reaches zero (the cable would have to push)",
    rhs=rhs,
    monitor=monitor,
    initial_state=initial_state,
    tension=tension,
    spherical=spherical,
    capabilities=Capabilities(
        reel_model=False, closed_loop=False, stretch=False, axial_modes=False,
        spherical_singularity=True,
        refused_errors=(("stiffness", "cannot honour it: it has no cable stiffness"),
                        ("length_rate", "cannot honour it: it prescribes the length"),
                        ("reel_lag", "cannot honour it: it flies an ideal reel"))),
)
