"""Cartesian model: the relative position vector in the orbital (Hill) frame.

An independent check of the spherical models, free of their singularity at
``phi = +-90 deg``: the vector ``r = (x, y, z)`` from the lower to the upper body in
the orbital frame (x local vertical, y along the velocity, z orbit normal, turning at
``nu'(t)``), with the full Coriolis, Euler and gravity-gradient terms of the linearised
relative motion in a Kepler orbit (``k = mu / r(t)^3``,
:func:`tetherdeploy.core.orbit_motion.kepler_frame`) and the same cable as the elastic
model::

    x'' =  2 nu' y' + nu'' y + (nu'^2 + 2 k) x - T x / (m* L)
    y'' = -2 nu' x' - nu'' x + (nu'^2 -   k) y - T y / (m* L)
    z'' =                            -   k  z  - T z / (m* L)

On a circle (``nu' = omega``, ``nu'' = 0``, ``k = omega^2``) these are the
Clohessy-Wiltshire / Hill equations: ``3 omega^2 x``, nothing in ``y``.

with ``L = |r|`` and ``T`` the unilateral, damped spring of
:func:`tetherdeploy.core.models.elastic.cable_tension`. In spherical coordinates
``x = L cos phi cos theta``, ``y = L cos phi sin theta``, ``z = L sin phi``, these are
the equations of the elastic model. State ``(x, y, z, x', y', z')``, m and m/s.

References
----------
.. [1] W. H. Clohessy, R. S. Wiltshire, "Terminal guidance system for satellite
       rendezvous", J. Aerospace Sci. 27 (1960) 653-658.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.models.elastic import cable_tension, tension_of_length
from tetherdeploy.core.models.protocol import (
    P_DAMPING,
    P_ECCENTRICITY,
    P_EF,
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
    """Write the derivative of ``(x, y, z, x', y', z')`` at ``t`` (s) into ``dydt``."""
    l, ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    _, omega, omega_d, g = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                        params[P_MEAN_ANOMALY])
    x = y[0]
    yy = y[1]
    z = y[2]
    vx = y[3]
    vy = y[4]
    vz = y[5]
    L = math.sqrt(x * x + yy * yy + z * z)
    Ld = (x * vx + yy * vy + z * vz) / L
    T = cable_tension(L, Ld, l, ld, params[P_EF], params[P_DAMPING])
    k = T / (params[P_REDUCED_MASS] * L)
    oo = omega * omega
    dydt[0] = vx
    dydt[1] = vy
    dydt[2] = vz
    # centrifugal nu'^2 plus gradient: 3 omega^2 (x) and exactly 0 (y) on a circle
    dydt[3] = 2.0 * omega * vy + (oo + 2.0 * g) * x - k * x + omega_d * yy
    dydt[4] = -2.0 * omega * vx + (oo - g) * yy - k * yy - omega_d * x
    dydt[5] = -g * z - k * z


@numba.njit(cache=True, error_model="numpy")
def monitor(t, y, params, table):
    """Return the stretch ``|r| - l``, m: it reaching 0 is a slack event."""
    l, _, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    return math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]) - l


def initial_state(ic: InitialConditions, params=None, table=None) -> np.ndarray:
    """Return ``(x, y, z, x', y', z')`` of the spherical initial conditions."""
    L, Ld = ic.length, ic.length_rate
    ct, st = math.cos(ic.pitch), math.sin(ic.pitch)
    cp, sp = math.cos(ic.roll), math.sin(ic.roll)
    u = np.array([cp * ct, cp * st, sp])
    du_dtheta = np.array([-cp * st, cp * ct, 0.0])
    du_dphi = np.array([-sp * ct, -sp * st, cp])
    v = Ld * u + L * (ic.spin_rate * du_dtheta + ic.roll_rate * du_dphi)
    return np.concatenate([L * u, v])


def spherical(t, Y, params, table, pitch0: float = 0.0) -> dict:
    """Return the common spherical view of the cartesian states.

    The pitch is the unwrapped in-plane angle, shifted by whole turns so that it
    starts at ``pitch0`` (rad): the samples must resolve the spin (less than half a
    turn between samples).
    """
    x, y, z, vx, vy, vz = (Y[:, i] for i in range(6))
    rho2 = x * x + y * y
    rho = np.sqrt(rho2)
    L = np.sqrt(rho2 + z * z)
    rho_d = (x * vx + y * vy) / rho
    with np.errstate(invalid="ignore", divide="ignore"):
        pitch = np.unwrap(np.arctan2(y, x))
        if pitch.size:
            pitch += 2.0 * np.pi * np.round((pitch0 - pitch[0]) / (2.0 * np.pi))
        return {
            "length": L,
            "length_rate": (x * vx + y * vy + z * vz) / L,
            "pitch": pitch,
            "spin_rate": (x * vy - y * vx) / rho2,
            "roll": np.arctan2(z, rho),
            "roll_rate": (rho * vz - z * rho_d) / (L * L),
        }


def tension(t, Y, params, table) -> np.ndarray:
    """Return the cable tension at the samples, N."""
    L = np.sqrt(np.sum(Y[:, :3] ** 2, axis=1))
    Ld = np.sum(Y[:, :3] * Y[:, 3:], axis=1) / L
    return tension_of_length(t, L, Ld, params, table)[0]


MODEL = Model(
    name="cartesian",
    description="elastic cable, relative vector in the Hill frame (no coordinate singularity)",
    state_names=("x", "y", "z", "x_rate", "y_rate", "z_rate"),
    state_units=("m", "m", "m", "m/s", "m/s", "m/s"),
    command="unstretched_length",
    monitor_meaning="the stretch |r| - l reaches zero (the cable goes slack)",
    rhs=rhs,
    monitor=monitor,
    initial_state=initial_state,
    tension=tension,
    spherical=spherical,
    capabilities=Capabilities(reel_model=False, closed_loop=False,
                              refused_errors=(("reel_lag", "flies an ideal reel"),)),
)
