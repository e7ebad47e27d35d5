"""Elastic model: the distance between the bodies is a state; the cable is a spring.

The reel pays out the unstretched length ``l(t)`` (the tabulated command); the cable
is a unilateral spring with optional viscous material damping::

    T = EF (L - l) / l + c (L' - l')     when L > l, clipped at T >= 0
    T = 0                                when L <= l (slack: a cable cannot push)

with ``EF`` the axial stiffness (N) and ``c`` the damping coefficient (N s/m) acting on
the stretch rate ``L' - l'`` while the cable is taut. The 3-D equations of docs/method.md are
integrated in ``(L, L', theta, theta', phi, phi')``::

    L''     = L [phi'^2 + (theta' + nu')^2 cos^2 phi
                 + k (3 cos^2 theta cos^2 phi - 1)] - T / m*
    theta'' = -2 (theta' + nu') (L'/L - phi' tan phi) - 3 k sin theta cos theta - nu''
    phi''   = -2 (L'/L) phi' - [(theta' + nu')^2 + 3 k cos^2 theta] sin phi cos phi

with the orbital frame turning at ``nu'(t)`` and the gravity gradient ``k = mu / r(t)^3``
of the Kepler orbit (:func:`tetherdeploy.core.orbit_motion.kepler_frame`); on a circle
``nu' = omega``, ``nu'' = 0`` and ``k = omega^2``, the equations of docs/method.md.

The monitor is the stretch ``L - l`` (m): it reaching zero is a slack event. Singular at
``phi = +-90 deg`` like every spherical model; see the cartesian model.

References
----------
.. [1] docs/method.md, "System and equations of motion" and "Feedforward law, as
       implemented".
"""

from __future__ import annotations

import math

import numba
import numpy as np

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
    FlightSetup,
    InitialConditions,
    Model,
)
from tetherdeploy.core.models.reel_table import program_at
from tetherdeploy.core.orbit_motion import kepler_frame

__all__ = ["MODEL", "cable_tension", "monitor", "output_row", "outputs_from_rows", "rhs",
           "spherical", "spherical_rates"]


@numba.njit(cache=True, inline="always")
def cable_tension(L, Ld, l, ld, stiffness, damping):
    """Return the tension of a unilateral, viscously damped spring, N.

    Parameters
    ----------
    L, Ld : float
        Distance between the bodies (m) and its rate (m/s).
    l, ld : float
        Unstretched length (m) and its rate (m/s).
    stiffness : float
        ``EF``, N.
    damping : float
        Coefficient of the stretch rate ``L' - l'``, N s/m.
    """
    stretch = L - l
    if not stretch > 0.0:
        return 0.0
    T = stiffness * stretch / l + damping * (Ld - ld)
    return T if T > 0.0 else 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def spherical_rates(y, omega, omega_d, oo, T, reduced_mass, dydt):
    """Write the derivative of ``(L, L', theta, theta', phi, phi')``, the first six of ``y``.

    The 3-D equations of motion above under the cable tension ``T`` (N), with the
    orbital frame's rate ``omega`` (``nu'``, rad/s) and acceleration ``omega_d``
    (``nu''``, rad/s^2), the gravity gradient ``oo`` (``mu / r^3``, 1/s^2) and the
    reduced mass ``m*`` (kg); into ``dydt[:6]``.
    """
    L = y[0]
    Ld = y[1]
    theta_d = y[3]
    phi_d = y[5]
    w = theta_d + omega
    st = math.sin(y[2])
    ct = math.cos(y[2])
    sp = math.sin(y[4])
    cp = math.cos(y[4])
    rate = Ld / L
    dydt[0] = Ld
    dydt[1] = (L * (phi_d * phi_d + w * w * cp * cp + oo * (3.0 * ct * ct * cp * cp - 1.0))
               - T / reduced_mass)
    dydt[2] = theta_d
    dydt[3] = -2.0 * w * (rate - phi_d * sp / cp) - 3.0 * oo * st * ct - omega_d
    dydt[4] = phi_d
    dydt[5] = -2.0 * rate * phi_d - (w * w + 3.0 * oo * ct * ct) * sp * cp


@numba.njit(cache=True, error_model="numpy")
def rhs(t, y, params, table, dydt):
    """Write the derivative of ``(L, L', theta, theta', phi, phi')`` at ``t`` (s)."""
    l, ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    T = cable_tension(y[0], y[1], l, ld, params[P_EF], params[P_DAMPING])
    _, nu1, nu2, k = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                  params[P_MEAN_ANOMALY])
    spherical_rates(y, nu1, nu2, k, T, params[P_REDUCED_MASS], dydt)


