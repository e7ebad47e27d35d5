"""Payout model: the cable pays out under the tension of a brake or a tension law.

Two bodies joined by an inextensible massless cable whose length ``L`` is a state: the
reel pays out whatever length the law's tension lets go (``law.kind`` ``friction`` or
``tension``, :mod:`tetherdeploy.core.tension_law`). The equations are the rigid model's
(docs/method.md) with the length equation solved for ``L''`` instead of ``T``::

    theta'' = -2 (theta' + omega) (L'/L - phi' tan phi) - 3 omega^2 sin theta cos theta
    phi''   = -2 (L'/L) phi' - [(theta' + omega)^2 + 3 omega^2 cos^2 theta] sin phi cos phi
    L''     = L C - T / m*,  C = phi'^2 + (theta' + omega)^2 cos^2 phi
                                 + omega^2 (3 cos^2 theta cos^2 phi - 1)
    T       = T0 + k1 (L - L_F) + k2 L' [+ m* L C]   (t <= T_F)

After ``T_F`` the reel locks: ``L`` is held (``L' = L'' = 0``) and the tension is the
constraint force ``m* L C``, as in the rigid model. State ``(theta, theta', phi, phi',
L, L')``; the law's constants follow the common ``params`` vector. The monitor is the
tension: reaching 0 is a slack event (the law would have to push).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.models.protocol import (
    N_PARAMS,
    P_OMEGA,
    P_REDUCED_MASS,
    Capabilities,
    FlightSetup,
    InitialConditions,
    Model,
)

__all__ = ["MODEL", "N_LAW", "monitor", "rhs"]

P_LAW_OFFSET = N_PARAMS  #: T0, N
P_LAW_STIFFNESS = N_PARAMS + 1  #: k1, N/m
P_LAW_DAMPING = N_PARAMS + 2  #: k2, N s/m
P_LAW_FINAL_LENGTH = N_PARAMS + 3  #: L_F, m
P_LAW_FEED_FORWARD = N_PARAMS + 4  #: 1: add m* L C; 0: not
P_LAW_END = N_PARAMS + 5  #: T_F, s: the reel locks after it
#: Number of law constants after the common vector.
N_LAW = 6


@numba.njit(cache=True, error_model="numpy")
def _centripetal(y, omega):
    """``C`` (1/s^2): the centrifugal and gravity-gradient acceleration per metre."""
    w = y[1] + omega
    ct = math.cos(y[0])
    cp = math.cos(y[2])
    return y[3] * y[3] + w * w * cp * cp + omega * omega * (3.0 * ct * ct * cp * cp - 1.0)


@numba.njit(cache=True, error_model="numpy")
def law_tension(t, y, params):
    """Return the cable tension, N: the law's until ``T_F``, the lock's after it."""
    ms = params[P_REDUCED_MASS]
    c = _centripetal(y, params[P_OMEGA])
    if t > params[P_LAW_END]:
        return ms * y[4] * c
    T = (params[P_LAW_OFFSET] + params[P_LAW_STIFFNESS] * (y[4] - params[P_LAW_FINAL_LENGTH])
         + params[P_LAW_DAMPING] * y[5])
    if params[P_LAW_FEED_FORWARD] > 0.0:
        T += ms * y[4] * c
    return T


@numba.njit(cache=True, error_model="numpy")
def rhs(t, y, params, table, dydt):
    """Write the derivative of ``(theta, theta', phi, phi', L, L')`` at ``t`` (s)."""
    omega = params[P_OMEGA]
    locked = t > params[P_LAW_END]
    L = y[4]
    Ld = 0.0 if locked else y[5]
    w = y[1] + omega
    st = math.sin(y[0])
    ct = math.cos(y[0])
    sp = math.sin(y[2])
    cp = math.cos(y[2])
    rate = Ld / L
    dydt[0] = y[1]
    dydt[1] = -2.0 * w * (rate - y[3] * sp / cp) - 3.0 * omega * omega * st * ct
    dydt[2] = y[3]
    dydt[3] = -2.0 * rate * y[3] - (w * w + 3.0 * omega * omega * ct * ct) * sp * cp
    dydt[4] = Ld
    if locked:
        dydt[5] = 0.0
    else:
        dydt[5] = (L * _centripetal(y, omega)
                   - law_tension(t, y, params) / params[P_REDUCED_MASS])


@numba.njit(cache=True, error_model="numpy")
def monitor(t, y, params, table):
    """Return the tension, N: it reaching 0 is a slack event."""
    return law_tension(t, y, params)


@numba.njit(cache=True)
def _tension_series(times, Y, params, out):
    for k in range(times.size):
        out[k] = law_tension(times[k], Y[k], params)


def parameters(base: np.ndarray) -> np.ndarray:
    """Return ``base`` with no law: the reel locked throughout (``T_F = -inf``)."""
    law = np.zeros(N_LAW)
    law[P_LAW_END - N_PARAMS] = -math.inf
    return np.concatenate([base, law])


def setup(s: FlightSetup):
    """Return the model, ``params`` with the law's constants, and the push-off state."""
    if len(s.law) != N_LAW:
        raise ValueError(f"the payout model flies a law whose output is the tension "
                         f"({N_LAW} constants), got {len(s.law)}")
    params = np.concatenate([s.base, np.asarray(s.law, dtype=float)])
    return MODEL, params, initial_state(s.initial)


def initial_state(ic: InitialConditions, params=None, table=None) -> np.ndarray:
    """Return ``(theta, theta', phi, phi', L, L')`` at push-off."""
    return np.array([ic.pitch, ic.spin_rate, ic.roll, ic.roll_rate, ic.length,
                     ic.length_rate], dtype=float)


def tension(t, Y, params, table) -> np.ndarray:
    """Return the tension at the samples, N (negative: the law would push)."""
    t = np.ascontiguousarray(t, dtype=float)
    out = np.empty(t.size)
    _tension_series(t, np.ascontiguousarray(Y, dtype=float), params, out)
    return out


def _length_rate(t, Y, params) -> np.ndarray:
    return np.where(np.asarray(t) > params[P_LAW_END], 0.0, Y[:, 5])


def spherical(t, Y, params, table, pitch0: float = 0.0) -> dict:
    """Return the common spherical view (the length rate is 0 once the reel locks)."""
    return {"length": Y[:, 4].copy(), "length_rate": _length_rate(t, Y, params),
            "pitch": Y[:, 0].copy(), "spin_rate": Y[:, 1].copy(), "roll": Y[:, 2].copy(),
            "roll_rate": Y[:, 3].copy()}


def outputs(t, Y, params, table) -> dict:
    """The run's outputs: the law's tension; the reel pays out the distance itself."""
    n = np.asarray(t).size
    L = Y[:, 4].copy()
    return {"tension": tension(t, Y, params, table), "reel_length": L, "reel_command": L,
            "tracking_error": np.zeros(n), "reel_speed": _length_rate(t, Y, params),
            "speed_saturated": np.zeros(n, bool), "accel_saturated": np.zeros(n, bool)}


MODEL = Model(
    name="payout",
    description="the cable pays out under a brake's or tension law's tension (inextensible)",
    state_names=("pitch", "spin_rate", "roll", "roll_rate", "length", "length_rate"),
    state_units=("rad", "rad/s", "rad", "rad/s", "m", "m/s"),
    command="length",
    monitor_meaning="the law's tension reaches zero (it would have to push)",
    rhs=rhs,
    monitor=monitor,
    initial_state=initial_state,
    tension=tension,
    spherical=spherical,
    parameters=parameters,
    setup=setup,
    outputs=outputs,
    capabilities=Capabilities(
        reel_model=False, closed_loop=False, stretch=False, axial_modes=False,
        spherical_singularity=True, measured_length_source=False, tension_law=True,
        refused_errors=(("stiffness", "cannot honour it: it has no cable stiffness"),
                        ("reel_lag", "cannot honour it: it flies an ideal reel"))),
)
