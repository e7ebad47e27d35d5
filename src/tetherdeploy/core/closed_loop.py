"""Closed-loop re-planning, the whole loop in one compiled function per model.

At every re-planning instant ``t_k = k / rate`` the measured pitch and spin rate (with
optional Gaussian noise) start a new pitch polynomial over the time left
(:func:`tetherdeploy.core.replan.replan_coefficients`, end conditions of docs/method.md); its
reel program (the unstretched length to pay out, with its rate and acceleration) and its
tension are tabulated over the next interval and that segment is integrated. The
measurement, the identification of stiffness and lag, the re-plan (the compiled 8x8
solve), the segment law, the Hermite table, the DOP853 integration of every segment and
of the free phase, and the refusals run in one compiled kernel, specialised per model
and disk-cached as the integrator's kernels are
(:func:`tetherdeploy.core.integrate.specialise`, for the model's state size), and with
them the model's outputs on each segment's samples, with the segment's table, when the
model gives them in compiled form (``Model.output_row``; otherwise its ``outputs`` are
evaluated afterwards, per segment, in Python: the same numbers, at about twice the
loop's cost for the elastic model). ``tests/closed_loop_reference.py`` keeps the former
segment-by-segment Python loop as the test oracle (reproduced bit for bit), and
``tests/closed_loop_independent.py`` an independent route (NumPy re-plans, the law in
closed form, scipy's DOP853) that it meets to the integrators' tolerances.
In an elliptic orbit (``params[P_ECCENTRICITY] > 0``) the re-plans take the orbit's
law (:func:`tetherdeploy.core.replan.replan_coefficients_orbit`,
:func:`tetherdeploy.core.orbit_segment.segment_law_orbit`): the frame's ``nu'``,
``nu''`` and the gradient ``mu/r^3`` at the re-planning instant where the circle has
``omega``, ``0`` and ``omega^2``; on a circle the circle's code runs, bit for bit.
Everything below was chosen by flying the alternatives (``tests/test_closed_loop.py``
and the README's comparison hold the numbers):

* **Length and spin.** The measured length and spin rate carry the axial oscillation of
  the elastic cable (10 to 18 Hz for the paper's tether, with the spin modulated by it
  through the angular momentum), which 10-Hz re-planning cannot resolve. By default
  (``length_source="reel"``) the new plan starts at the slow length, the paid-out
  length stretched by the planned tension, ``L = l (1 + T_plan / EF_hat)``, and at the
  spin that the measured angular momentum ``(omega + theta') L_m^2`` gives at that
  length; the measured length then only calibrates the stretch (``EF_hat``, below).
  Starting from the measured length instead (``length_source="measured"``) re-bases the
  command on the oscillating bodies every interval and lets the oscillation grow in
  runs with a reel lag near 20 ms (measured).
* **Length rate.** The measured length rate carries the axial oscillation of the
  elastic cable (10 to 18 Hz for the paper's tether), which 10-Hz re-planning cannot
  resolve: fed into the new plan (as the pitch acceleration, through the pitch
  equation) it pumps that oscillation, and a 0.03 % error of the reduced mass then
  grows into metres within seconds (measured). By default (``length_rate="plan"``) the
  new plan takes ``L' = L g`` with ``g`` of the plan in force, so the second and third
  pitch derivatives stay continuous across re-plans and only the slow states (pitch,
  spin, length) are re-based; ``length_rate="measured"`` feeds the measurement (and
  its noise) instead.
* **Stretch.** The reel pays out ``l = L / (1 + T / EF_hat)``. ``EF_hat`` is the cable's
  stiffness identified on line from the load cell and the paid-out length, the least
  squares of ``T = EF (L - l) / l`` over the re-plans so far (the nominal ``EF`` until
  the first one): computed with the nominal stiffness, a 10 % error of ``EF`` adds the
  stretch error (about 6 mm at push-off) at every re-plan and the tether collapses
  within seconds (measured).
* **Reel lag.** The command leads the plan by the reel's first-order lag,
  ``l_c = l + tau_hat l'``, with ``tau_hat`` identified from the reel's own lead over
  the last interval, ``l_c - l = tau l'`` (:func:`identify_lag`; ``reel.lag`` until a
  fit is accepted). Without the lead a 20-ms lag makes the loop diverge (measured).
* **Steps.** The command steps at a re-plan by the difference between the new plan and
  the command in force (``max_command_jump``; zero without errors): fading the step in
  over the interval (tried) delays the correction by half an interval, and at 10 Hz
  that delay makes the loop unstable (measured).

Damping. Nothing here damps the axial oscillation of the cable, and a push-off with a
stiffness error excites it (the cable is pre-stretched for the nominal stiffness): late
in the deployment, when the stretch is a few millimetres, it slackens the cable in both
loops. A tension feedback on the reel rate (``control.tension_feedback``, 1e-3 (m/s)/N
for the paper's tether, about ``1 / sqrt(m* EF / l)``) damps it; the lag identification
then accepts fits with residuals up to :data:`FIT_TOLERANCE` = 20 % (the feedback moves
the reel by more than its lag alone: at 5 % the fits are refused and a fifth of the
reference-set runs diverge, measured).

Re-planning stops ``stop`` seconds before the end of the deployment: a 7th-degree
polynomial that must meet four end conditions in a vanishing time left demands
corrections that grow like ``(time left)^-k`` in its k-th derivative (reel speed and
acceleration explode and the 8x8 boundary-value system becomes ill-conditioned), so the
last plan is flown to ``T_F`` unchanged (see :data:`tetherdeploy.simulation.REPLAN_STOP`
for the measured choice).

A plan whose reel speed over its interval would exceed ``speed_limit`` is not flown (the
reel cannot give it): the plan in force continues, and the refusal is counted and
reported. Slack-event counts restart with every segment (a crossing exactly on a
re-planning instant is not seen). Failures of the integration are returned as a status,
never raised.
"""


