"""Elastic model with a reel: the paid-out length and its rate are states.

The elastic model (:mod:`tetherdeploy.core.models.elastic`) pays out exactly the
tabulated command. Here a reel servo stands between the command ``l_c(t)`` and the
cable: the paid-out unstretched length ``l`` follows the command through

* a first-order lag of time constant ``tau`` (``tau l' + l = l_c``),
* a dead band ``b``: length errors ``|l_c - l| <= b`` are ignored,
* an optional tension feedback on the reel rate, ``k (T_s - T_c)`` with ``T_s`` the
  elastic part of the measured tension and ``T_c`` the planned tension (program 1 of
  the table): the reel pays out faster while the cable pulls harder than planned, which
  damps the axial oscillation,
* a speed limit ``|l'| <= v_max`` and an acceleration limit ``|l''| <= a_max``.

The demanded reel speed is::

    tau >= LAG_FLOOR:  v_d = db(l_c - l) / tau                               + k (T_s - T_c)
    tau <  LAG_FLOOR:  v_d = (l_c' - tau l_c'') + db(l_c - tau l_c' - l) / RESTORE
                                                                             + k (T_s - T_c)

clipped at ``+-v_max``; ``db(e) = sign(e) max(|e| - b, 0)``. A lag shorter than
:data:`LAG_FLOOR` would make the equations stiff for the explicit integrator, so it is
applied as its first-order effect, the command delayed by ``tau`` (``l_c - tau l_c'``),
tracked with feed-forward; the difference from the true lag is ``O(tau^2 l_c'')``, below
a micrometre for the paper's law. With ``tau = 0`` this is the ideal reel. Offsets from
the delayed command (a step of the command, a saturation, the dead band, the tension
feedback) are removed by the position loop with the time constant :data:`RESTORE`
(= ``LAG_FLOOR``): a fast reel follows a step of the command within about 10 ms. (A
slow position loop, 0.5 s, tried so that a tension feedback could act against it,
follows the steps of closed-loop re-planning far too slowly: the loop then diverges in
a quarter of the reference-set runs with lags below 20 ms, measured.)

Without an acceleration limit the reel speed is the demand, ``l' = v_d``, and the state
``v`` is unused (its rate is zero). With one, ``l' = v`` and::

    v' = clip(v_d' + (v_d - v) / LAG_FLOOR, -a_max, a_max)

so the reel speed follows the demand exactly while it can (``v_d'`` in closed form) and
catches up in ``LAG_FLOOR`` after a saturation.

**Law mode** (``law.kind = "friction"`` or ``"tension"``, the law's constants appended
to ``params`` as in the payout model, :mod:`~tetherdeploy.core.models.payout`): no reel
program; the reel pays out what the law lets go, holding the elastic cable at the law's
tension of the measured state, ``T_law = T0 + k1 (L - L_F) + k2 L' [+ m* L C]`` (``C``
the centrifugal and gravity-gradient acceleration per metre, as in the payout model).
It pays out the unstretched length that this tension stretches to ``L``,
``l_m = EF L / (EF + T_law)``, exactly along the flown motion (``l_m'`` from ``L''``,
``theta''``, ``phi''``) and removes any offset with the time constant :data:`RESTORE`::

    l' = l_m' + (l_m - l) / RESTORE        (t <= T_F; the reel locks after T_F)

so the cable's tension is the law's and the distance obeys the payout model's
equations, whatever the stiffness, while the cable stays elastic (its stretch, slack
and the ringing after the lock are flown). A massless reel under the brake's or law's
tension on its own rate (``T_s = T_law(l, l')``, so ``l' = (T_s - ...) / k2``) would
relax the stretch at the rate ``EF / (l k2)``: 2.2e4 1/s for the tension law on the
paper's baseline and 2.7e5 1/s on the slow deployment of docs/choosing-a-law.md, far
too stiff for the explicit integrator; this servo's fastest rate is ``1 / RESTORE``.
It is an ideal tension servo: the reel's lag, limits, dead band and tension feedback,
and a damped cable, are refused with a law (by the flight path).

State ``(L, L', theta, theta', phi, phi', l, v)``; the 3-D equations of motion are those
of the elastic model, with the reduced mass of two possibly unequal end bodies. The
monitor is the stretch ``L - l``: it reaching zero is a slack event. Parameters: the
common vector of :mod:`~tetherdeploy.core.models.protocol` extended by the entries
``P_LAG`` .. ``P_TENSION_GAIN`` (see :func:`reel_parameters`); table: program 0 the
reel command ``l_c``, program 1 (from :data:`TENSION_COLUMN`) the planned tension
``T_c``. Numba caches this file's functions without seeing edits of
:mod:`~tetherdeploy.core.models.reel_table` or :mod:`~tetherdeploy.core.models.elastic`
(whose ``program_at``, ``cable_tension`` and ``spherical_rates`` they inline): clear
``__pycache__/elastic_reel*.nb[ic]`` after such an edit.

References
----------
.. [1] docs/method.md, "System and equations of motion" and "Feedforward law, as
       implemented".
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tetherdeploy.core.models.elastic import cable_tension, spherical, spherical_rates
from tetherdeploy.core.models.protocol import (
    N_PARAMS,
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

__all__ = [
    "LAG_FLOOR",
    "MODEL",
    "N_REEL_PARAMS",
    "P_DEAD_BAND",
    "P_LAG",
    "P_MAX_ACCEL",
    "P_MAX_SPEED",
    "P_TENSION_GAIN",
    "RESTORE",
    "TENSION_COLUMN",
    "initial_state",
    "monitor",
    "reel_diagnostics",
    "reel_law",
    "reel_parameters",
    "rhs",
]

P_LAG = N_PARAMS  #: first-order lag time constant tau, s
P_MAX_SPEED = N_PARAMS + 1  #: reel speed limit, m/s (inf: none)
P_MAX_ACCEL = N_PARAMS + 2  #: reel acceleration limit, m/s^2 (inf: none)
P_DEAD_BAND = N_PARAMS + 3  #: dead band of the length error, m
P_TENSION_GAIN = N_PARAMS + 4  #: tension feedback gain on the reel rate, (m/s)/N
N_REEL_PARAMS = N_PARAMS + 5

# A law whose output is the tension (law mode): its constants follow the reel's, as in
# the payout model (``TensionDesign.law_constants``); params longer than N_REEL_PARAMS
# select the mode (the same compiled rhs: no new specialisation).
P_LAW_OFFSET = N_REEL_PARAMS  #: T0, N
P_LAW_STIFFNESS = N_REEL_PARAMS + 1  #: k1, N/m
P_LAW_DAMPING = N_REEL_PARAMS + 2  #: k2, N s/m
P_LAW_FINAL_LENGTH = N_REEL_PARAMS + 3  #: L_F, m
P_LAW_FEED_FORWARD = N_REEL_PARAMS + 4  #: 1: add m* L C; 0: not
P_LAW_END = N_REEL_PARAMS + 5  #: T_F, s: the reel locks after it
#: Number of law constants after the reel's settings.
N_LAW = 6

#: First table column of the planned tension (program 1; six columns per program).
TENSION_COLUMN = 6

#: Shortest lag integrated as a lag, s; shorter ones are applied as a delay (see above).
LAG_FLOOR = 0.01

#: Time constant of the position loop of a reel faster than LAG_FLOOR, s.
RESTORE = LAG_FLOOR


def reel_parameters(
    base: np.ndarray,
    *,
    lag: float = 0.0,
    max_speed: float = math.inf,
    max_accel: float = math.inf,
    dead_band: float = 0.0,
    tension_gain: float = 0.0,
) -> np.ndarray:
    """Return the reel model's ``params``: the common vector ``base`` and the reel's.

    Parameters
    ----------
    base : ndarray, shape (N_PARAMS,)
        From :func:`tetherdeploy.core.models.protocol.model_parameters`.
    lag : float
        First-order lag time constant, s (0: none).
    max_speed, max_accel : float
        Reel speed (m/s) and acceleration (m/s^2) limits (``inf``: none).
    dead_band : float
        Length error the servo ignores, m.
    tension_gain : float
        Gain of the tension error on the reel rate, (m/s)/N.
    """
    p = np.empty(N_REEL_PARAMS)
    p[:N_PARAMS] = base[:N_PARAMS]
    p[P_LAG] = lag
    p[P_MAX_SPEED] = max_speed
    p[P_MAX_ACCEL] = max_accel
    p[P_DEAD_BAND] = dead_band
    p[P_TENSION_GAIN] = tension_gain
    return p


@numba.njit(cache=True, inline="always")
def _dead_band(e, band):
    if e > band:
        return e - band, 1.0
    if e < -band:
        return e + band, 1.0
    return 0.0, 0.0


@numba.njit(cache=True, inline="always")
def reel_law(t, l, v, seg, L, Ld, params, tau, vmax, amax, band, k, table):
    """Return the reel's rates and what limited them (the servo of the module docstring).

    ``l`` (m) and ``v`` (m/s) are the reel's states; the tension feedback measures the
    cable segment at the reel, of unstretched length ``seg = l - const`` (m) and length
    ``L`` (m, rate ``Ld``, m/s); ``tau`` .. ``k`` are the reel's settings (``P_LAG`` ..
    ``P_TENSION_GAIN`` here; the bead model keeps them after its own), read by the
    caller at constant indices: a variable offset into ``params`` cost the elastic reel
    model 40 % of its run time.

    Returns ``(l', v', v_d unclipped, speed clipped, accel clipped, T_s)``.
    """
    tf = params[P_T_FIRST]
    h = params[P_H]
    nn = params[P_NODES]
    lc, lcd, lcdd = program_at(table, 0, tf, h, nn, t)
    Tc, Tcd, _ = program_at(table, TENSION_COLUMN, tf, h, nn, t)
    EF = params[P_EF]
    limited_accel = amax < math.inf
    ld_now = v if limited_accel else lcd  # rate used in the demand's derivative only
    if tau >= LAG_FLOOR:
        e, on = _dead_band(lc - l, band)
        vd = e / tau
        vd_dot = on * (lcd - ld_now) / tau
    else:
        e, on = _dead_band(lc - tau * lcd - l, band)
        vd = (lcd - tau * lcdd) + e / RESTORE
        vd_dot = lcdd + on * (lcd - tau * lcdd - ld_now) / RESTORE
    Ts = 0.0
    if k != 0.0:
        stretch = L - seg
        if stretch > 0.0:
            Ts = EF * stretch / seg
            vd_dot += k * (EF * (Ld * seg - L * ld_now) / (seg * seg) - Tcd)
        else:
            vd_dot -= k * Tcd
        vd += k * (Ts - Tc)
    raw = vd
    speed_clipped = 0.0
    if vd > vmax:
        vd = vmax
        vd_dot = 0.0
        speed_clipped = 1.0
    elif vd < -vmax:
        vd = -vmax
        vd_dot = 0.0
        speed_clipped = 1.0
    if not limited_accel:
        return vd, 0.0, raw, speed_clipped, 0.0, Ts
    a = vd_dot + (vd - v) / LAG_FLOOR
    accel_clipped = 0.0
    if a > amax:
        a = amax
        accel_clipped = 1.0
    elif a < -amax:
        a = -amax
        accel_clipped = 1.0
    return v, a, raw, speed_clipped, accel_clipped, Ts


@numba.njit(cache=True, inline="always")
def _reel(t, y, params, table):
    """Return the reel's rates and what limited them (:func:`reel_law` of this model)."""
    return reel_law(t, y[6], y[7], y[6], y[0], y[1], params, params[P_LAG],
                    params[P_MAX_SPEED], params[P_MAX_ACCEL], params[P_DEAD_BAND],
                    params[P_TENSION_GAIN], table)


