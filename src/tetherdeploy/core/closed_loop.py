"""Closed-loop re-planning flown segment by segment with the compiled integrator.

At every re-planning instant ``t_k = k / rate`` the measured pitch and spin rate (with
optional Gaussian noise) start a new pitch polynomial over the time left
(:func:`tetherdeploy.core.replan.replan`, end conditions of SPEC.md); its reel program
(the unstretched length to pay out, with its rate and acceleration) and its tension are
tabulated over the next interval and that segment is integrated with the compiled loop.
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
last plan is flown to ``T_F`` unchanged (see :data:`tetherdeploy.flight.REPLAN_STOP`
for the measured choice).

A plan whose reel speed over its interval would exceed ``speed_limit`` is not flown (the
reel cannot give it): the plan in force continues, and the refusal is counted and
reported. Slack-event counts restart with every segment (a crossing exactly on a
re-planning instant is not seen). Failures of the integration are returned as a status,
never raised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models.protocol import P_EF, P_H, P_NODES, P_T_FIRST
from tetherdeploy.core.models.reel_table import build_table
from tetherdeploy.core.plan_segment import segment_programs
from tetherdeploy.core.replan import Plan, replan

__all__ = ["ClosedLoopReport", "ReplanSettings", "fly_closed_loop", "identify_lag",
           "replan_times"]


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
    reel_lag : float
        The nominal reel lag, s: the lead of the command until the reel's own lag is
        identified.
    length_rate : {"plan", "measured"}
        Where the new plan's initial length rate comes from (see the module notes).
    length_source : {"reel", "measured"}
        Where the new plan's initial length (and spin) come from (see the module notes).
    initial_tension : float
        Designed tension at push-off, N.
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
    reel_lag: float = 0.0
    length_rate: str = "plan"
    length_source: str = "reel"
    initial_tension: float = math.nan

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


def identify_lag(lead: np.ndarray, speed: np.ndarray, previous: float) -> float:
    """Return the lag of a reel from its lead ``l_c - l`` (m) and speed ``l'`` (m/s).

    A first-order lag obeys ``l_c - l = tau l'``: ``tau`` is the least-squares slope
    over the samples faster than :data:`FIT_MIN_SPEED`. A fit whose relative residual
    exceeds :data:`FIT_TOLERANCE` (the reel is not behaving as a lag: at rest, right
    after a step, saturated, an ideal servo absorbing an offset) or whose slope lies
    outside ``[0, LAG_MAX]`` is refused and ``previous`` (s) kept.
    """
    sel = np.abs(speed) > FIT_MIN_SPEED
    if np.count_nonzero(sel) < 3:
        return previous
    a, v = lead[sel], speed[sel]
    tau = float(np.dot(a, v) / np.dot(v, v))
    norm = float(np.dot(a, a))
    if norm > 0.0:
        resid = math.sqrt(float(np.dot(a - tau * v, a - tau * v)) / norm)
        if resid > FIT_TOLERANCE:
            return previous
    return tau if 0.0 <= tau <= LAG_MAX else previous


def _plan_jerk(plan: Plan, t: float) -> float:
    """Return the third derivative of the pitch of ``plan`` at time ``t``, rad/s^3."""
    x = t - plan.t_start
    c = plan.coefficients
    return float(sum(i * (i - 1) * (i - 2) * c[i] * x ** (i - 3) for i in range(3, 8)))


def _plan_length_rate(plan: Plan, t: float, length: float, omega: float) -> float:
    """Return ``L' = L g`` with ``g`` of the length law of ``plan`` at time ``t``, m/s."""
    x = t - plan.t_start
    c = plan.coefficients
    th = sum(c[i] * x**i for i in range(8))
    w = sum(i * c[i] * x ** (i - 1) for i in range(1, 8))
    a = sum(i * (i - 1) * c[i] * x ** (i - 2) for i in range(2, 8))
    return -length * (3.0 * omega**2 * math.sin(2.0 * th) + 2.0 * a) / (4.0 * (omega + w))