from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numba
import numpy as np

# The segment law: ONE line, so that another compiled law with the same signature and
# output rows (c, s, omega, L0, w0, m_star, EF, xq, wq, out) can replace it.
from tetherdeploy.core import background
from tetherdeploy.core.deployment_law import DEFAULT_NODES, segment_law
from tetherdeploy.core.integrate import _dop853_sized, _size_constant, specialise
from tetherdeploy.core.models.elastic import cable_tension
from tetherdeploy.core.models.protocol import (
    P_DAMPING,
    P_ECCENTRICITY,
    P_EF,
    P_H,
    P_MEAN_ANOMALY,
    P_NODES,
    P_OMEGA,
    P_T_FIRST,
)
from tetherdeploy.core.models.reel_table import fill_program, program_at
from tetherdeploy.core.orbit_motion import kepler_frame
from tetherdeploy.core.orbit_segment import orbit_jets, plan_length_rate, segment_law_orbit
from tetherdeploy.core.replan import replan_coefficients, replan_coefficients_orbit

# The grid entries of the parameter vector, one slice (the post-processing sets them).
assert (P_T_FIRST, P_H, P_NODES) == (P_T_FIRST, P_T_FIRST + 1, P_T_FIRST + 2)

__all__ = ["ClosedLoopReport", "ReplanSettings", "compile_kernel", "fly_closed_loop",
           "identify_lag", "replan_times"]

#: Gauss-Legendre nodes and weights of the gravity integral of the segment law.
_XQ, _WQ = np.polynomial.legendre.leggauss(DEFAULT_NODES)
@dataclass(frozen=True)
class ReplanSettings:
    """What re-planning aims at and how (SI units).

    Attributes
    ----------
    turns, duration, omega, final_spin_rate, final_length : float
        The nominal design's ``n``, ``T_F`` (s), orbital rate (rad/s), ``wF`` (rad/s)
        and ``L_F`` (m).
    hold : {"length", "spin"}
        What re-planning keeps.
    reduced_mass, axial_stiffness : float
        The nominal ``m*`` (kg) and ``EF`` (N) the plans are made with.
    rate : float
        Re-planning rate, Hz.
    stop : float
        No re-planning in the last ``stop`` seconds of the deployment.
    node_spacing : float
        Spacing of the tabulated plan, s (the design's).
    speed_limit : float
        Largest reel speed a plan may demand, m/s (``inf``: none).
    noise : tuple of 4 floats
        1-sigma measurement noise of pitch (rad), spin rate (rad/s), length (m) and
        length rate (m/s).
    design_coefficients : ndarray, shape (8,)
        The nominal pitch polynomial (the plan in force before the first re-plan).
    gravity_total : float
        ``G_g(T_F)`` of the nominal design (the gravity part of the length-law integral).
    gravity_at_replans : ndarray
        ``G_g(t_k)`` of the nominal design at :attr:`replan_times`.
    initial_reel_length : float
        Unstretched length paid out at push-off, m.
    initial_reel_rate : float
        Its rate at push-off, m/s (the design's): the load cell's damping term at the
        first re-plan, before a command of the loop is in force.
    reel_lag : float
        The nominal reel lag, s: the lead of the command until the reel's own lag is
        identified.
    length_rate : {"plan", "measured"}
        Where the new plan's initial length rate comes from (see the module notes).
    length_source : {"reel", "measured"}
        Where the new plan's initial length (and spin) come from (see the module notes).
    initial_tension : float
        Designed tension at push-off, N (at the deployer's end).
    linear_density, end_mass, final_reel_length : float
        The cable's ``rho`` (kg/m), each body's mass at push-off (kg) and the design's
        final unstretched length paid out (m): the massive law of the bead chain's loop
        (:mod:`tetherdeploy.core.closed_loop_beads`; the compiled loop is massless).
    initial_mean_tension : float
        Designed mean tension over the cable at push-off, ``EF (L/l - 1)``, N.
    """

    turns: float
    duration: float
    omega: float
    final_spin_rate: float
    final_length: float
    hold: str
    reduced_mass: float
    axial_stiffness: float
    rate: float
    stop: float
    node_spacing: float
    speed_limit: float
    noise: tuple
    design_coefficients: np.ndarray
    gravity_total: float
    gravity_at_replans: np.ndarray = field(repr=False)
    initial_reel_length: float = math.nan
    initial_reel_rate: float = 0.0
    reel_lag: float = 0.0
    length_rate: str = "plan"
    length_source: str = "reel"
    initial_tension: float = math.nan
    linear_density: float = 0.0
    end_mass: float = math.nan
    final_reel_length: float = math.nan
    initial_mean_tension: float = math.nan

    @property
    def replan_times(self) -> np.ndarray:
        """Re-planning instants ``k / rate`` before ``T_F - stop``, s."""
        return replan_times(self.rate, self.duration, self.stop)


