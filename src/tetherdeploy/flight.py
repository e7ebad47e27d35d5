"""Fly a prepared flight: the open or closed loop over the deployment and the free phase.

Part of the flight path behind :func:`tetherdeploy.simulation.simulate`.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

import dataclasses
import time as _time
from collections.abc import Mapping

import numpy as np

from tetherdeploy.core.clearance import clearance_series
from tetherdeploy.core.closed_loop import compile_kernel as compile_closed_loop
from tetherdeploy.core.closed_loop import fly_closed_loop
from tetherdeploy.core.integrate import compile_kernel, integrate
from tetherdeploy.core.models import elastic
from tetherdeploy.core.models.protocol import (
    SPHERICAL_UNITS,
    FlightSetup,
    Model,
    model_parameters,
)
from tetherdeploy.core.orbit_motion import mean_anomaly_at
from tetherdeploy.errors import ScenarioError
from tetherdeploy.flight_checks import (
    _check_errors_honoured,
    flight_orbit_problem,
    flown_orbit,
)
from tetherdeploy.flight_plan import FlightPlan
from tetherdeploy.hardware import Plant, build_plant
from tetherdeploy.laws import TENSION_LAWS
from tetherdeploy.progress import ProgressCallback, ProgressStage
from tetherdeploy.scenario import Scenario
from tetherdeploy.trajectory import (
    Trajectory,
    centre_drift,
)

__all__ = [
    "fly",
    "integrate_legs",
]


def _check_dispersed_orbit(plan: FlightPlan, plant: Plant) -> None:
    """Refuse a dispersed orbit that the flight cannot fly (as :func:`flight_orbit_problem`
    refuses the scenario's own), naming the error."""
    s = plan.scenario
    if plant.eccentricity == s.orbit.eccentricity:
        return
    flown = dataclasses.replace(s, orbit=flown_orbit(s, plant))
    problem = flight_orbit_problem(flown, plan.model, plan.mode)
    if problem is not None:
        raise ScenarioError(f"errors.eccentricity = {plant.errors['eccentricity']!r} is not "
                            f"allowed here: the orbit flown is elliptic, and {problem}")


def integrate_legs(spec: Model, y0, t_eval, T_F, params, table, rtol, atol, max_steps):
    """Integrate the deployment and the free phase as two legs, restarting at ``T_F``.

    The reel stops at ``T_F``: the command's rate and acceleration jump there, and a
    step straddling the jump would lose its order and smear the jump over the dense
    output. Restarting the integrator on the jump keeps both legs smooth.
    """
    dep = t_eval <= T_F
    Y, nsteps, nfev, status, n_events, t_first = integrate(
        spec.rhs, spec.monitor, 0.0, y0, t_eval[dep], params, table, rtol, atol,
        max_steps=max_steps,
    )
    # The legs go into one state-major block, returned as its (samples, states) view:
    # each state's samples are then contiguous, and the copies of the columns that every
    # caller takes are cheap (a strided copy of a (samples, states) array is not).
    m1 = Y.shape[0]
    block = np.empty((Y.shape[1], t_eval.size))
    block[:, :m1] = Y.T
    if dep.all() or status != 0:
        block[:, m1:] = np.nan
        return block.T, nsteps, nfev, status, n_events, t_first
    Y2, nsteps2, nfev2, status, n2, t2 = integrate(
        spec.rhs, spec.monitor, T_F, Y[-1], t_eval[~dep], params, table, rtol, atol,
        max_steps=max(0, max_steps - nsteps),
    )
    block[:, m1:] = Y2.T
    if n_events == 0:
        t_first = t2
    return block.T, nsteps + nsteps2, nfev + nfev2, status, n_events + n2, t_first


def _uses_reel(plan: FlightPlan, plant: Plant) -> bool:
    """True when the run needs the reel model (not ideal, or tension feedback on)."""
    caps = plan.model.capabilities
    if caps.reel_always:
        return True
    s = plan.scenario
    return caps.reel_model and not (
        s.reel.ideal and plant.reel_lag == 0.0 and s.control.tension_feedback == 0.0)


def _settings_in_force(plan: FlightPlan) -> list[str]:
    """Return ``key = value`` of the perturbations and reel/loop settings away from
    their defaults (what a run that cannot be flown most likely owes it to)."""
    base = Scenario.default().flat()
    flat = plan.scenario.flat()
    return [f"{k} = {flat[k]!r}" for k in flat
            if k.split(".")[0] in ("initial_errors", "reel", "control") and flat[k] != base[k]]


def _out_of_range(plan: FlightPlan, what: str) -> ScenarioError:
    keys = _settings_in_force(plan)
    named = ", ".join(keys[:3]) if keys else "the design"
    return ScenarioError(f"{named} is not allowed: {what}; expected settings the model can "
                         "fly with finite rates")


def _check_start(spec: Model, y0: np.ndarray, params: np.ndarray, table: np.ndarray,
                 plan: FlightPlan) -> None:
    """Refuse a push-off whose state or rates are not finite (an input out of range)."""
    dydt = np.empty_like(y0)
    with np.errstate(all="ignore"):
        try:
            spec.rhs(0.0, y0, params, table, dydt)
        except (ZeroDivisionError, OverflowError):
            dydt[:] = np.nan
    if not (np.all(np.isfinite(y0)) and np.all(np.isfinite(dydt))):
        raise _out_of_range(plan, "the push-off state or its rates are not finite")


def _integrate(plan, spec, y0, t, T_F, params, outputs, reel, noise_rng, on_time=None):
    """Fly the deployment and the free phase, open or closed loop (``on_time(t)``: the
    bead model's progress, s simulated, after each of its legs)."""
    noise = None
    if plan.mode == "closed":
        n = plan.replan.replan_times.size
        if any(plan.replan.noise):
            rng = np.random.default_rng(0) if noise_rng is None else noise_rng
            noise = rng.standard_normal((n, 4))
        else:
            noise = np.zeros((n, 4))
    own = spec.fly_closed if plan.mode == "closed" else spec.fly
    if own is not None:  # the model's own flight (the chain's legs between insertions)
        try:
            if plan.mode == "closed":
                return own(y0, t, params, plan.table, plan.replan, noise, reel=reel,
                           rtol=plan.rtol, atol=plan.atol, max_steps=plan.max_steps,
                           on_time=on_time)
            flown = own(y0, t, T_F, params, plan.table, plan.rtol, plan.atol,
                        plan.max_steps, on_time)
        except ValueError as exc:
            raise _out_of_range(plan, f"the {spec.name} model cannot fly it ({exc})") \
                from None
        return (*flown, None)
    if plan.mode == "open":
        Y, nsteps, nfev, status, n_events, t_first = integrate_legs(
            spec, y0, t, T_F, params, plan.table, plan.rtol, plan.atol, plan.max_steps)
        return (Y, outputs(t, Y, params, plan.table), nsteps, nfev, status, n_events,
                t_first, None)
    cfg = plan.replan
    rows = ((spec.output_row, spec.output_rows, spec.outputs_from_rows)
            if spec.output_row is not None else None)
    return fly_closed_loop(spec.rhs, spec.monitor, y0, t, params, cfg, noise, outputs,
                           reel=reel, rtol=plan.rtol, atol=plan.atol,
                           max_steps=plan.max_steps, rows=rows)


def fly(plan: FlightPlan, errors: Mapping[str, float] | None = None, *,
        noise_rng: np.random.Generator | None = None,
        progress: ProgressCallback | bool | None = None) -> Trajectory:
    """Fly one run of ``plan`` on the plant with the dispersed ``errors``.

    Parameters
    ----------
    plan : FlightPlan
        From :func:`prepare_flight`.
    errors : mapping, optional
        Dispersed errors, keys and units of :data:`tetherdeploy.hardware.ERROR_KEYS`.
    noise_rng : numpy.random.Generator, optional
        Source of the closed loop's measurement noise (default seed 0).
    progress : callable or bool, optional
        As for :func:`simulate`.

    Returns
    -------
    Trajectory
    """
    s = plan.scenario
    plant = build_plant(s, plan.design, errors, plan.direction)
    _check_errors_honoured(plan.model, plant, s.law.kind)
    _check_dispersed_orbit(plan, plant)
    reel = _uses_reel(plan, plant)
    base = model_parameters(s.orbit.rate, plant.reduced_mass, plant.axial_stiffness,
                            plan.damping, plan.grid, eccentricity=plant.eccentricity,
                            mean_anomaly=mean_anomaly_at(plant.eccentricity,
                                                         plant.true_anomaly))
    ic = plant.initial
    P = plan.design.programs
    r = s.reel
    start = "reel_length" if plan.compensated else "length"
    rate = "reel_speed" if plan.compensated else "length_rate"
    spec, params, y0 = plan.model.prepare(FlightSetup(
        base=base, table=plan.table, initial=ic,
        reel=dict(lag=plant.reel_lag, max_speed=r.max_speed, max_accel=r.max_accel,
                  dead_band=r.dead_band, tension_gain=s.control.tension_feedback)
        if reel else None,
        command_start=(float(P[start][0]), float(P[rate][0])),
        linear_density=plant.linear_density, segments=int(s.tether.segments),
        deployer_mass=plant.mass_lower, far_mass=plant.mass_upper,
        closed_loop=plan.mode == "closed",
        law=tuple(getattr(plan.design, "law_constants", ()))))
    outputs = spec.outputs_at
    T_F = s.deployment.duration
    t = plan.t_eval
    # From the start: compiling a model takes long on its first use.
    bar = ProgressStage(progress, f"simulate ({plan.model.name} model)", float(t[-1]), "s",
                        note="loading or compiling the model")
    if plan.mode == "open" or spec.fly_closed is not None:  # compile or load the kernel:
        # elapsed times the run only. For the state size the integrator will get (the
        # bead model's is its maximum, fixed for the run whatever the number of active
        # nodes); the bead chain's closed loop runs the integrator between re-plans.
        compile_kernel(spec.rhs, spec.monitor, n_states=y0.size)
    else:
        compile_closed_loop(spec.rhs, spec.monitor, n_states=y0.size,
                            output_row=spec.output_row, output_rows=spec.output_rows)
    _check_start(spec, y0, params, plan.table, plan)
    flight = (spec, params.copy(), plan.table)  # what the invariants read (a loop may
    # overwrite the grid entries of params between its intervals)
    bar.report(note="")
    on_time = None if bar.callback is None else (lambda t_now: bar.report(float(t_now)))
    begin = _time.perf_counter()
    with np.errstate(all="ignore"):
        try:
            flown = _integrate(plan, spec, y0, t, T_F, params, outputs, reel, noise_rng,
                               on_time)
        except (ZeroDivisionError, OverflowError) as exc:
            raise _out_of_range(plan, f"the integration failed ({exc})") from None
        Y, out, nsteps, nfev, status, n_events, t_first, report = flown
        elapsed = _time.perf_counter() - begin
        # The open loop's integrate_legs returns a fresh state-major block: each state
        # is a contiguous row of it, kept as is (disjoint rows, no other owner) instead
        # of copied (700 kB less to write on the baseline).
        rows = Y.T
        own = plan.mode == "open" and spec.fly is None and rows.flags.c_contiguous
        columns = {n: rows[i] if own else Y[:, i].copy()
                   for i, n in enumerate(spec.state_names)}
        if spec.spherical is elastic.spherical:  # its view is its first six states
            variables = {n: columns[n] for n in SPHERICAL_UNITS}
        else:
            variables = spec.spherical(t, Y, params, plan.table, pitch0=ic.pitch)

        variables.update(out)
        variables["clearance"] = clearance_series(
            t, variables["length"], variables["pitch"], variables["roll"],
            plant.separation_velocity, s.orbit.rate, plant.mass_lower, plant.mass_upper,
            centre=None if plant.eccentricity == 0.0 else centre_drift(
                t, plant.separation_velocity, flown_orbit(s, plant)))
    bar.report(float(t[-1]))
    notes = []
    if plan.cable_mass_ignored:
        notes.append(f"the cable's mass (tether.linear_density = "
                     f"{s.tether.linear_density:g} kg/m) is ignored: model = "
                     f"{plan.model.name!r} flies a massless cable (--ignore-cable-mass)")
    if plan.target is not None:
        notes.append(
            f"flown: the massless law (designed as if tether.linear_density were 0, final "
            f"length {float(plan.design.scalars['final_length']):.6f} m) on this cable of "
            f"{s.tether.linear_density:g} kg/m (law = 'massless'); judged against the law "
            f"of this cable (final length "
            f"{float(plan.target.scalars['final_length']):.6f} m) and "
            f"deployment.final_spin_rate = {s.deployment.final_spin_rate:g} rad/s")
    if s.law.kind in TENSION_LAWS:
        notes.append(f"flown: law.kind = {s.law.kind!r}, the cable paying out under the "
                     "law's tension, not the paper's law: the pitch is free "
                     f"(pitch_error_at_end is its miss of the paper's {s.deployment.turns:g}"
                     " turns)")
    elif s.law.kind != "paper":
        notes.append(f"flown: law.kind = {s.law.kind!r}, a length program from L0 to the "
                     "paper's final length in T_F, not the paper's law: the pitch is free "
                     f"(pitch_error_at_end is its miss of the paper's {s.deployment.turns:g}"
                     " turns)")
    if plan.compensated is False:
        notes.append("the reel paid out l = L (uncompensated): the cable stretch of the "
                     "design's tension was not paid out in advance")
    return Trajectory(
        scenario=s, design=plan.design, model=plan.model.name, compensated=plan.compensated,
        damping=plan.damping, time=t,
        states=columns,
        state_units=dict(zip(spec.state_names, spec.state_units, strict=True)),
        variables=variables, nsteps=int(nsteps), nfev=int(nfev), status=int(status),
        slack_events=int(n_events), first_slack_time=float(t_first), rtol=plan.rtol,
        atol=plan.atol, separation_direction=plan.direction, elapsed=elapsed, notes=notes,
        mode=plan.mode, flown_model=spec.name, reel_model=reel, plant=plant, report=report,
        design_length=plan.design_length, law=plan.law, target_design=plan.target,
        flight=flight,
    )