@numba.njit(cache=True, inline="always")
def _law_rhs(t, y, params, dydt):
    """Law mode: the reel holds the cable at the law's tension (the module docstring).

    Writes the derivative of every state; returns the law's target reel length ``l_m``
    (m) and the cable tension (N).
    """
    EF = params[P_EF]
    ms = params[P_REDUCED_MASS]
    T = cable_tension(y[0], y[1], y[6], 0.0, EF, 0.0)  # undamped: refused otherwise
    _, nu1, nu2, oo = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                   params[P_MEAN_ANOMALY])
    spherical_rates(y, nu1, nu2, oo, T, ms, dydt)
    dydt[7] = 0.0
    L = y[0]
    Ld = y[1]
    w = y[3] + nu1
    st = math.sin(y[2])
    ct = math.cos(y[2])
    sp = math.sin(y[4])
    cp = math.cos(y[4])
    c = y[5] * y[5] + w * w * cp * cp + oo * (3.0 * ct * ct * cp * cp - 1.0)
    Tl = (params[P_LAW_OFFSET] + params[P_LAW_STIFFNESS] * (L - params[P_LAW_FINAL_LENGTH])
          + params[P_LAW_DAMPING] * Ld)
    # its rate along the flown motion (L'', theta'', phi'' just written)
    Tl_d = params[P_LAW_STIFFNESS] * Ld + params[P_LAW_DAMPING] * dydt[1]
    if params[P_LAW_FEED_FORWARD] > 0.0:
        c_d = (2.0 * y[5] * dydt[5] + 2.0 * w * (dydt[3] + nu2) * cp * cp
               - 2.0 * w * w * cp * sp * y[5]
               - 6.0 * oo * ct * cp * (st * y[3] * cp + ct * sp * y[5]))
        Tl += ms * L * c
        Tl_d += ms * (Ld * c + L * c_d)
    u = EF / (EF + Tl)
    lm = L * u
    if t > params[P_LAW_END]:
        dydt[6] = 0.0  # the reel locks at T_F
    else:
        dydt[6] = Ld * u - L * u * Tl_d / (EF + Tl) + (lm - y[6]) / RESTORE
    return lm, T