def replan_times(rate: float, duration: float, stop: float) -> np.ndarray:
    """Return the re-planning instants ``k / rate`` with ``t_k < duration - stop``, s."""
    n = int(math.floor((duration - stop) * rate - 1e-9)) + 1
    t = np.arange(max(n, 1)) / rate
    return t[t < duration - stop] if duration - stop > 0 else t[:1]


@dataclass
class ClosedLoopReport:
    """What re-planning did in one run.

    Attributes
    ----------
    replans : int
        Plans flown (the first at ``t = 0``).
    rejected : int
        Plans not flown because their reel speed exceeded the limit.
    first_rejected_time : float
        s (NaN when none).
    max_rejected_speed : float
        Largest reel speed a rejected plan demanded, m/s (NaN when none).
    max_plan_speed : float
        Largest reel speed of the plans flown, m/s.
    last_replan_time : float
        s.
    final_spin_target : float
        ``wF*`` of the last plan, rad/s.
    max_command_jump : float
        Largest step of the reel command at a re-plan, m.
    lag_estimate : float
        The reel lag the command led by at the last re-plan, s.
    stiffness_estimate : float
        The identified ``EF`` at the last re-plan, N.
    """

    replans: int = 0
    rejected: int = 0
    first_rejected_time: float = math.nan
    max_rejected_speed: float = math.nan
    max_plan_speed: float = 0.0
    last_replan_time: float = math.nan
    final_spin_target: float = math.nan
    max_command_jump: float = 0.0
    lag_estimate: float = 0.0
    stiffness_estimate: float = math.nan


#: Reel speed above which a sample enters the identification of the reel's lag, m/s.
FIT_MIN_SPEED = 1e-3

#: Largest relative residual of a first-order-lag fit that is accepted.
FIT_TOLERANCE = 0.2

#: Largest reel lag the command leads by, s.
LAG_MAX = 1.0



@numba.njit(cache=True, nogil=True)
def _identify_lag(lead, speed, previous):
    """Compiled :func:`identify_lag` (the only implementation)."""
    n = 0
    for i in range(speed.size):
        if abs(speed[i]) > FIT_MIN_SPEED:
            n += 1
    if n < 3:
        return previous
    a = np.empty(n)
    v = np.empty(n)
    j = 0
    for i in range(speed.size):
        if abs(speed[i]) > FIT_MIN_SPEED:
            a[j] = lead[i]
            v[j] = speed[i]
            j += 1
    tau = np.dot(a, v) / np.dot(v, v)
    norm = np.dot(a, a)
    if norm > 0.0:
        r = a - tau * v
        resid = math.sqrt(np.dot(r, r) / norm)
        if resid > FIT_TOLERANCE:
            return previous
    return tau if 0.0 <= tau <= LAG_MAX else previous


def identify_lag(lead: np.ndarray, speed: np.ndarray, previous: float) -> float:
    """Return the lag of a reel from its lead ``l_c - l`` (m) and speed ``l'`` (m/s).

    A first-order lag obeys ``l_c - l = tau l'``: ``tau`` is the least-squares slope
    over the samples faster than :data:`FIT_MIN_SPEED`. A fit whose relative residual
    exceeds :data:`FIT_TOLERANCE` (the reel is not behaving as a lag: at rest, right
    after a step, saturated, an ideal servo absorbing an offset) or whose slope lies
    outside ``[0, LAG_MAX]`` is refused and ``previous`` (s) kept.
    """
    return float(_identify_lag(np.ascontiguousarray(lead, dtype=float),
                               np.ascontiguousarray(speed, dtype=float), float(previous)))


@numba.njit(cache=True, nogil=True)
def _plan_jerk(c, x):
    """Return the third derivative of the pitch polynomial ``c`` at local time ``x``, rad/s^3."""
    acc = 0.0
    xp = 1.0  # x^(i - 3), by repeated products
    for i in range(3, 8):
        acc += i * (i - 1) * (i - 2) * c[i] * xp
        xp *= x
    return acc


@numba.njit(cache=True, nogil=True)
def _plan_length_rate(c, x, length, omega):
    """Return ``L' = L g`` with ``g`` of the length law of ``c`` at local time ``x``, m/s:
    the orbit's rate on a circle (``nu' = omega``, ``nu'' = 0``, ``mu/r^3 = omega^2``),
    the same floats."""
    return plan_length_rate(c, x, length, omega, 0.0, omega * omega)


