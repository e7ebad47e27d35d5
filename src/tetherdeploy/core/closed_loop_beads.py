"""Closed-loop re-planning of the bead chain (a cable with mass), in Python between legs.

The compiled loop of :mod:`tetherdeploy.core.closed_loop` flies each re-planning interval
in one compiled call and re-plans with the massless law; the chain needs node insertions
between legs (Python, :func:`tetherdeploy.core.models.beads.integrate_span`) and the law
of a cable with mass. Here the same loop runs in Python, re-planning at the same instants
``t_k = k / rate`` with the same settings (:class:`ReplanSettings`) and report
(:class:`ClosedLoopReport`); what differs for a cable with mass (docs/method.md,
"Closed loop on a cable with mass"):

* **Measurement.** The line between the end bodies (slot 0, the deployer, and the far
  body): its length, length rate, pitch (unwrapped next to the plan's) and spin rate,
  plus the noise of ``cfg.noise``; the paid-out length from the reel's state (or the
  command, ideal reel); the load cell is the deployer segment's tension.
* **Re-plan law.** The massive law started at ``t_k``
  (:func:`tetherdeploy.core.deployment_law.segment_law_cable`): the masses keep the
  push-off bookkeeping (``m1 = m - rho (l - l(0))``, ``M = 2 m + rho l(0)``), and the law
  starts from the re-planned state with its own slow paid-out length, so a plan made
  on the design's own trajectory is the design (within 2e-13 m, ``tests``).
* **Final length.** ``hold = "length"``: the angular momentum ``L^2 J(l) (omega + theta')``
  reaches ``L_F`` with the design's final paid-out length ``l_F``, so ``wF*`` is the
  massless formula with ``L_F sqrt(J(l_F) / J(l_k))`` in place of ``L_F``.
* **Slow length and spin** (``length_source = "reel"``): ``L = l (1 + Tbar / EF_hat)``
  with the plan's *mean* tension over the cable ``Tbar`` (the stretch of a cable with
  mass), and the spin from the measured momentum at that length (``J(l)`` is the same
  on both sides and cancels).
* **Stiffness.** The least squares of ``Tbar = EF strain`` with the mean tension
  estimated from the load cell by the plan's ratio ``Tbar / T_deployer``.
* **Length rate** (``length_rate = "measured"``): fed to the pitch equation of the
  massive law, ``theta'' = -2 (omega + theta') I'/(2 I) - 3/2 omega^2 sin 2 theta`` with
  ``I'/(2 I) = L'/L + J_l l' / (2 J)``.

Everything else (the lag lead and its identification, the speed limit and refused plans,
the re-planning stop, the free phase on the last table) is the compiled loop's.
"""

from __future__ import annotations

import math

import numpy as np

from tetherdeploy.core.closed_loop import (
    _WQ,
    _XQ,
    ClosedLoopReport,
    ReplanSettings,
    _plan_jerk,
    _plan_length_rate,
    identify_lag,
)
from tetherdeploy.core.deployment_law import inertia_factor, segment_law_cable
from tetherdeploy.core.models import beads
from tetherdeploy.core.models.protocol import P_H, P_NODES, P_T_FIRST
from tetherdeploy.core.models.reel_table import fill_program, programs_at
from tetherdeploy.core.replan import replan_coefficients

__all__ = ["fly_closed_loop_beads", "inertia_factor"]


def _pitch(c, x):
    return float(np.polynomial.polynomial.polyval(x, c))


def _line(y, n_max):
    """Length, rate, pitch (in (-pi, pi]) and spin rate of the line between the end bodies."""
    r = y[3 * (n_max - 1):3 * n_max] - y[0:3]
    v = y[3 * n_max + 3 * (n_max - 1):6 * n_max] - y[3 * n_max:3 * n_max + 3]
    L = math.sqrt(float(r @ r))
    rho2 = r[0] * r[0] + r[1] * r[1]
    return (L, float(r @ v) / L, math.atan2(r[1], r[0]),
            float(r[0] * v[1] - r[1] * v[0]) / rho2)