@numba.njit(cache=True, error_model="numpy")
def rhs(t, y, params, table, dydt):
    """Write the derivative of ``(L, L', theta, theta', phi, phi', l, v)`` at ``t`` (s)."""
    if params.shape[0] > N_REEL_PARAMS:
        _law_rhs(t, y, params, dydt)
        return
    ld, vd, _, _, _, _ = _reel(t, y, params, table)
    T = cable_tension(y[0], y[1], y[6], ld, params[P_EF], params[P_DAMPING])
    _, nu1, nu2, k = kepler_frame(t, params[P_ECCENTRICITY], params[P_OMEGA],
                                  params[P_MEAN_ANOMALY])
    spherical_rates(y, nu1, nu2, k, T, params[P_REDUCED_MASS], dydt)
    dydt[6] = ld
    dydt[7] = vd


@numba.njit(cache=True, error_model="numpy")
def monitor(t, y, params, table):
    """Return the stretch ``L - l``, m: it reaching 0 is a slack event."""
    return y[0] - y[6]


@numba.njit(cache=True)
def output_row(t, y, params, table, out):
    """Write one sample's ``tracking_error`` (m), ``reel_speed`` (m/s),
    ``demanded_speed`` (m/s), speed and acceleration saturation (1 or 0) and ``tension``
    (N) at ``t`` (s) into ``out[:6]`` (the rows of :func:`reel_diagnostics`)."""
    if params.shape[0] > N_REEL_PARAMS:  # law mode: the servo's error and rate
        dy = np.empty(y.shape[0])
        lm, T = _law_rhs(t, y, params, dy)
        out[0] = lm - y[6]
        out[1] = dy[6]
        out[2] = dy[6]
        out[3] = 0.0
        out[4] = 0.0
        out[5] = T
        return
    ld, _, raw, sc, ac, _ = _reel(t, y, params, table)
    lc, _, _ = program_at(table, 0, params[P_T_FIRST], params[P_H], params[P_NODES], t)
    out[0] = lc - y[6]
    out[1] = ld
    out[2] = raw
    out[3] = sc
    out[4] = ac
    out[5] = cable_tension(y[0], y[1], y[6], ld, params[P_EF], params[P_DAMPING])