@numba.njit(cache=True, nogil=True)
def _nodes(span, n, shift, t0, local, node_t):
    """Write the local times ``linspace(0, span, n) + shift`` and the node times ``t0 + ...``.

    ``numpy.linspace``'s arithmetic (``j * (span / (n - 1))``, the last one ``span``).
    """
    step = span / (n - 1)
    for j in range(n - 1):
        local[j] = j * step + 0.0 + shift
    local[n - 1] = span + shift
    for j in range(n):
        node_t[j] = t0 + (local[j] - local[0])


@numba.njit(cache=True, nogil=True)
def _max_abs(x):
    """Return ``max(|x|)``, NaN when any entry is NaN (``numpy.max`` of ``abs``)."""
    out = 0.0
    for i in range(x.size):
        v = abs(x[i])
        if np.isnan(v):
            return np.nan
        if v > out:
            out = v
    return out


@numba.njit(cache=True, nogil=True)
def _all_finite(x):
    for i in range(x.size):
        if not np.isfinite(x[i]):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _no_output_row(t, y, params, table, out):
    """The output row of a model without one (``N_ROWS = 0``: never called)."""


# Entries of the settings vector of the compiled loop.
_S_TURNS, _S_DURATION, _S_OMEGA, _S_WF, _S_LF, _S_MSTAR, _S_EF, _S_H = range(8)
_S_SPEED_LIMIT, _S_GRAVITY, _S_REEL0, _S_LAG, _S_TENSION0, _S_REEL_RATE0 = range(8, 14)
_N_SETTINGS = 14

# Entries of the report vector (floats) returned by the compiled loop.
_R_FIRST_REJECTED, _R_MAX_REJECTED, _R_MAX_PLAN, _R_LAST, _R_TARGET = range(5)
_R_JUMP, _R_LAG, _R_STIFFNESS, _R_REPLANS, _R_REJECTED = range(5, 10)


