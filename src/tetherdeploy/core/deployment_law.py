"""The whole feedforward law for a batch of designs, on plain arrays.

Every function here is vectorised over a leading sample axis ``P``: parameters are
arrays of shape ``(P,)`` and programs come back as ``(P, N)`` arrays on per-design
uniform time grids ``t = T_F * linspace(0, 1, N)``. :func:`tetherdeploy.design`
is the single-design case; sweeps call :func:`law_batch` directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import simpson

from tetherdeploy.core import extrema, jets
from tetherdeploy.core.length_program import gravity_integral_table, length_jet
from tetherdeploy.core.pitch_program import closed_form_coefficients
from tetherdeploy.core.tension import angular_momentum, gravity_torque, reel_jet, tension_jet

#: Highest derivative of L carried (T needs L'', the reel acceleration needs T'').
LENGTH_ORDER = 4

#: Programme arrays returned by :func:`law_arrays`, with their units.
PROGRAM_UNITS = {
    "pitch": "rad",
    "spin_rate": "rad/s",
    "spin_accel": "rad/s^2",
    "length": "m",
    "length_rate": "m/s",
    "length_accel": "m/s^2",
    "tension": "N",
    "tension_rate": "N/s",
    "elongation": "m",
    "reel_length": "m",
    "reel_speed": "m/s",
    "reel_accel": "m/s^2",
    "gravity_torque": "N m",
    "angular_momentum": "kg m^2/s",
}


@dataclass(frozen=True)
class LawParameters:
    """Parameters of a batch of designs, each an array of shape ``(P,)`` (SI units)."""

    omega: np.ndarray  #: orbital rate, rad/s
    initial_length: np.ndarray  #: L0, m
    initial_spin_rate: np.ndarray  #: w0, rad/s
    final_spin_rate: np.ndarray  #: wF, rad/s
    turns: np.ndarray  #: n_rot
    duration: np.ndarray  #: T_F, s
    reduced_mass: np.ndarray  #: m*, kg
    axial_stiffness: np.ndarray  #: EF, N

    @property
    def size(self) -> int:
        """Number of designs ``P``."""
        return int(np.size(self.omega))


def default_samples(p: LawParameters) -> int:
    """Return a sample count resolving the spin: at least 2001, >= 8 per half turn of 2theta."""
    rate = np.max(np.abs(np.concatenate([
        p.initial_spin_rate, p.final_spin_rate, 2 * np.pi * p.turns / p.duration
    ])))
    per_interval = np.pi / (2.0 * 2.0 * max(float(rate), 1e-12))  # quarter period of sin 2theta
    intervals = math.ceil(float(np.max(p.duration)) / per_interval)
    return int(max(2000, min(intervals, 200_000))) + 1


def law_arrays(p: LawParameters, coeffs: np.ndarray, t: np.ndarray, G_grav: np.ndarray) -> dict:
    """Return every program of SPEC.md at times ``t``.

    Parameters
    ----------
    p : LawParameters
        Parameter arrays broadcasting with ``t`` (give them shape ``(P, 1)``).
    coeffs : ndarray, shape (8, ...)
        Pitch coefficients broadcasting with ``t``.
    t : ndarray
        Times, s.
    G_grav : ndarray
        Gravity part of the length-law integral at ``t``.

    Returns
    -------
    dict of str to ndarray
        Keys and units in :data:`PROGRAM_UNITS`.
    """
    L, th = length_jet(
        coeffs, p.omega, p.initial_length, p.initial_spin_rate, t, G_grav, LENGTH_ORDER
    )
    T = tension_jet(L, th, p.omega, p.reduced_mass)
    rl = reel_jet(L, T, p.axial_stiffness)
    Ld, Td, thd, rld = jets.derivatives(L), jets.derivatives(T), jets.derivatives(th), \
        jets.derivatives(rl)
    return {
        "pitch": thd[0],
        "spin_rate": thd[1],
        "spin_accel": thd[2],
        "length": Ld[0],
        "length_rate": Ld[1],
        "length_accel": Ld[2],
        "tension": Td[0],
        "tension_rate": Td[1],
        "elongation": Ld[0] - rld[0],
        "reel_length": rld[0],
        "reel_speed": rld[1],
        "reel_accel": rld[2],
        "gravity_torque": gravity_torque(Ld[0], thd[0], p.omega, p.reduced_mass),
        "angular_momentum": angular_momentum(Ld[0], thd[1], p.omega, p.reduced_mass),
    }


def _col(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=float).reshape(-1, 1)


def law_batch(p: LawParameters, samples: int | None = None) -> dict:
    """Return programs and scalar diagnostics for a batch of designs.

    Parameters
    ----------
    p : LawParameters
        Parameter arrays of shape ``(P,)``; every design must be non-singular.
    samples : int, optional
        Samples per program (default :func:`default_samples`).

    Returns
    -------
    dict
        ``"t"`` (P, N) times in s, ``"coefficients"`` (8, P), the programs of
        :data:`PROGRAM_UNITS` as (P, N) arrays, ``"gravity_integral"`` (P, N), and the
        scalar diagnostics (P,) arrays: ``final_length`` m, ``initial_tension``,
        ``final_tension``, ``min_tension``, ``max_tension`` N (with ``*_time`` s),
        ``max_elongation`` m, ``max_reel_speed`` m/s (with time), ``retrieval_length`` m
        (with ``retrieval_start``, ``retrieval_end`` s), ``overshoot`` m (with time),
        ``reel_work`` J.
    """
    n = samples or default_samples(p)
    t = _col(p.duration) * np.linspace(0.0, 1.0, n)
    coeffs = closed_form_coefficients(
        p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega
    )
    cb = coeffs[..., None]
    G = gravity_integral_table(coeffs, p.omega, t)
    cols = LawParameters(*(_col(getattr(p, f)) for f in LawParameters.__dataclass_fields__))
    out = law_arrays(cols, cb, t, G)
    out["t"] = t
    out["coefficients"] = coeffs
    out["gravity_integral"] = G
    out.update(diagnostics(t, out))
    return out


def diagnostics(t: np.ndarray, prog: dict) -> dict:
    """Return the scalar diagnostics of sampled programs (see :func:`law_batch`)."""
    L, T = prog["length"], prog["tension"]
    d: dict[str, np.ndarray] = {}
    d["final_length"] = L[..., -1]
    d["initial_tension"] = T[..., 0]
    d["final_tension"] = T[..., -1]
    d["min_tension"], d["min_tension_time"] = extrema.refined_min(t, T)
    d["max_tension"], d["max_tension_time"] = extrema.refined_max(t, T)
    d["max_elongation"], d["max_elongation_time"] = extrema.refined_max(t, prog["elongation"])
    speed = np.abs(prog["reel_speed"])
    d["max_reel_speed"], d["max_reel_speed_time"] = extrema.refined_max(t, speed)
    d["retrieval_length"], d["retrieval_start"], d["retrieval_end"] = extrema.retrieval_length(
        t, L, prog["length_rate"]
    )
    Lmax, Lmax_t = extrema.hermite_max(t, L, prog["length_rate"])
    d["overshoot"] = np.maximum(Lmax - L[..., -1], 0.0)
    d["overshoot_time"] = Lmax_t
    power = T * prog["length_rate"]
    dt = t[..., 1] - t[..., 0]
    d["reel_work"] = _simpson(power, dt)
    return d


def _simpson(y: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """Integrate uniform samples along the last axis (composite Simpson; N odd)."""
    return simpson(y, dx=1.0, axis=-1) * dt