@numba.njit(cache=True, error_model="numpy")
def monitor(t, y, params, table):
    """Return the stretch ``L - l``, m: it reaching 0 is a slack event."""
    l, _, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    return y[0] - l


@numba.njit(cache=True)
def _tension_series(times, length, length_rate, params, table, out, reel, reel_rate):
    for k in range(times.size):
        l, ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES],
                              times[k])
        reel[k] = l
        reel_rate[k] = ld
        out[k] = cable_tension(length[k], length_rate[k], l, ld, params[P_EF],
                               params[P_DAMPING])


@numba.njit(cache=True)
def output_row(t, y, params, table, out):
    """Write the tension (N), the unstretched length (m) and its rate (m/s) at ``t``
    (s) into ``out[:3]``: one sample of :func:`tension_of_length`, its arithmetic."""
    l, ld, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    out[0] = cable_tension(y[0], y[1], l, ld, params[P_EF], params[P_DAMPING])
    out[1] = l
    out[2] = ld


def outputs_from_rows(R, Y) -> dict:
    """Return :func:`outputs` from the rows of :func:`output_row` (``R``, shape (3, m))."""
    return _outputs(R[0], R[1], R[2])


def tension_of_length(t, length, length_rate, params, table):
    """Return the tension (N), the unstretched length (m) and its rate (m/s) at the
    samples ``t`` (s)."""
    t = np.ascontiguousarray(t, dtype=float)
    out = np.empty(t.size)
    reel = np.empty(t.size)
    reel_rate = np.empty(t.size)
    _tension_series(t, np.ascontiguousarray(length, dtype=float),
                    np.ascontiguousarray(length_rate, dtype=float), params, table, out, reel,
                    reel_rate)
    return out, reel, reel_rate


def initial_state(ic: InitialConditions, params=None, table=None) -> np.ndarray:
    """Return ``(L, L', theta, theta', phi, phi')`` at push-off."""
    return np.array(
        [ic.length, ic.length_rate, ic.pitch, ic.spin_rate, ic.roll, ic.roll_rate], dtype=float
    )


def tension(t, Y, params, table) -> np.ndarray:
    """Return the cable tension at the samples, N."""
    return tension_of_length(t, Y[:, 0], Y[:, 1], params, table)[0]


def spherical(t, Y, params, table, pitch0: float = 0.0) -> dict:
    """Return the common spherical view (the first six states)."""
    names = ("length", "length_rate", "pitch", "spin_rate", "roll", "roll_rate")
    return {n: Y[:, i].copy() for i, n in enumerate(names)}


def outputs(t, Y, params, table) -> dict:
    """Return the run's outputs: the tension (N), the paid-out length (the command, m)
    and its rate (m/s); an ideal reel tracks exactly and saturates nothing."""
    return _outputs(*tension_of_length(t, Y[:, 0], Y[:, 1], params, table))


def _outputs(T, l, rate) -> dict:
    return {"tension": T, "reel_length": l, "reel_command": l, "tracking_error": 0.0 * l,
            "reel_speed": rate, "speed_saturated": np.zeros(l.size, bool),
            "accel_saturated": np.zeros(l.size, bool)}


def setup(s: FlightSetup) -> tuple[Model, np.ndarray, np.ndarray]:
    """Return the model flown, its parameters and push-off state: this model on an
    ideal reel, the reel model (:mod:`elastic_reel`) when the reel is modelled or the
    law's output is the tension (its reel then holds the law's tension)."""
    if s.reel is not None or s.law:
        from tetherdeploy.core.models import elastic_reel  # it builds on this module

        return elastic_reel.setup(s)
    params = MODEL.parameters(s.base)
    return MODEL, params, initial_state(s.initial, params, s.table)


MODEL = Model(
    name="elastic",
    description="elastic unilateral cable paid out by the reel, 3-D spherical coordinates",
    state_names=("length", "length_rate", "pitch", "spin_rate", "roll", "roll_rate"),
    state_units=("m", "m/s", "rad", "rad/s", "rad", "rad/s"),
    command="unstretched_length",
    monitor_meaning="the stretch L - l reaches zero (the cable goes slack)",
    rhs=rhs,
    monitor=monitor,
    initial_state=initial_state,
    tension=tension,
    spherical=spherical,
    capabilities=Capabilities(spherical_singularity=True, tension_reel=True),
    setup=setup,
    outputs=outputs,
    output_row=output_row,
    output_rows=3,
    outputs_from_rows=outputs_from_rows,
)