def _closed_loop_template(y0, t_eval, params, times, noise, settings, c0, gravity_at, reel,
                          hold_length, plan_rate, reel_source, rtol, atol, max_steps, xq,
                          wq):
    """The whole closed loop, on the ``rhs`` and ``monitor`` globals of its copy.

    Compiled per model by :func:`_kernel` (see :func:`tetherdeploy.core.integrate.specialise`).
    ``noise`` holds the scaled draws (one row per re-planning instant, in the order
    pitch, spin rate, length, length rate). Returns the states at ``t_eval``, the
    integrator's counters, the report vector, the segments' sample ranges, table rows
    and grids, the tables, the number of segments and the first sample of the free
    phase (``t_eval.size`` when it was not flown).
    """
    T_F = settings[_S_DURATION]
    h = settings[_S_H]
    omega = settings[_S_OMEGA]
    n_times = times.size
    m = t_eval.size
    # The states the integrator loops over: the copy's N_STATE, a constant LLVM unrolls
    # the loops with (as the open loop's kernel), or any size (-1).
    n_state = y0.size if N_STATE < 0 else N_STATE  # noqa: F821 (a global of each copy)
    params = params.copy()
    # The Kepler orbit (e > 0): the plans take its nu', nu'' and mu/r^3 at the re-plan
    # instants and its end values at T_F; on a circle the code of the circle, bit for bit.
    ecc = params[P_ECCENTRICITY]
    elliptic = ecc != 0.0
    mean_motion = params[P_OMEGA]
    M0 = params[P_MEAN_ANOMALY]
    nu_jet = np.empty(6)
    k_jet = np.empty(6)
    orbit_jets(T_F, ecc, mean_motion, M0, nu_jet, k_jet)
    nu1_end, nu2_end, nu3_end, k_end = nu_jet[0], nu_jet[1], 2.0 * nu_jet[2], k_jet[0]
    # The segments' ends and node counts, known in advance: one array for all tables.
    t_ends = np.empty(n_times)
    n_nodes = np.empty(n_times, np.int64)
    total = 0
    for k in range(n_times):
        if k == n_times - 1:
            t_next = T_F
        else:
            t_next = min(times[k + 1], T_F)
            if T_F - t_next <= 0.0:
                t_next = T_F
        t_ends[k] = t_next
        nn = max(2, int(math.ceil((t_next - times[k]) / h - 1e-9))) + 1
        n_nodes[k] = nn
        total += nn
    n_max = 2
    for k in range(n_times):
        n_max = max(n_max, n_nodes[k])
    tables = np.zeros((total, 12))
    seg_samples = np.zeros((n_times, 2), np.int64)
    seg_rows = np.zeros((n_times, 2), np.int64)
    seg_grid = np.zeros((n_times, 3))
    report = np.zeros(10)
    report[_R_FIRST_REJECTED] = np.nan
    report[_R_MAX_REJECTED] = np.nan
    report[_R_LAST] = np.nan
    Y = np.full((m, n_state), np.nan)
    # The model's outputs, sample by sample with each segment's table (N_ROWS rows of
    # OUTPUT_ROW, globals of the copy; none for a model without a compiled row).
    n_rows = N_ROWS  # noqa: F821
    rows_out = np.full((n_rows, m), np.nan)
    row_buf = np.empty(max(n_rows, 1))

    prog = np.empty((8, n_max))
    local = np.empty(n_max)
    node_t = np.empty(n_max)
    value = np.empty(n_max)
    rate = np.empty(n_max)
    accel = np.empty(n_max)
    new_c = np.empty(8)
    plan_c = c0.copy()
    lead = np.empty(m)
    speed_s = np.empty(m)
    dydt = np.empty(n_state)
    plan_t0 = 0.0
    plan_L0 = y0[0]
    plan_w0 = y0[3]
    plan_wF = settings[_S_WF]
    lag = settings[_S_LAG]
    y = y0.copy()
    have_cmd = False
    cmd = 0.0
    sum_te = 0.0
    sum_ee = 0.0
    T_plan = settings[_S_TENSION0]
    stiffness = np.nan
    nsteps = 0
    nfev = 0
    n_events = 0
    status = 0
    t_first = np.nan
    i_out = 0
    n_seg = 0
    row = 0
    replans = 0
    rejected = 0
    table = np.zeros((2, 12))
    i_free = m
    k = 0
    free = False
    while True:
        if free:
            t0 = T_F
            te = t_eval[i_out:].copy()
            i_free = i_out
            j = m
            cnt = m - i_out
        else:
            t_k = times[k]
            t0 = t_k
            t_next = t_ends[k]
            nn = n_nodes[k]
            span = t_next - t_k
            # The measurement.
            th_m = y[2] + noise[k, 0]
            sp_m = y[3] + noise[k, 1]
            L_m = y[0] + noise[k, 2]
            Ld_m = y[1] + noise[k, 3]
            # The reel knows what it paid out (and at what rate); the load cell gives
            # the tension of the cable at the reel, damping included (docs/simulation.md,
            # "Load cell"): the plant's own cable_tension.
            if reel:
                l_now = y[6]
                if have_cmd:
                    rhs(t_k, y, params, table, dydt)  # noqa: F821
                    ld_now = dydt[6]
                else:
                    ld_now = settings[_S_REEL_RATE0]
            elif have_cmd:
                l_now = cmd
                _, ld_now, _ = program_at(table, 0, params[P_T_FIRST], params[P_H],
                                          params[P_NODES], t_k)
            else:
                l_now = settings[_S_REEL0]
                ld_now = settings[_S_REEL_RATE0]
            T_meas = cable_tension(y[0], y[1], l_now, ld_now, params[P_EF],
                                   params[P_DAMPING])
            strain = (L_m - l_now) / l_now
            if strain > 0.0 and T_meas > 0.0:
                sum_te += T_meas * strain
                sum_ee += strain * strain
            stiffness = sum_te / sum_ee if sum_ee > 0.0 else settings[_S_EF]
            # the frame's rate (omega on a circle), its rate of change and mu/r^3
            nu1, nu2, kk = omega, 0.0, omega * omega
            if elliptic:
                _, nu1, nu2, kk = kepler_frame(t_k, ecc, mean_motion, M0)
            if reel_source:
                # The slow length: what the reel paid out, stretched by the planned
                # tension; the slow spin: the measured angular momentum at that length.
                K = (nu1 + sp_m) * (L_m * L_m)
                L_m = l_now * (1.0 + T_plan / stiffness)
                sp_m = K / (L_m * L_m) - nu1
            if plan_rate:
                if elliptic:
                    Ld_m = plan_length_rate(plan_c, t_k - plan_t0, L_m, nu1, nu2, kk)
                else:
                    Ld_m = _plan_length_rate(plan_c, t_k - plan_t0, L_m, omega)
            jerk = _plan_jerk(plan_c, t_k - plan_t0)
            if elliptic:
                wF_new = replan_coefficients_orbit(
                    t_k, th_m, sp_m, L_m, Ld_m, jerk, settings[_S_TURNS], T_F, nu1, nu2, kk,
                    settings[_S_WF], settings[_S_LF], hold_length,
                    settings[_S_GRAVITY] - gravity_at[k], nu1_end, nu2_end, nu3_end, k_end,
                    new_c)
            else:
                wF_new = replan_coefficients(
                    t_k, th_m, sp_m, L_m, Ld_m, jerk, settings[_S_TURNS], T_F, omega,
                    settings[_S_WF], settings[_S_LF], hold_length,
                    settings[_S_GRAVITY] - gravity_at[k], new_c)
            flown = False
            if _all_finite(new_c):
                _nodes(span, nn, 0.0, t_k, local, node_t)
                if elliptic:
                    segment_law_orbit(new_c, local[:nn], t_k, ecc, mean_motion, M0, L_m,
                                      sp_m, settings[_S_MSTAR], stiffness, xq, wq,
                                      prog[:, :nn])
                else:
                    segment_law(new_c, local[:nn], omega, L_m, sp_m, settings[_S_MSTAR],
                                stiffness, xq, wq, prog[:, :nn])
                speed = _max_abs(prog[1, :nn])
                if not _all_finite(prog[0, :nn]):
                    pass
                elif speed > settings[_S_SPEED_LIMIT]:
                    rejected += 1
                    if rejected == 1:
                        report[_R_FIRST_REJECTED] = t_k
                    if not speed <= report[_R_MAX_REJECTED]:  # nanmax
                        report[_R_MAX_REJECTED] = speed
                else:
                    flown = True
                    plan_c[:] = new_c
                    plan_t0 = t_k
                    plan_L0 = L_m
                    plan_w0 = sp_m
                    plan_wF = wF_new
                    replans += 1
                    report[_R_LAST] = t_k
                    if speed > report[_R_MAX_PLAN]:
                        report[_R_MAX_PLAN] = speed
            if not flown:  # keep flying the plan in force
                _nodes(span, nn, t_k - plan_t0, t_k, local, node_t)
                if elliptic:
                    segment_law_orbit(plan_c, local[:nn], plan_t0, ecc, mean_motion, M0,
                                      plan_L0, plan_w0, settings[_S_MSTAR], stiffness, xq,
                                      wq, prog[:, :nn])
                else:
                    segment_law(plan_c, local[:nn], omega, plan_L0, plan_w0,
                                settings[_S_MSTAR], stiffness, xq, wq, prog[:, :nn])
            # Lead the plan by the reel's lag, so that a lagging reel pays out the plan.
            for i in range(nn):
                value[i] = prog[0, i] + lag * prog[1, i]
                rate[i] = prog[1, i] + lag * prog[2, i]
                accel[i] = prog[2, i] + lag * prog[3, i]
            if have_cmd:
                jump = abs(value[0] - cmd)
                if jump > report[_R_JUMP]:
                    report[_R_JUMP] = jump
            h_tab = (node_t[nn - 1] - node_t[0]) / (nn - 1)
            table = np.zeros((nn, 12))
            fill_program(table, 0, value[:nn], rate[:nn], accel[:nn], h_tab)
            fill_program(table, 6, prog[4, :nn], prog[5, :nn], prog[6, :nn], h_tab)
            params[P_T_FIRST] = node_t[0]
            params[P_H] = h_tab
            params[P_NODES] = float(nn)
            cmd = value[nn - 1]
            have_cmd = True
            T_plan = prog[4, nn - 1]
            tables[row:row + nn] = table
            seg_rows[n_seg, 0] = row
            seg_rows[n_seg, 1] = row + nn
            row += nn
            seg_grid[n_seg, 0] = node_t[0]
            seg_grid[n_seg, 1] = h_tab
            seg_grid[n_seg, 2] = float(nn)
            # The samples of this segment, and its end.
            j = i_out
            while j < m and t_eval[j] <= t_next:
                j += 1
            cnt = j - i_out
            if cnt > 0 and t_eval[j - 1] == t_next:
                te = t_eval[i_out:j].copy()
            else:
                te = np.empty(cnt + 1)
                te[:cnt] = t_eval[i_out:j]
                te[cnt] = t_next
        Ys, ns, nf, status, ne, tf = _dop853_sized(
            rhs,  # noqa: F821 (a global of each specialised copy, see _kernel)
            monitor,  # noqa: F821
            n_state, t0, y, te, params, table, rtol, atol, np.inf, 0.0, max(0, max_steps - nsteps))
        nsteps += ns
        nfev += nf
        if ne != 0 and n_events == 0:
            t_first = tf
        n_events += ne
        Y[i_out:j] = Ys[:cnt]
        if n_rows > 0:
            for q in range(cnt):
                OUTPUT_ROW(te[q], Ys[q], params, table, row_buf)  # noqa: F821
                for r in range(n_rows):
                    rows_out[r, i_out + q] = row_buf[r]
        if free:
            break
        seg_samples[n_seg, 0] = i_out
        seg_samples[n_seg, 1] = j
        n_seg += 1
        if reel:
            for q in range(cnt):
                yq = Ys[q]
                lc, _, _ = program_at(table, 0, params[P_T_FIRST], params[P_H],
                                      params[P_NODES], te[q])
                lead[q] = lc - yq[6]
                rhs(te[q], yq, params, table, dydt)  # noqa: F821
                speed_s[q] = dydt[6]
            lag = _identify_lag(lead[:cnt], speed_s[:cnt], lag)
        i_out = j
        y = Ys[Ys.shape[0] - 1].copy()
        if status != 0 or t_next >= T_F or k == n_times - 1:
            if status == 0 and i_out < m:
                free = True
                continue
            break
        k += 1
    report[_R_TARGET] = plan_wF
    report[_R_LAG] = lag
    report[_R_STIFFNESS] = stiffness
    report[_R_REPLANS] = replans
    report[_R_REJECTED] = rejected
    return (Y, nsteps, nfev, status, n_events, t_first, report, n_seg, seg_samples,
            seg_rows, seg_grid, tables, i_free, rows_out)


