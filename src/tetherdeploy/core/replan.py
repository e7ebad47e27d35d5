"""Closed-loop re-planning: a new pitch and length law from the measured state.

At a re-planning instant ``t_k`` the pitch polynomial is solved again over the time
left, ``tau = T_F - t_k``, in the local time ``s = t - t_k``:

    start:  theta(0) = theta_k, theta'(0) = theta'_k,
            theta''(0) from the pitch equation with the measured L'/L,
            theta'''(0) carried over from the plan in force (keeps L'' continuous)
    end:    theta(tau) = 2 pi n, theta'(tau) = wF*, theta''(tau) = 0,
            theta'''(tau) = -3 omega^2 wF*

Taking ``theta''(0)`` from the pitch equation makes the new length law start exactly at
the measured ``L`` with the measured ``L'``. The reel cannot change the relative
angular momentum ``K = m* L^2 (omega + theta')``, so the final spin and the final length
cannot both be held: ``hold = "length"`` sets ``wF* = (omega + theta'_k)(L_k / L_F)^2 -
omega`` from the measured momentum; ``hold = "spin"`` keeps ``wF* = wF`` and lets the
final length follow. The gravity torque over the time left changes ``K`` by a part in
10^7 for the paper's tether (a few micrometres of final length), which is neglected in
``wF*``.

The computation is compiled (:func:`replan_coefficients`, called from the compiled
closed loop of :mod:`tetherdeploy.core.closed_loop` at every re-planning instant);
:func:`replan` is its Python entry. The 8x8 boundary-value system is that of
:func:`tetherdeploy.core.pitch_program.solve_coefficients` (solved in the scaled time
``tau = t / T``, the same matrix, copied here so that compiled code can use it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from tetherdeploy.core.pitch_program import condition_matrix

__all__ = ["Plan", "final_spin_for_length", "pitch_acceleration", "replan",
           "replan_coefficients", "replan_coefficients_orbit"]


#: Boundary conditions in the scaled time (the one 8x8 matrix of
#: :func:`tetherdeploy.core.pitch_program.condition_matrix`); frozen into the compiled
#: code as a constant.
_A = condition_matrix()


@dataclass(frozen=True)
class Plan:
    """A pitch law in local time ``s = t - t_start`` and the state it starts from.

    Attributes
    ----------
    t_start : float
        Start of the plan, s.
    duration : float
        Time left to the end of deployment, s.
    coefficients : ndarray, shape (8,)
        Pitch polynomial in ``s`` (rad/s^i).
    initial_length : float
        ``L`` at ``t_start``, m.
    initial_spin_rate : float
        ``theta'`` at ``t_start``, rad/s.
    final_spin_rate : float
        ``wF*``, rad/s.
    """

    t_start: float
    duration: float
    coefficients: np.ndarray
    initial_length: float
    initial_spin_rate: float
    final_spin_rate: float


@numba.njit(cache=True)
def pitch_acceleration(theta, spin, L, L_rate, omega):
    """Return ``theta''`` of the in-plane pitch equation, rad/s^2.

    ``theta'' = -2 (omega + theta') L'/L - 3 omega^2 sin theta cos theta`` (paper (1)).
    """
    return -2.0 * (omega + spin) * L_rate / L - 1.5 * (omega * omega) * math.sin(2.0 * theta)


@numba.njit(cache=True)
def final_spin_for_length(spin, L, final_length, omega, gravity_left=0.0):
    """Return the final relative spin that angular momentum gives at ``final_length``, rad/s.

    From ``L_F = L sqrt((omega + theta')/(omega + wF)) exp(-G_left)`` (the length law).
    """
    r = L * math.exp(-gravity_left) / final_length
    return (omega + spin) * (r * r) - omega


@numba.njit(cache=True)
def replan_coefficients(t_now, theta, spin, L, L_rate, jerk, turns, duration, omega,
                        final_spin_rate, final_length, hold_length, gravity_left, out):
    """Write the new plan's ``c0..c7`` into ``out`` and return its ``wF*``, rad/s.

    Arguments as :func:`replan` (``hold_length`` True for ``hold = "length"``).
    """
    tau = duration - t_now
    if hold_length:
        wF = final_spin_for_length(spin, L, final_length, omega, gravity_left)
    else:
        wF = final_spin_rate
    accel = pitch_acceleration(theta, spin, L, L_rate, omega)
    _solve_scaled(theta, spin, accel, jerk, 2.0 * math.pi * turns, wF, 0.0,
                  -3.0 * (omega * omega) * wF, tau, out)
    return wF


@numba.njit(cache=True)
def replan_coefficients_orbit(t_now, theta, spin, L, L_rate, jerk, turns, duration, nu1, nu2,
                              k, final_spin_rate, final_length, hold_length, gravity_left,
                              nu1_end, nu2_end, nu3_end, k_end, out):
    """:func:`replan_coefficients` in a Kepler orbit: write ``c0..c7``, return ``wF*``.

    The orbit at ``t_now`` has ``nu' = nu1`` (rad/s), ``nu'' = nu2`` (rad/s^2) and
    ``mu/r^3 = k`` (1/s^2); at ``duration`` (``T_F``) ``nu1_end``, ``nu2_end``,
    ``nu3_end`` (the third derivative of ``nu``, rad/s^3) and ``k_end``. The start
    takes the pitch acceleration from the pitch equation
    ``theta'' = -2 (nu' + theta') L'/L - 3 k sin theta cos theta - nu''``; the end is
    ``L' = L'' = 0`` of the law in the orbit: ``theta'' = -nu''`` and the third
    derivative ``-nu''' - 3 k wF*`` (docs/method.md, "The law in an elliptic orbit").
    ``hold = "length"`` takes ``wF*`` from the angular momentum ``(nu' + theta') L^2``
    carried to ``final_length``: ``psi'_F = psi'_k (L / L_F)^2 exp(-2 G_left)``.
    """
    tau = duration - t_now
    if hold_length:
        r = L * math.exp(-gravity_left) / final_length
        wF = (nu1 + spin) * (r * r) - nu1_end
    else:
        wF = final_spin_rate
    accel = (-2.0 * (nu1 + spin) * L_rate / L - 1.5 * k * math.sin(2.0 * theta)) - nu2
    _solve_scaled(theta, spin, accel, jerk, 2.0 * math.pi * turns, wF, -nu2_end,
                  -nu3_end - 3.0 * k_end * wF, tau, out)
    return wF


@numba.njit(cache=True, inline="always")
def _solve_scaled(th0, w0, a0, j0, thF, wF, aF, jF, tau, out):
    """Write ``c0..c7`` of the polynomial with the value and three derivatives
    ``th0, w0, a0, j0`` at 0 and ``thF, wF, aF, jF`` at ``tau`` (s) into ``out``: the
    8x8 system in the scaled time ``s / tau`` (the one matrix ``_A``)."""
    b = np.empty((8, 1))
    b[0, 0] = th0
    b[1, 0] = w0
    b[2, 0] = a0
    b[3, 0] = j0
    b[4, 0] = thF
    b[5, 0] = wF
    b[6, 0] = aF
    b[7, 0] = jF
    # Powers of tau by repeated products (no libm pow, whose last bit varies).
    powers = np.empty(8)
    powers[0] = 1.0
    for i in range(1, 8):
        powers[i] = powers[i - 1] * tau
    for k in range(4):  # d/dtau = T d/dt
        b[k, 0] *= powers[k]
        b[4 + k, 0] *= powers[k]
    a = np.linalg.solve(_A, b)
    for i in range(8):
        out[i] = a[i, 0] / powers[i]


def replan(
    t_now: float,
    theta: float,
    spin: float,
    L: float,
    L_rate: float,
    jerk: float,
    *,
    turns: float,
    duration: float,
    omega: float,
    final_spin_rate: float,
    final_length: float,
    hold: str,
    gravity_left: float = 0.0,
) -> Plan:
    """Return the plan from the measured state at ``t_now`` to the end of deployment.

    Parameters
    ----------
    t_now : float
        Re-planning instant, s (before ``duration``).
    theta, spin, L, L_rate : float
        Measured pitch (rad), spin rate relative to the orbital frame (rad/s), length
        (m) and length rate (m/s).
    jerk : float
        ``theta'''`` of the plan in force at ``t_now``, rad/s^3.
    turns, duration, omega, final_spin_rate, final_length : float
        Targets of the nominal design: ``n``, ``T_F`` (s), orbital rate (rad/s), ``wF``
        (rad/s), ``L_F`` (m).
    hold : {"length", "spin"}
        What the re-planned law keeps.
    gravity_left : float
        Gravity part of the length-law integral over the time left (nominal design).
    """
    if hold not in ("length", "spin"):
        raise ValueError(f"hold = {hold!r}: expected 'length' or 'spin'")
    c = np.empty(8)
    wF = replan_coefficients(
        float(t_now), float(theta), float(spin), float(L), float(L_rate), float(jerk),
        float(turns), float(duration), float(omega), float(final_spin_rate),
        float(final_length), hold == "length", float(gravity_left), c)
    return Plan(float(t_now), float(duration) - float(t_now), c, float(L), float(spin),
                float(wF))