@numba.njit(cache=True)
def _diagnostics(times, Y, params, table, out):
    row = np.empty(6)
    for k in range(times.size):
        output_row(times[k], Y[k], params, table, row)
        for i in range(6):
            out[i, k] = row[i]


def reel_diagnostics(t, Y, params, table) -> dict:
    """Return what the reel did at the samples ``t`` (s) of the states ``Y``.

    Returns
    -------
    dict of str to ndarray, shape (m,)
        ``tracking_error`` ``l_c - l`` (m), ``reel_speed`` ``l'`` (m/s),
        ``demanded_speed`` before the speed limit (m/s), ``speed_saturated`` and
        ``accel_saturated`` (bool), ``tension`` (N).
    """
    t = np.ascontiguousarray(t, dtype=float)
    Y = np.ascontiguousarray(Y, dtype=float)
    out = np.full((6, t.size), np.nan)
    _diagnostics(t, Y, params, np.ascontiguousarray(table), out)
    return _diagnostics_dict(out)


def _diagnostics_dict(out) -> dict:
    return {
        "tracking_error": out[0],
        "reel_speed": out[1],
        "demanded_speed": out[2],
        "speed_saturated": out[3] > 0.5,
        "accel_saturated": out[4] > 0.5,
        "tension": out[5],
    }