def _kernel(rhs, monitor, n_states=None, output_row=None, output_rows=0):
    """Return the closed loop compiled for this ``rhs``, ``monitor``, state size and
    output row (``output_row`` writing ``output_rows`` floats: the model's compiled
    outputs, :class:`tetherdeploy.core.models.protocol.Model`; None: none).

    Specialised and disk-cached as the integrator's kernels are (a copy of
    :func:`_closed_loop_template` with the model functions bound as globals, cached under
    a key naming the model and hashing the sources); a model without a source file gets
    the same copy compiled without the disk cache. ``n_states`` (the model's state
    size) is frozen into the copy, so that LLVM unrolls the integrator's loops over the
    states, as in the open loop's kernel (:func:`tetherdeploy.core.integrate._specialise`);
    None compiles it for any size.
    """
    if output_row is None:
        output_row, output_rows = _no_output_row, 0
    return _kernel_sized(rhs, monitor, _size_constant(n_states), output_row,
                         int(output_rows))


@functools.cache
def _kernel_sized(rhs, monitor, n_state, output_row, n_rows):
    constants = dict(N_STATE=n_state, OUTPUT_ROW=output_row, N_ROWS=n_rows)
    kernel = specialise(_closed_loop_template, rhs, monitor, **constants)
    if kernel is None:
        import types as pytypes

        namespace = dict(_closed_loop_template.__globals__, rhs=rhs, monitor=monitor,
                         **constants)
        py_func = pytypes.FunctionType(_closed_loop_template.__code__, namespace,
                                       _closed_loop_template.__name__)
        kernel = numba.njit(nogil=True)(py_func)
    return kernel


