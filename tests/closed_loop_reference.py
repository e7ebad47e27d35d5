"""The closed loop as it was flown before it was compiled: the test oracle.

The loop of :func:`tetherdeploy.core.closed_loop.fly_closed_loop`, segment by segment in
Python (re-plan by NumPy, segment programs and integration in compiled pieces), as it
stood before the whole loop moved into one compiled function. Tests assert that the
compiled loop reproduces it; nothing in the package uses it.
"""

from __future__ import annotations

import math

import numpy as np

from tetherdeploy.core.closed_loop import (
    FIT_MIN_SPEED,
    FIT_TOLERANCE,
    LAG_MAX,
    ClosedLoopReport,
    ReplanSettings,
)
from tetherdeploy.core.deployment_law import segment_programs
from tetherdeploy.core.integrate import integrate
from tetherdeploy.core.models.protocol import P_EF, P_H, P_NODES, P_T_FIRST
from tetherdeploy.core.models.reel_table import build_table
from tetherdeploy.core.pitch_program import _condition_matrix
from tetherdeploy.core.replan import Plan

_A = _condition_matrix()


def _solve(start, end, tau):
    """``pitch_program.solve_coefficients`` for one plan, powers by repeated products.

    NumPy's vectorised ``power`` differs from libm's ``pow``, and both from repeated
    products, in the last bit for some arguments; the compiled loop multiplies, and so
    does this oracle, so that both solve the same system to the bit.
    """
    powers = [1.0]
    for _ in range(7):
        powers.append(powers[-1] * tau)
    scale = powers[:4] * 2
    b = np.array([[v * f] for v, f in zip((*start, *end), scale, strict=True)])
    a = np.linalg.solve(_A, b)[:, 0]
    return a / np.array(powers)


def replan(t_now, theta, spin, L, L_rate, jerk, *, turns, duration, omega, final_spin_rate,
           final_length, hold, gravity_left=0.0):
    """The re-plan of ``tetherdeploy.core.replan.replan``, in Python."""
    tau = duration - t_now
    if hold == "length":
        r = L * math.exp(-gravity_left) / final_length
        wF = (omega + spin) * (r * r) - omega
    elif hold == "spin":
        wF = final_spin_rate
    else:
        raise ValueError(f"hold = {hold!r}: expected 'length' or 'spin'")
    accel = -2.0 * (omega + spin) * L_rate / L - 1.5 * (omega * omega) * math.sin(2.0 * theta)
    start = (theta, spin, accel, jerk)
    end = (2.0 * math.pi * turns, wF, 0.0, -3.0 * (omega * omega) * wF)
    c = _solve(start, end, tau)
    return Plan(t_now, tau, np.asarray(c, dtype=float), L, spin, wF)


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
    p = [1.0]
    for _ in range(7):
        p.append(p[-1] * x)  # powers by repeated products, as the compiled loop
    return float(sum(i * (i - 1) * (i - 2) * c[i] * p[i - 3] for i in range(3, 8)))


def _plan_length_rate(plan: Plan, t: float, length: float, omega: float) -> float:
    """Return ``L' = L g`` with ``g`` of the length law of ``plan`` at time ``t``, m/s."""
    x = t - plan.t_start
    c = plan.coefficients
    p = [1.0]
    for _ in range(7):
        p.append(p[-1] * x)
    th = sum(c[i] * p[i] for i in range(8))
    w = sum(i * c[i] * p[i - 1] for i in range(1, 8))
    a = sum(i * (i - 1) * c[i] * p[i - 2] for i in range(2, 8))
    return -length * (3.0 * (omega * omega) * math.sin(2.0 * th) + 2.0 * a) / (
        4.0 * (omega + w))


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
    rows=None,
):
    """Fly a deployment under closed-loop re-planning, then the free phase.

    ``rows`` (the model's compiled outputs, which the compiled loop evaluates in its
    kernel) is not used: the outputs come from ``outputs``, segment by segment.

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
            K = (cfg.omega + float(meas[1])) * (float(meas[2]) * float(meas[2]))
            meas[2] = l_now * (1.0 + T_plan / stiffness)
            meas[1] = K / (float(meas[2]) * float(meas[2])) - cfg.omega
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


def plan_programs(plan: Plan, s: np.ndarray, *, omega: float, reduced_mass: float,
                  axial_stiffness: float) -> dict:
    """Return the programs of a plan at local times ``s`` (from 0, increasing), SI units.

    The plan's law by the readable NumPy law of ``tests/reference_law.py`` (the keys of
    its ``law_arrays``): what a plan flies, computed independently of the compiled law.
    """
    from reference_law import gravity_integral_table, law_arrays

    from tetherdeploy.core.deployment_law import LawParameters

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