def fly_closed_loop_beads(y0, t_eval, params, table0, cfg: ReplanSettings, noise, *,
                          reel: bool, rtol: float, atol: float,
                          max_steps: int = 10_000_000, on_time=None):
    """Fly the bead chain under closed-loop re-planning, then the free phase.

    Parameters
    ----------
    y0 : ndarray
        The chain at push-off (:func:`tetherdeploy.core.models.beads.initial_state`).
    t_eval : ndarray
        Output times, s, from 0, with ``T_F`` among them.
    params : ndarray
        The chain's parameters with the mesh set (:data:`beads.P_MESH_DS`,
        :data:`beads.P_MESH_L0`); the grid entries are set per interval.
    table0 : ndarray
        The design's table (the command at push-off, for the measurement at ``t = 0``).
    cfg : ReplanSettings
        With ``linear_density``, ``end_mass`` and ``final_reel_length`` set.
    noise : ndarray, shape (n_replans, 4)
        Standard normal draws, scaled here by ``cfg.noise``.
    reel : bool
        The chain carries the reel servo's states.
    on_time : callable, optional
        ``on_time(t)`` gets the time reached, s, as the run goes (a progress report).

    Returns
    -------
    ``(Y, out, nsteps, nfev, status, n_events, t_first, report)`` as
    :func:`tetherdeploy.core.closed_loop.fly_closed_loop`; ``out`` holds
    :func:`beads.flight_outputs` of every sample.
    """
    if cfg.hold not in ("length", "spin"):
        raise ValueError(f"hold = {cfg.hold!r}: expected 'length' or 'spin'")
    times = np.asarray(cfg.replan_times, dtype=float)
    noise = np.asarray(cfg.noise, dtype=float) * np.asarray(noise, dtype=float)[:times.size]
    t_eval = np.asarray(t_eval, dtype=float)
    T_F, omega, h = cfg.duration, cfg.omega, cfg.node_spacing
    m, rho, EF0 = cfg.end_mass, cfg.linear_density, cfg.axial_stiffness
    l_push = cfg.initial_reel_length

    def J(l):
        return inertia_factor(l, end_mass=m, linear_density=rho, initial_paid_out=l_push)

    J_final = J(cfg.final_reel_length)[0]
    n_max = int(params[beads.P_SEGMENTS]) + 1
    Y = np.full((t_eval.size, y0.size), np.nan)
    active = np.zeros(t_eval.size, dtype=int)
    p = np.array(params, dtype=float)
    ds, _, k0 = beads._mesh_py(p, table0)
    if not p[beads.P_ACTIVE]:
        p[beads.P_ACTIVE] = k0 + 2
    y = np.asarray(y0, dtype=float).copy()
    rep = ClosedLoopReport(first_rejected_time=math.nan, max_rejected_speed=math.nan,
                           last_replan_time=math.nan)
    L_line, _, _, w_line = _line(y, n_max)
    # the plan in force: (coefficients, start, L0, w0, EF) -- the design's until a re-plan
    plan = (np.asarray(cfg.design_coefficients, dtype=float), 0.0, L_line, w_line, EF0)
    plan_wF = cfg.final_spin_rate
    lag = cfg.reel_lag
    table, seg_params = np.ascontiguousarray(table0), p.copy()
    cmd = None
    T_dep_plan, T_bar_plan = cfg.initial_tension, cfg.initial_mean_tension
    sum_te = sum_ee = 0.0
    stiffness = EF0
    nsteps = nfev = n_events = status = 0
    t_first = math.nan
    pieces = []  # (sample indices, params, table) of each interval, for the outputs

    def law(c, t0, L0, w0, EF, local):
        out = np.empty((10, local.size))
        segment_law_cable(np.ascontiguousarray(c), np.ascontiguousarray(local), omega, L0,
                          w0, m, rho, EF, l_push, _XQ, _WQ, out)
        return out

    def fly_span(y, p, table, a, b):
        """:func:`beads.integrate_span` from ``a`` to ``b`` (s) on the steps left; the
        run's step, evaluation and event counts taken up."""
        nonlocal nsteps, nfev, n_events, t_first
        sel, leg = beads.integrate_span(y, p, table, a, b, t_eval, Y, active, rtol, atol,
                                        max(0, max_steps - nsteps), on_time)
        y_end, p_end, ns, nf, st, ne, tf = leg
        nsteps += ns
        nfev += nf
        if ne and math.isnan(t_first):
            t_first = tf
        n_events += ne
        return sel, y_end, p_end, st

    for k, t_k in enumerate(times):
        t_next = T_F if k == times.size - 1 else min(float(times[k + 1]), T_F)
        span = t_next - t_k
        nn = max(2, int(math.ceil(span / h - 1e-9))) + 1
        n = int(p[beads.P_ACTIVE])
        # The measurement (at the end of the interval flown, on its table).
        L_m, Ld_m, th_raw, sp_m = _line(y, n_max)
        th_plan = _pitch(plan[0], t_k - plan[1])
        th_m = th_raw + 2.0 * math.pi * round((th_plan - th_raw) / (2.0 * math.pi))
        th_m += noise[k, 0]
        sp_m += noise[k, 1]
        L_m += noise[k, 2]
        Ld_m += noise[k, 3]
        paid = beads.pay_out(t_k, y, seg_params, table, n)
        if reel:
            l_now = float(paid[0, 0])
        else:
            l_now = cmd if cmd is not None else l_push
        l_rate = float(paid[1, 0])
        T_meas = float(beads._deployer_tension(np.array([t_k]), y[None, :], seg_params,
                                               table, np.array([n]))[0])
        strain = (L_m - l_now) / l_now
        T_bar_meas = T_meas * (T_bar_plan / T_dep_plan) if T_dep_plan > 0.0 else 0.0
        if strain > 0.0 and T_bar_meas > 0.0:
            sum_te += T_bar_meas * strain
            sum_ee += strain * strain
        stiffness = sum_te / sum_ee if sum_ee > 0.0 else EF0
        Jk, dJk = J(l_now)
        if cfg.length_source == "reel":
            K = (omega + sp_m) * L_m * L_m
            L_m = l_now * (1.0 + T_bar_plan / stiffness)
            sp_m = K / (L_m * L_m) - omega
        if cfg.length_rate == "plan":
            Ld_eff = float(_plan_length_rate(plan[0], t_k - plan[1], L_m, omega))
        else:  # the pitch equation of the massive law takes L I'/(2 I)
            Ld_eff = Ld_m + L_m * dJk / (2.0 * Jk) * l_rate
        jerk = float(_plan_jerk(plan[0], t_k - plan[1]))
        new_c = np.empty(8)
        final_length = cfg.final_length * math.sqrt(J_final / Jk)
        wF_new = float(replan_coefficients(
            float(t_k), th_m, sp_m, L_m, Ld_eff, jerk, cfg.turns, T_F, omega,
            cfg.final_spin_rate, final_length, cfg.hold == "length",
            cfg.gravity_total - float(cfg.gravity_at_replans[k]), new_c))
        local = np.linspace(0.0, span, nn)
        prog = None
        if np.all(np.isfinite(new_c)):
            trial = law(new_c, t_k, L_m, sp_m, stiffness, local)
            speed = float(np.max(np.abs(trial[1])))
            if not np.all(np.isfinite(trial[0])):
                pass
            elif speed > cfg.speed_limit:
                rep.rejected += 1
                if rep.rejected == 1:
                    rep.first_rejected_time = float(t_k)
                if not speed <= rep.max_rejected_speed:
                    rep.max_rejected_speed = speed
            else:
                prog = trial
                plan = (new_c, float(t_k), L_m, sp_m, stiffness)
                plan_wF = wF_new
                rep.replans += 1
                rep.last_replan_time = float(t_k)
                rep.max_plan_speed = max(rep.max_plan_speed, speed)
        if prog is None:  # keep flying the plan in force
            prog = law(plan[0], plan[1], plan[2], plan[3], plan[4], local + (t_k - plan[1]))
        # Lead the plan by the reel's lag, so that a lagging reel pays out the plan.
        value = prog[0] + lag * prog[1]
        rate = prog[1] + lag * prog[2]
        accel = prog[2] + lag * prog[3]
        if cmd is not None:
            rep.max_command_jump = max(rep.max_command_jump, abs(float(value[0]) - cmd))
        h_tab = span / (nn - 1)
        table = np.zeros((nn, 12))
        fill_program(table, 0, value, rate, accel, h_tab)
        fill_program(table, 6, np.ascontiguousarray(prog[4]), np.ascontiguousarray(prog[5]),
                     np.ascontiguousarray(prog[6]), h_tab)
        p[P_T_FIRST], p[P_H], p[P_NODES] = t_k, h_tab, float(nn)
        seg_params = p.copy()
        cmd = float(value[-1])
        T_dep_plan, T_bar_plan = float(prog[4, -1]), float(prog[8, -1])
        sel, y_end, p_end, status = fly_span(y, p, table, float(t_k), t_next)
        pieces.append((sel, seg_params, table))
        if reel and sel.size:  # the reel's lead over the interval: its lag
            ts, Ys = t_eval[sel], Y[sel]
            lead = programs_at(table, seg_params[[P_T_FIRST, P_H, P_NODES]], 0, ts)[0] \
                - Ys[:, 6 * n_max]
            speed_s = beads.pay_out(ts, Ys, seg_params, table, active[sel])[1]
            lag = identify_lag(lead, speed_s, lag)
        if status != 0:
            break
        y, p = y_end, p_end
        if t_next >= T_F:
            break
    if status == 0 and t_eval[-1] > T_F:  # the free phase, on the last table
        sel, _, _, status = fly_span(y, p, table, T_F, float(t_eval[-1]))
        pieces.append((sel, p.copy(), table))
    rep.final_spin_target = plan_wF
    rep.lag_estimate = lag
    rep.stiffness_estimate = stiffness
    out = _outputs(t_eval, Y, active, pieces)
    return Y, out, int(nsteps), int(nfev), int(status), int(n_events), t_first, rep


def _outputs(t_eval, Y, active, pieces) -> dict:
    """:func:`beads.flight_outputs` of each interval's samples with its table; NaN where
    nothing was flown."""
    out: dict = {}
    for sel, p, table in pieces:
        if not sel.size:
            continue
        o = beads.flight_outputs(t_eval[sel], Y[sel], p, table, active[sel])
        for name, a in o.items():
            if name not in out:
                out[name] = np.full(t_eval.size, np.nan if a.dtype.kind == "f" else 0,
                                    dtype=a.dtype)
            out[name][sel] = a
    return out