def _programs(plan: Plan, t0: float, span: float, h: float, cfg: ReplanSettings,
              stiffness: float):
    """Return the node times (absolute) and the programs of ``plan`` over ``[t0, t0+span]``."""
    n = max(2, int(math.ceil(span / h - 1e-9))) + 1
    local = np.linspace(0.0, span, n) + (t0 - plan.t_start)
    prog = segment_programs(plan.coefficients, local, omega=cfg.omega,
                            initial_length=plan.initial_length,
                            initial_spin_rate=plan.initial_spin_rate,
                            reduced_mass=cfg.reduced_mass, axial_stiffness=stiffness)
    return t0 + (local - local[0]), prog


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
):
    """Fly a deployment under closed-loop re-planning, then the free phase.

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
        evaluated on each segment's samples with the segment's table.
    reel : bool
        True for a modelled reel (the states 6 and 7 are its paid-out length and speed,
        and ``outputs`` gives its ``tracking_error`` and ``reel_speed``); False for an
        ideal reel, which pays out the command itself.

    Returns
    -------
    Y : ndarray, shape (m, n)
    out : dict of str to ndarray, shape (m,)
        The ``outputs`` of every sample.
    nsteps, nfev, status, n_events : int
    t_first_event : float
    report : ClosedLoopReport
    """
    T_F = cfg.duration
    h = cfg.node_spacing
    times = cfg.replan_times
    sigma = np.asarray(cfg.noise, dtype=float)
    n_state = y0.size
    Y = np.full((t_eval.size, n_state), np.nan)
    pieces: list[tuple[slice, dict]] = []
    report = ClosedLoopReport()
    nsteps = nfev = n_events = 0
    status = 0
    t_first = math.nan
    params = params.copy()

    lag = cfg.reel_lag
    table = None
    y = y0.copy()
    plan = Plan(0.0, T_F, np.asarray(cfg.design_coefficients, dtype=float), float(y0[0]),
                float(y0[3]), cfg.final_spin_rate)
    cmd = None  # the command in force at the end of the last segment, m
    sum_te = sum_ee = 0.0
    T_plan = cfg.initial_tension  # planned tension at the next re-plan, N
    i_out = 0
    segments = []
    for k, t_k in enumerate(times):
        last = k == len(times) - 1
        t_next = T_F if last else min(float(times[k + 1]), T_F)
        if not last and T_F - t_next <= 0.0:
            t_next = T_F
        meas = y[[2, 3, 0, 1]] + sigma * noise[k]
        # The reel knows what it paid out; the load cell gives the tension.
        l_now = float(y[6]) if reel else (cfg.initial_reel_length if cmd is None else cmd)
        T_meas = max(params[P_EF] * (y[0] - l_now) / l_now, 0.0)
        strain = (float(meas[2]) - l_now) / l_now
        if strain > 0.0 and T_meas > 0.0:
            sum_te += T_meas * strain
            sum_ee += strain * strain
        stiffness = sum_te / sum_ee if sum_ee > 0.0 else cfg.axial_stiffness
        if cfg.length_source == "reel":
            # The slow length: what the reel paid out, stretched by the planned tension;
            # the slow spin: the measured angular momentum at that length.
            K = (cfg.omega + float(meas[1])) * float(meas[2]) ** 2
            meas[2] = l_now * (1.0 + T_plan / stiffness)
            meas[1] = K / float(meas[2]) ** 2 - cfg.omega
        if cfg.length_rate == "plan":

            meas[3] = _plan_length_rate(plan, float(t_k), float(meas[2]), cfg.omega)
        jerk = _plan_jerk(plan, t_k)
        try:
            new = replan(
                float(t_k), float(meas[0]), float(meas[1]), float(meas[2]), float(meas[3]),
                jerk, turns=cfg.turns, duration=T_F, omega=cfg.omega,
                final_spin_rate=cfg.final_spin_rate, final_length=cfg.final_length,
                hold=cfg.hold, gravity_left=cfg.gravity_total - float(cfg.gravity_at_replans[k]),
            )
        except (ValueError, np.linalg.LinAlgError):
            new = None
        span = t_next - t_k
        node_t = prog = None
        if new is not None and np.all(np.isfinite(new.coefficients)):
            node_t, prog = _programs(new, t_k, span, h, cfg, stiffness)
            speed = float(np.max(np.abs(prog["reel_speed"])))
            if not np.all(np.isfinite(prog["reel_length"])):
                prog = None
            elif speed > cfg.speed_limit:
                report.rejected += 1
                if report.rejected == 1:
                    report.first_rejected_time = float(t_k)
                report.max_rejected_speed = np.nanmax([report.max_rejected_speed, speed])
                prog = None
            else:
                plan = new
                report.replans += 1
                report.last_replan_time = float(t_k)
                report.max_plan_speed = max(report.max_plan_speed, speed)
        if prog is None:  # keep flying the plan in force
            node_t, prog = _programs(plan, t_k, span, h, cfg, stiffness)
        value, rate, accel = prog["reel_length"], prog["reel_speed"], prog["reel_accel"]
        # Lead the plan by the reel's lag, so that a lagging reel pays out the plan.
        value = value + lag * rate
        rate = rate + lag * accel
        accel = accel + lag * prog["reel_jerk"]
        if cmd is not None:
            report.max_command_jump = max(report.max_command_jump, abs(float(value[0]) - cmd))
        table, grid = build_table(node_t, [(value, rate, accel),
                                           (prog["tension"], prog["tension_rate"],
                                            prog["tension_accel"])])
        params[P_T_FIRST], params[P_H], params[P_NODES] = grid
        cmd = float(value[-1])
        T_plan = float(prog["tension"][-1])
        segments.append((float(t_k), t_next, table, params.copy()))
        # Integrate this segment.
        j = i_out
        while j < t_eval.size and t_eval[j] <= t_next:
            j += 1
        seg_t = t_eval[i_out:j]
        ends_on_sample = seg_t.size and seg_t[-1] == t_next
        te = seg_t if ends_on_sample else np.append(seg_t, t_next)
        Ys, ns, nf, status, ne, tf = integrate(rhs, monitor, float(t_k), y, te, params, table,
                                               rtol, atol, max_steps=max(0, max_steps - nsteps))
        nsteps += ns
        nfev += nf
        if ne and n_events == 0:
            t_first = tf
        n_events += ne
        Y[i_out:j] = Ys[:seg_t.size]
        seg_out = outputs(seg_t, Ys[:seg_t.size], params, table)
        pieces.append((slice(i_out, j), seg_out))
        if reel:
            lag = identify_lag(seg_out["tracking_error"], seg_out["reel_speed"], lag)
        i_out = j
        y = Ys[-1].copy()
        if status != 0 or t_next >= T_F:
            break
    report.final_spin_target = plan.final_spin_rate
    report.lag_estimate = lag
    report.stiffness_estimate = stiffness
    if status == 0 and i_out < t_eval.size:
        # The free phase: the last table holds its final value, the reel is stopped.
        _, _, table, seg_params = segments[-1]
        te = t_eval[i_out:]
        Ys, ns, nf, status, ne, tf = integrate(rhs, monitor, T_F, y, te, seg_params, table,
                                               rtol, atol, max_steps=max(0, max_steps - nsteps))
        nsteps += ns
        nfev += nf
        if ne and n_events == 0:
            t_first = tf
        n_events += ne
        Y[i_out:] = Ys
        pieces.append((slice(i_out, t_eval.size), outputs(te, Ys, seg_params, table)))
    out = {}
    for sl, arrays in pieces:
        for name, a in arrays.items():
            if name not in out:
                out[name] = np.full(t_eval.size, np.nan if a.dtype.kind == "f" else 0,
                                    dtype=a.dtype)
            out[name][sl] = a
    return Y, out, nsteps, nfev, status, n_events, t_first, report