_vector = numba.types.float64[::1]
#: The one signature :func:`fly_closed_loop` calls the kernel with (it converts its
#: arguments to these types), so that :func:`compile_kernel` can compile it ahead.
KERNEL_SIGNATURE = (
    _vector, _vector, _vector, _vector, numba.types.float64[:, ::1], _vector, _vector,
    _vector, numba.types.boolean, numba.types.boolean, numba.types.boolean,
    numba.types.boolean, numba.types.float64, numba.types.float64, numba.types.int64,
    _vector, _vector,
)


def compile_kernel(rhs, monitor, *, n_states=None, output_row=None, output_rows=0,
                   wait=True):
    """Compile, or load from the disk cache, the closed loop of a model ahead of a run.

    The counterpart of :func:`tetherdeploy.core.integrate.compile_kernel`: call it
    before timing a closed-loop run, so that the time measured is the run's only. With
    ``wait``, a child process compiling this model's kernels
    (:func:`tetherdeploy.compile_cache.compile_in_background`) is waited for first.
    ``n_states``: the state size the run will fly (``y0.size``), the kernel
    :func:`fly_closed_loop` runs; None the kernel for any size; ``output_row``,
    ``output_rows``: the model's compiled outputs (see :func:`fly_closed_loop`'s
    ``rows``). Returns the kernel.
    """
    kernel = _kernel(rhs, monitor, n_states, output_row, output_rows)
    if not kernel.overloads:
        if wait:
            background.wait_for(rhs)
        kernel.compile(KERNEL_SIGNATURE)
    return kernel


def _settings_vector(cfg: ReplanSettings) -> np.ndarray:
    s = np.empty(_N_SETTINGS)
    s[_S_TURNS] = cfg.turns
    s[_S_DURATION] = cfg.duration
    s[_S_OMEGA] = cfg.omega
    s[_S_WF] = cfg.final_spin_rate
    s[_S_LF] = cfg.final_length
    s[_S_MSTAR] = cfg.reduced_mass
    s[_S_EF] = cfg.axial_stiffness
    s[_S_H] = cfg.node_spacing
    s[_S_SPEED_LIMIT] = cfg.speed_limit
    s[_S_GRAVITY] = cfg.gravity_total
    s[_S_REEL0] = cfg.initial_reel_length
    s[_S_LAG] = cfg.reel_lag
    s[_S_TENSION0] = cfg.initial_tension
    s[_S_REEL_RATE0] = cfg.initial_reel_rate
    return s


