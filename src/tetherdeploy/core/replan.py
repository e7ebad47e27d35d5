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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tetherdeploy.core.deployment_law import LawParameters, law_arrays
from tetherdeploy.core.length_program import gravity_integral_table
from tetherdeploy.core.pitch_program import solve_coefficients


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


def pitch_acceleration(theta: float, spin: float, L: float, L_rate: float, omega: float) -> float:
    """Return ``theta''`` of the in-plane pitch equation, rad/s^2.

    ``theta'' = -2 (omega + theta') L'/L - 3 omega^2 sin theta cos theta`` (paper (1)).
    """
    return -2.0 * (omega + spin) * L_rate / L - 1.5 * omega**2 * math.sin(2.0 * theta)


def final_spin_for_length(
    spin: float, L: float, final_length: float, omega: float, gravity_left: float = 0.0
) -> float:
    """Return the final relative spin that angular momentum gives at ``final_length``, rad/s.

    From ``L_F = L sqrt((omega + theta')/(omega + wF)) exp(-G_left)`` (the length law).
    """
    return (omega + spin) * (L * math.exp(-gravity_left) / final_length) ** 2 - omega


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
    tau = duration - t_now
    if hold == "length":
        wF = final_spin_for_length(spin, L, final_length, omega, gravity_left)
    elif hold == "spin":
        wF = final_spin_rate
    else:
        raise ValueError(f"hold = {hold!r}: expected 'length' or 'spin'")
    accel = pitch_acceleration(theta, spin, L, L_rate, omega)
    start = (theta, spin, accel, jerk)
    end = (2.0 * math.pi * turns, wF, 0.0, -3.0 * omega**2 * wF)
    c = solve_coefficients(start, end, tau)
    return Plan(t_now, tau, np.asarray(c, dtype=float), L, spin, wF)


def plan_programs(
    plan: Plan, s: np.ndarray, *, omega: float, reduced_mass: float, axial_stiffness: float
) -> dict:
    """Return the programs of a plan at local times ``s`` (from 0, increasing), SI units.

    The keys are those of :data:`tetherdeploy.core.deployment_law.PROGRAM_UNITS`.
    """
    s = np.asarray(s, dtype=float)
    if s[0] != 0.0:
        raise ValueError("local times must start at 0 (the plan's start)")
    p = LawParameters(
        omega=np.float64(omega),
        initial_length=np.float64(plan.initial_length),
        initial_spin_rate=np.float64(plan.initial_spin_rate),
        final_spin_rate=np.float64(plan.final_spin_rate),
        turns=np.float64(np.nan),
        duration=np.float64(plan.duration),
        reduced_mass=np.float64(reduced_mass),
        axial_stiffness=np.float64(axial_stiffness),
    )
    G = gravity_integral_table(plan.coefficients, omega, s)
    return law_arrays(p, plan.coefficients, s, G)