def initial_state(ic: InitialConditions, params=None, table=None, *,
                  reel_length: float | None = None,
                  reel_speed: float | None = None) -> np.ndarray:
    """Return ``(L, L', theta, theta', phi, phi', l, v)`` at push-off.

    Parameters
    ----------
    ic : InitialConditions
    params, table : ndarray, optional
        Those of the run: the reel starts on the command (program 0) at its first node.
    reel_length : float, optional
        Unstretched length paid out at push-off, m (default the command's first value).
    reel_speed : float, optional
        Reel speed at push-off, m/s (default the command's first rate).
    """
    if reel_length is None or reel_speed is None:
        if params is None or table is None:
            raise TypeError("the reel model needs the run's params and table (or "
                            "reel_length and reel_speed) to start the reel")
        l0, v0, _ = program_at(np.ascontiguousarray(table), 0, params[P_T_FIRST],
                               params[P_H], params[P_NODES], params[P_T_FIRST])
        reel_length = l0 if reel_length is None else reel_length
        reel_speed = v0 if reel_speed is None else reel_speed
    return np.array([ic.length, ic.length_rate, ic.pitch, ic.spin_rate, ic.roll,
                     ic.roll_rate, reel_length, reel_speed], dtype=float)


def _default_parameters(base: np.ndarray) -> np.ndarray:
    """Return the reel model's ``params`` for an ideal reel."""
    return reel_parameters(base)


def tension(t, Y, params, table) -> np.ndarray:
    """Return the cable tension at the samples, N."""
    return reel_diagnostics(t, Y, params, table)["tension"]


def outputs(t, Y, params, table) -> dict:
    """Return the run's outputs: the tension (N), the paid-out length (m), the command
    (m), the tracking error (command minus paid out, m), the reel speed (m/s) and the
    limits in force."""
    return outputs_from_rows(None, Y, reel_diagnostics(t, Y, params, table))


def outputs_from_rows(R, Y, r=None) -> dict:
    """Return :func:`outputs` from the rows of :func:`output_row` (``R``, shape (6, m))
    and the states ``Y``."""
    r = _diagnostics_dict(R) if r is None else r
    return {"tension": r["tension"], "reel_length": Y[:, 6].copy(),
            "reel_command": Y[:, 6] + r["tracking_error"],
            "tracking_error": r["tracking_error"], "reel_speed": r["reel_speed"],
            "speed_saturated": r["speed_saturated"], "accel_saturated": r["accel_saturated"]}


def setup(s: FlightSetup) -> tuple[Model, np.ndarray, np.ndarray]:
    """Return this model, its parameters (the reel's settings of ``s.reel``, an ideal
    reel when None) and the push-off state (the reel on ``s.command_start``)."""
    params = reel_parameters(s.base, **(s.reel or {}))
    if s.law:  # law mode (the flight path refuses the reel's settings with it)
        if len(s.law) != N_LAW:
            raise ValueError(f"the elastic_reel model flies a law whose output is the "
                             f"tension with {N_LAW} constants, got {len(s.law)}")
        params = np.concatenate([params, np.asarray(s.law, dtype=float)])
    l0, v0 = s.command_start
    return MODEL, params, initial_state(s.initial, reel_length=float(l0),
                                        reel_speed=float(v0))


MODEL = Model(
    name="elastic_reel",
    description="elastic unilateral cable paid out by a lagging, limited reel servo, 3-D",
    state_names=("length", "length_rate", "pitch", "spin_rate", "roll", "roll_rate",
                 "reel_length", "reel_speed"),
    state_units=("m", "m/s", "rad", "rad/s", "rad", "rad/s", "m", "m/s"),
    command="unstretched_length",
    monitor_meaning="the stretch L - l reaches zero (the cable goes slack)",
    rhs=rhs,
    monitor=monitor,
    initial_state=initial_state,
    tension=tension,
    spherical=spherical,
    parameters=_default_parameters,
    capabilities=Capabilities(spherical_singularity=True, reel_always=True,
                              tension_reel=True),
    setup=setup,
    outputs=outputs,
    output_row=output_row,
    output_rows=6,
    outputs_from_rows=outputs_from_rows,
)