def fly_closed_loop(
    rhs,
    monitor,
    y0: np.ndarray,
    t_eval: np.ndarray,
    params: np.ndarray,
    cfg: ReplanSettings,
    noise: np.ndarray,
    outputs,
    *,
    reel: bool,
    rtol: float,
    atol: float,
    max_steps: int = 10_000_000,
    rows=None,
):
    """Fly a deployment under closed-loop re-planning, then the free phase.

    The whole loop (measurement, identification, re-plan, segment programs, table,
    integration, lag identification, refusals) runs in one compiled function per model;
    the model's ``rows`` (its compiled outputs) are evaluated in it too; without them
    ``outputs`` is evaluated afterwards, on each segment's samples with the segment's
    table.

    Parameters
    ----------
    rhs, monitor : numba dispatchers
        The plant model (elastic or elastic with reel); they read program 0 of the
        table as the reel command and program 1 as the planned tension.
    y0 : ndarray
        State at push-off; its first six entries are ``(L, L', theta, theta', phi, phi')``.
    t_eval : ndarray, shape (m,)
        Output times, s, from 0 to ``t_end`` with ``T_F`` among them.
    params : ndarray
        The plant's parameters; the table grid entries are overwritten per segment.
    cfg : ReplanSettings
    noise : ndarray, shape (n_replans, 4)
        Standard normal draws scaled by ``cfg.noise`` (one row per re-planning instant).
    outputs : callable
        ``outputs(t, Y, params, table) -> dict of (m_seg,) arrays`` (tension, command, ...)
        evaluated on each segment's samples with the segment's table (``params`` is one
        vector whose grid entries change between the calls: not to be kept).
    reel : bool
        True for a modelled reel (the states 6 and 7 are its paid-out length and speed,
        and the reel speed is the rate of state 6 that ``rhs`` gives); False for an
        ideal reel, which pays out the command itself.
    rows : tuple, optional
        ``(output_row, output_rows, outputs_from_rows)``, the model's outputs in
        compiled form (:class:`tetherdeploy.core.models.protocol.Model`): evaluated in
        the kernel on each segment's samples with the segment's table, the same numbers
        as ``outputs`` per segment, without a Python call per segment. None: ``outputs``.

    Returns
    -------
    Y : ndarray, shape (m, n)
    out : dict of str to ndarray, shape (m,)
        The ``outputs`` of every sample.
    nsteps, nfev, status, n_events : int
    t_first_event : float
    report : ClosedLoopReport
    """
    if cfg.hold not in ("length", "spin"):
        raise ValueError(f"hold = {cfg.hold!r}: expected 'length' or 'spin'")
    times = np.ascontiguousarray(cfg.replan_times, dtype=float)
    noise = np.asarray(noise, dtype=float)
    if noise.ndim != 2 or noise.shape[0] < times.size or noise.shape[1] != 4:
        raise ValueError(f"noise must have shape ({times.size}, 4), got {noise.shape}")
    scaled = np.ascontiguousarray(np.asarray(cfg.noise, dtype=float) * noise[:times.size])
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    params = np.ascontiguousarray(params, dtype=float)
    gravity_at = np.ascontiguousarray(cfg.gravity_at_replans, dtype=float)
    if gravity_at.size < times.size:
        raise ValueError(f"gravity_at_replans must hold {times.size} values, got "
                         f"{gravity_at.size}")
    (Y, nsteps, nfev, status, n_events, t_first, rep, n_seg, seg_samples, seg_rows,
     seg_grid, tables, i_free, R) = _kernel(rhs, monitor, np.size(y0),
                                            *(rows[:2] if rows else ()))(
        np.ascontiguousarray(y0, dtype=float), t_eval, params, times, scaled,
        _settings_vector(cfg), np.ascontiguousarray(cfg.design_coefficients, dtype=float),
        gravity_at, bool(reel), cfg.hold == "length", cfg.length_rate == "plan",
        cfg.length_source == "reel", float(rtol), float(atol), int(max_steps), _XQ, _WQ)
    report = ClosedLoopReport(
        replans=int(rep[_R_REPLANS]), rejected=int(rep[_R_REJECTED]),
        first_rejected_time=_number(rep[_R_FIRST_REJECTED]),
        max_rejected_speed=_number(rep[_R_MAX_REJECTED]),
        max_plan_speed=_number(rep[_R_MAX_PLAN]), last_replan_time=_number(rep[_R_LAST]),
        final_spin_target=_number(rep[_R_TARGET]), max_command_jump=_number(rep[_R_JUMP]),
        lag_estimate=_number(rep[_R_LAG]), stiffness_estimate=_number(rep[_R_STIFFNESS]))
    if rows:  # computed in the kernel: NaN rows where nothing was flown
        return (Y, rows[2](R, Y), int(nsteps), int(nfev), int(status), int(n_events),
                _number(t_first), report)
    # The outputs, segment by segment with each segment's table, then the free phase on
    # the last table (it holds its final value: the reel is stopped).
    pieces = []
    p = params.copy()  # one vector, its grid entries set per segment
    # Python numbers and lists (not NumPy scalars): this loop runs once per re-plan.
    grid = slice(P_T_FIRST, P_NODES + 1)
    spans = zip(seg_samples[:n_seg].tolist(), seg_rows[:n_seg].tolist(),
                seg_grid[:n_seg].tolist(), strict=True)
    for (i0, i1), (r0, r1), g in spans:
        if i1 > i0:
            p[grid] = g
            pieces.append((i0, i1, outputs(t_eval[i0:i1], Y[i0:i1], p, tables[r0:r1])))
    if i_free < t_eval.size:
        p[grid] = seg_grid[n_seg - 1]
        table = tables[seg_rows[n_seg - 1, 0]:seg_rows[n_seg - 1, 1]]
        pieces.append((i_free, t_eval.size, outputs(t_eval[i_free:], Y[i_free:], p, table)))
    out = {}
    m = t_eval.size
    end = pieces[-1][1] if pieces else 0
    for name, a in (pieces[0][2].items() if pieces else ()):
        parts = [piece[2][name] for piece in pieces]
        if end < m:
            parts.append(np.full(m - end, np.nan if a.dtype.kind == "f" else 0, dtype=a.dtype))
        out[name] = np.concatenate(parts)
    return (Y, out, int(nsteps), int(nfev), int(status), int(n_events), _number(t_first),
            report)


def _number(x) -> float:
    """Return ``x`` as a float; NaN as the object ``math.nan``, so that summaries of two
    identical runs compare equal (``==`` of dicts takes ``nan is nan`` as equal)."""
    x = float(x)
    return math.nan if math.isnan(x) else x
