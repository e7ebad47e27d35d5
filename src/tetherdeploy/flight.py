"""fly(scenario, errors) -> Flight: one deployment of real hardware under the nominal law.

:func:`simulate` flies the design with the nominal cable, equal end masses and an ideal
reel. Here the plant may differ from what the law was designed for, as it does in the
Monte Carlo runs: a push-off with errors (spin rate, pitch, roll, roll rate, length
rate, separation speed and direction), a cable whose stiffness is off, end bodies of
unequal mass (the reduced mass ``m1 m2 / (m1 + m2)`` enters the dynamics, the masses
place the bodies for the clearance), and the reel of ``[reel]`` between the command
and the cable (:mod:`tetherdeploy.core.models.elastic_reel`). The reel command is the
nominal design's, made once and shared by every run (:func:`prepare`): only the plant
changes from run to run.

``control.mode = "closed"`` re-plans from the measured state at ``control.replan_rate``
(:mod:`tetherdeploy.core.closed_loop`); ``control.tension_feedback`` adds the tension
error to the reel rate in either mode.

The summary uses the keys of ``simulate --json`` (same definitions, same samples), so a
run without errors reproduces :func:`simulate` exactly, plus what the reel and the
re-planning did (:data:`FLIGHT_SUMMARY_UNITS`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tetherdeploy.core.clearance import clearance_series
from tetherdeploy.core.closed_loop import ClosedLoopReport, ReplanSettings, fly_closed_loop
from tetherdeploy.core.closed_loop import replan_times as _replan_times
from tetherdeploy.core.integrate import STATUS_MESSAGES
from tetherdeploy.core.models import elastic, elastic_reel
from tetherdeploy.core.models.centre_of_mass import body_positions, cw_position, segment_distance
from tetherdeploy.core.models.protocol import (
    P_H,
    P_NODES,
    P_T_FIRST,
    InitialConditions,
    model_parameters,
    reduced_mass,
)
from tetherdeploy.core.models.reel_table import build_table, programs_at
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import Design
from tetherdeploy.feedforward import design as _design
from tetherdeploy.run_metrics import (
    LENGTH_TOLERANCE,
    RUN_NUMBER_UNITS,
    argmax_time,
    run_numbers,
    slack_sentence,
)
from tetherdeploy.scenario import Scenario
from tetherdeploy.simulation import check_t_end, integrate_legs, sample_times

__all__ = [
    "ERROR_KEYS",
    "FLIGHT_SUMMARY_UNITS",
    "REPLAN_STOP",
    "Flight",
    "FlightSetup",
    "Plant",
    "deploy",
    "fly",
    "plant",
    "prepare",
]

#: Default time before ``T_F`` after which no new plan is made, s. Measured on 40
#: reference-set runs with tension feedback 1e-3 (m/s)/N (99th percentiles): stopping
#: 0.3 s before the end aligns the tether to 3e-4 rad but leaves 1.4 mm of final length
#: error and 0.8 mm of axial oscillation (the last plans' corrections shake the cable);
#: 1 s gives 4e-3 rad, 0.04 mm and 0.014 mm; 2 s about the same as 1 s.
REPLAN_STOP = 1.0

#: The dispersed quantities (the ``[uncertainty]`` keys) and their units.
ERROR_KEYS = {
    "spin_rate": "1",
    "pitch": "rad",
    "roll": "rad",
    "roll_rate": "rad/s",
    "length_rate": "m/s",
    "separation_speed": "1",
    "separation_direction": "rad",
    "stiffness": "1",
    "mass_mismatch": "1",
    "reel_lag": "s",
}

#: Per-run summary: the keys of ``simulate --json`` and what the reel and re-planning did.
FLIGHT_SUMMARY_UNITS = {
    **RUN_NUMBER_UNITS,
    "reel_tracking_error": "m",
    "reel_tracking_error_time": "s",
    "max_reel_speed": "m/s",
    "reel_speed_saturated": "1",
    "reel_accel_saturated": "1",
    "replans": "1",
    "replans_rejected": "1",
    "first_rejected_time": "s",
    "final_spin_target": "rad/s",
    "nsteps": "1",
    "status": "1",
}


@dataclass(frozen=True)
class Plant:
    """The hardware and push-off of one run (SI units).

    Attributes
    ----------
    initial : InitialConditions
        State at push-off.
    axial_stiffness : float
        True ``EF`` of the cable, N.
    mass_lower, mass_upper : float
        End masses, kg (the lower body is the first, at ``-r`` from the upper one).
    reel_lag : float
        Time constant of the reel's first-order lag, s.
    separation_velocity : tuple of 3 floats
        Velocity of the centre of mass relative to the spacecraft at push-off, m/s
        (orbital frame: x local vertical, y along the velocity, z orbit normal).
    """

    initial: InitialConditions
    axial_stiffness: float
    mass_lower: float
    mass_upper: float
    reel_lag: float
    separation_velocity: tuple

    @property
    def reduced_mass(self) -> float:
        """``m1 m2 / (m1 + m2)``, kg."""
        return reduced_mass(self.mass_lower, self.mass_upper)


def plant(scenario: Scenario, errors: Mapping[str, float] | None = None,
          design: Design | None = None) -> Plant:
    """Return the plant of ``scenario`` with the dispersed ``errors`` applied.

    Parameters
    ----------
    scenario : Scenario
        Its ``[initial_errors]`` and ``[reel]`` apply; ``errors`` come on top.
    errors : mapping, optional
        Values of the keys of :data:`ERROR_KEYS` (missing ones are 0): ``spin_rate``
        relative error of ``w0``; ``pitch``, ``roll`` rad; ``roll_rate`` rad/s;
        ``length_rate`` m/s; ``separation_speed`` relative error of ``v0``;
        ``separation_direction`` rad, the push direction turned from the orbit normal
        towards the local vertical (about the along-track axis); ``stiffness`` relative
        error of ``EF``; ``mass_mismatch`` ``(m1 - m2) / m`` at constant total mass;
        ``reel_lag`` s, added to ``reel.lag``.
    design : Design, optional
        The nominal design (its initial length and spin); designed here by default.

    Raises
    ------
    ScenarioError
        For an unknown key or a value that makes the plant impossible.
    """
    e = {k: 0.0 for k in ERROR_KEYS}
    for key, value in (errors or {}).items():
        if key not in ERROR_KEYS:
            raise ScenarioError(f"error {key!r} is not allowed: expected one of "
                                + ", ".join(ERROR_KEYS))
        e[key] = float(value)
        if not math.isfinite(e[key]):
            raise ScenarioError(f"error {key} = {value!r} is not allowed: expected a finite "
                                f"number ({ERROR_KEYS[key]})")
    d = design if design is not None else _design(scenario)
    P = d.programs
    ie = scenario.initial_errors
    dep = scenario.deployment
    ic = InitialConditions(
        length=float(P["length"][0]),
        length_rate=float(P["length_rate"][0]) + ie.length_rate + e["length_rate"],
        pitch=float(P["pitch"][0]) + ie.pitch + e["pitch"],
        spin_rate=float(P["spin_rate"][0]) + ie.spin_rate + e["spin_rate"] * dep.initial_spin_rate,
        roll=ie.roll + e["roll"],
        roll_rate=ie.roll_rate + e["roll_rate"],
    )
    m = scenario.tether.end_mass
    m1, m2 = m * (1.0 + 0.5 * e["mass_mismatch"]), m * (1.0 - 0.5 * e["mass_mismatch"])
    EF = scenario.tether.axial_stiffness * (1.0 + e["stiffness"])
    if not (m1 > 0 and m2 > 0):
        raise ScenarioError(f"mass_mismatch = {e['mass_mismatch']!r} is not allowed: "
                            "expected a value in (-2, 2) (both masses positive)")
    if not EF > 0:
        raise ScenarioError(f"stiffness = {e['stiffness']!r} is not allowed: expected a "
                            "relative error > -1 (a positive stiffness)")
    speed = dep.separation_speed * (1.0 + e["separation_speed"])
    a = e["separation_direction"]
    velocity = (speed * math.sin(a), 0.0, speed * math.cos(a))
    lag = scenario.reel.lag + abs(e["reel_lag"])
    return Plant(ic, EF, m1, m2, lag, velocity)


@dataclass(frozen=True)
class FlightSetup:
    """What every run of a scenario shares: the design, its reel command, the samples.

    Build it with :func:`prepare`. Attributes are SI: ``t_eval`` s, ``table`` the
    tabulated reel command (program 0, m) and planned tension (program 1, N) with grid
    ``grid``, ``design_length`` the designed length at ``t_eval`` (m, NaN after ``T_F``).
    """

    scenario: Scenario
    design: Design
    t_eval: np.ndarray
    table: np.ndarray
    grid: np.ndarray
    design_length: np.ndarray
    replan: ReplanSettings
    rtol: float
    atol: float
    damping: float
    max_steps: int

    @property
    def i_end(self) -> int:
        """Index of the sample at ``T_F``."""
        return int(np.searchsorted(self.t_eval, self.scenario.deployment.duration))


def prepare(
    scenario: Scenario,
    *,
    design: Design | None = None,
    t_end: float | None = None,
    samples: int | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    damping: float = 0.0,
    replan_stop: float = REPLAN_STOP,
    length_rate: str = "plan",
    length_source: str = "reel",
    max_steps: int = 10_000_000,
) -> FlightSetup:
    """Design ``scenario`` and tabulate what every run of it shares.

    Parameters
    ----------
    scenario : Scenario
    design : Design, optional
        A design of this scenario to reuse.
    t_end : float, optional
        End of each run, s, at least ``T_F`` (default ``2 T_F``).
    samples : int, optional
        Output samples over ``[0, t_end]`` (default that of :func:`simulate`).
    rtol, atol : float
        Integrator tolerances.
    damping : float
        Viscous damping of the cable stretch rate, N s/m.
    replan_stop : float
        No re-planning in the last ``replan_stop`` seconds of the deployment (see
        :mod:`tetherdeploy.core.closed_loop`).
    length_rate : {"plan", "measured"}
        Initial length rate of a re-plan: the plan in force's (default) or the measured
        one (pumps the cable's axial oscillation; see the closed-loop notes).
    length_source : {"reel", "measured"}
        Initial length of a re-plan: the paid-out length stretched by the planned tension
        (default) or the measured one (carries the axial oscillation).
    max_steps : int
        Integrator step budget per run.

    Raises
    ------
    ScenarioError
        For a bad ``t_end``, ``samples``, tolerance, damping or ``replan_stop``.
    SingularLawError
        When the law of the scenario is singular.
    """
    T_F = scenario.deployment.duration
    t_end = check_t_end(t_end, scenario)
    for name, value, zero in (("rtol", rtol, False), ("atol", atol, False),
                              ("damping", damping, True), ("replan_stop", replan_stop, True)):
        ok = isinstance(value, (int, float)) and math.isfinite(value) and (
            value >= 0 if zero else value > 0)
        if not ok:
            raise ScenarioError(f"{name} = {value!r} is not allowed: expected a finite "
                                f"number {'>= 0' if zero else '> 0'}")
    if length_rate not in ("plan", "measured"):
        raise ScenarioError(f"length_rate = {length_rate!r} is not allowed: expected 'plan' "
                            "or 'measured'")
    if length_source not in ("reel", "measured"):
        raise ScenarioError(f"length_source = {length_source!r} is not allowed: expected "
                            "'reel' or 'measured'")
    if replan_stop >= T_F:
        raise ScenarioError(f"replan_stop = {replan_stop!r} is not allowed: expected a time "
                            f"below deployment.duration = {T_F:g} s")
    d = design if design is not None else _design(scenario)
    if design is not None and any(getattr(d.scenario, sec) != getattr(scenario, sec)
                                  for sec in ("tether", "orbit", "deployment")):
        raise ScenarioError("design is not allowed: it was made for another scenario (its "
                            "tether, orbit or deployment differ)")
    P = d.programs
    tension_accel = np.gradient(P["tension_rate"], d.t)
    table, grid = build_table(d.t, [(P["reel_length"], P["reel_speed"], P["reel_accel"]),
                                    (P["tension"], P["tension_rate"], tension_accel)])
    t_eval = sample_times(scenario, d, t_end, samples)
    dep = t_eval <= T_F
    design_length = np.full(t_eval.size, np.nan)
    # Interpolated from the design's samples as simulate() does (within 1e-12 m of the
    # closed form), so a run without errors reproduces its max_length_deviation.
    length_table, length_grid = build_table(
        d.t, [(P["length"], P["length_rate"], P["length_accel"])])
    design_length[dep] = programs_at(length_table, length_grid, 0, t_eval[dep])[0]
    c = scenario.control
    m = scenario.tether.end_mass
    times = _replan_times(c.replan_rate, T_F, replan_stop)
    settings = ReplanSettings(
        turns=scenario.deployment.turns, duration=T_F, omega=scenario.orbit.rate,
        final_spin_rate=scenario.deployment.final_spin_rate,
        final_length=float(d.scalars["final_length"]), hold=c.hold,
        reduced_mass=reduced_mass(m, m), axial_stiffness=scenario.tether.axial_stiffness,
        rate=c.replan_rate, stop=replan_stop, node_spacing=float(d.t[1] - d.t[0]),
        speed_limit=min(scenario.reel.max_speed, scenario.limits.max_reel_speed),
        noise=(c.noise_pitch, c.noise_spin_rate, c.noise_length, c.noise_length_rate),
        design_coefficients=np.asarray(d.coefficients, dtype=float),
        gravity_total=float(P["gravity_integral"][-1]),
        gravity_at_replans=np.asarray(d.gravity_integral_at(times), dtype=float),
        initial_reel_length=float(P["reel_length"][0]), reel_lag=scenario.reel.lag,
        length_rate=length_rate, length_source=length_source,
        initial_tension=float(P["tension"][0]),
    )
    return FlightSetup(scenario, d, t_eval, table, grid, design_length, settings,
                       float(rtol), float(atol), float(damping), int(max_steps))


def _uses_reel(scenario: Scenario, p: Plant) -> bool:
    """True when the reel is not ideal (or the tension feedback is on)."""
    r = scenario.reel
    return not (r.ideal and p.reel_lag == 0.0 and scenario.control.tension_feedback == 0.0)


def _elastic_outputs(t, Y, params, table) -> dict:
    T, l = elastic.tension_of_length(t, Y[:, 0], Y[:, 1], params, table)
    grid = params[[P_T_FIRST, P_H, P_NODES]]
    rate = programs_at(table, grid, 0, t)[1] if t.size else np.zeros(0)
    return {"tension": T, "reel_length": l, "reel_command": l, "tracking_error": 0.0 * l,
            "reel_speed": rate, "speed_saturated": np.zeros(t.size, bool),
            "accel_saturated": np.zeros(t.size, bool)}


def _reel_outputs(t, Y, params, table) -> dict:
    r = elastic_reel.reel_diagnostics(t, Y, params, table)
    return {"tension": r["tension"], "reel_length": Y[:, 6].copy(),
            "reel_command": Y[:, 6] + r["tracking_error"],
            "tracking_error": r["tracking_error"], "reel_speed": r["reel_speed"],
            "speed_saturated": r["speed_saturated"], "accel_saturated": r["accel_saturated"]}


@dataclass(frozen=True)
class Flight:
    """One flown deployment and free phase of a plant.

    Attributes
    ----------
    setup : FlightSetup
    plant : Plant
    mode : str
        ``"open"`` or ``"closed"``.
    reel_model : bool
        Whether the reel was modelled (not ideal, or tension feedback on).
    time : ndarray, shape (m,)
        s.
    variables : dict of str to ndarray
        ``length`` m, ``length_rate`` m/s, ``pitch`` rad, ``spin_rate`` rad/s, ``roll``
        rad, ``roll_rate`` rad/s, ``tension`` N, ``reel_length`` (paid out) m,
        ``reel_command`` m, ``tracking_error`` (command minus paid out) m,
        ``reel_speed`` m/s, ``speed_saturated``, ``accel_saturated`` (bool),
        ``clearance`` m.
    nsteps, nfev, status, slack_events : int
    first_slack_time : float
        s.
    report : ClosedLoopReport or None
        What re-planning did (closed loop only).
    """

    setup: FlightSetup
    plant: Plant
    mode: str
    reel_model: bool
    time: np.ndarray
    variables: dict
    nsteps: int
    nfev: int
    status: int
    slack_events: int
    first_slack_time: float
    report: ClosedLoopReport | None = None
    _summary: dict = field(default_factory=dict, repr=False)

    def __getattr__(self, name: str) -> np.ndarray:
        variables = self.__dict__.get("variables", {})
        if name in variables:
            return variables[name]
        raise AttributeError(name)

    @property
    def message(self) -> str:
        """The integrator's sentence for ``status``."""
        return STATUS_MESSAGES.get(self.status, f"unknown status {self.status}")

    def summary(self) -> dict[str, Any]:
        """Return the per-run summary (keys and units in :data:`FLIGHT_SUMMARY_UNITS`).

        Also ``misses`` and ``notes``: one sentence each on how the run misses the
        design and what else is worth knowing, such as a reel that cannot follow.
        """
        if not self._summary:
            self._summary.update(_summary(self))
        return dict(self._summary)

    def numbers(self) -> dict[str, float]:
        """Return the numeric summary only (what a Monte Carlo run keeps)."""
        s = self.summary()
        return {k: s[k] for k in FLIGHT_SUMMARY_UNITS}


def fly(setup: FlightSetup, plant: Plant, *, mode: str | None = None,
        noise_rng: np.random.Generator | None = None) -> Flight:
    """Fly one deployment of ``plant`` under the shared ``setup``.

    Parameters
    ----------
    setup : FlightSetup
        From :func:`prepare`.
    plant : Plant
        From :func:`plant`.
    mode : {"open", "closed"}, optional
        Default ``control.mode`` of the scenario.
    noise_rng : numpy.random.Generator, optional
        Source of the measurement noise of the closed loop (required when
        ``[control]`` sets a noise).

    Returns
    -------
    Flight
    """
    s = setup.scenario
    mode = s.control.mode if mode is None else mode
    if mode not in ("open", "closed"):
        raise ScenarioError(f"mode = {mode!r} is not allowed: expected 'open' or 'closed'")
    reel = _uses_reel(s, plant)
    base = model_parameters(s.orbit.rate, plant.reduced_mass, plant.axial_stiffness,
                            setup.damping, setup.grid)
    ic = plant.initial
    if reel:
        r = s.reel
        params = elastic_reel.reel_parameters(
            base, lag=plant.reel_lag, max_speed=r.max_speed, max_accel=r.max_accel,
            dead_band=r.dead_band, tension_gain=s.control.tension_feedback)
        model = elastic_reel.MODEL
        P = setup.design.programs
        y0 = elastic_reel.initial_state(ic, float(P["reel_length"][0]), float(P["reel_speed"][0]))
        outputs = _reel_outputs
    else:
        params = base
        model = elastic.MODEL
        y0 = elastic.initial_state(ic)
        outputs = _elastic_outputs
    T_F = s.deployment.duration
    t = setup.t_eval
    report = None
    with np.errstate(all="ignore"):
        if mode == "open":
            Y, nsteps, nfev, status, n_events, t_first = integrate_legs(
                model, y0, t, T_F, params, setup.table, setup.rtol, setup.atol,
                setup.max_steps)
            out = outputs(t, Y, params, setup.table)
        else:
            cfg = setup.replan
            n = cfg.replan_times.size
            if any(cfg.noise):
                if noise_rng is None:
                    raise ScenarioError("noise_rng is required: [control] sets a measurement "
                                        "noise")
                noise = noise_rng.standard_normal((n, 4))
            else:
                noise = np.zeros((n, 4))
            Y, out, nsteps, nfev, status, n_events, t_first, report = fly_closed_loop(
                model.rhs, model.monitor, y0, t, params, cfg, noise, outputs, reel=reel,
                rtol=setup.rtol, atol=setup.atol, max_steps=setup.max_steps)
        variables = model.spherical(t, Y, params, setup.table, pitch0=ic.pitch)
        variables.update(out)
        variables["clearance"] = _clearance(s, plant, t, variables)
    return Flight(setup, plant, mode, reel, t, variables, int(nsteps), int(nfev), int(status),
                  int(n_events), float(t_first), report)


def _clearance(s: Scenario, p: Plant, t: np.ndarray, v: dict) -> np.ndarray:
    return clearance_series(t, v["length"], v["pitch"], v["roll"], p.separation_velocity,
                            s.orbit.rate, p.mass_lower, p.mass_upper)


def clearance_reference(s: Scenario, p: Plant, t: np.ndarray, v: dict) -> np.ndarray:
    """Return the clearance by the vectorised functions of ``centre_of_mass``, m."""
    L, th, ph = v["length"], v["pitch"], v["roll"]
    cp = np.cos(ph)
    rel = np.stack([L * cp * np.cos(th), L * cp * np.sin(th), L * np.sin(ph)])
    centre = cw_position(t, np.zeros(3), np.asarray(p.separation_velocity), s.orbit.rate)
    lower, upper = body_positions(centre, rel, p.mass_lower, p.mass_upper)
    return segment_distance(np.zeros(3), lower, upper)


def _summary(f: Flight) -> dict[str, Any]:
    """Compute the summary of a flight (the definitions of ``Trajectory.summary``)."""
    setup = f.setup
    s = setup.scenario
    t = f.time
    v = f.variables
    out, recedes = run_numbers(
        t, v, setup.design_length, duration=s.deployment.duration, turns=s.deployment.turns,
        final_length=float(setup.design.scalars["final_length"]),
        slack_events=f.slack_events, first_slack_time=f.first_slack_time)
    ok = np.isfinite(v["length"])
    err = np.abs(v["tracking_error"])
    out["reel_tracking_error"], out["reel_tracking_error_time"] = argmax_time(t, err)
    out["max_reel_speed"] = float(np.nanmax(np.abs(v["reel_speed"]))) if ok.any() else math.nan
    out["reel_speed_saturated"] = int(np.any(v["speed_saturated"]))
    out["reel_accel_saturated"] = int(np.any(v["accel_saturated"]))
    rep = f.report
    out["replans"] = rep.replans if rep else 0
    out["replans_rejected"] = rep.rejected if rep else 0
    out["first_rejected_time"] = rep.first_rejected_time if rep else math.nan
    out["final_spin_target"] = (rep.final_spin_target if rep
                                else float(s.deployment.final_spin_rate))
    out["nsteps"] = f.nsteps
    out["status"] = f.status
    out["misses"], out["notes"] = _sentences(f, out, recedes)
    out["follows_design"] = not out["misses"]
    return out


def _first_time(t: np.ndarray, flags: np.ndarray) -> float:
    k = np.flatnonzero(flags)
    return float(t[k[0]]) if k.size else math.nan


def _sentences(f: Flight, out: dict, recedes: bool) -> tuple[list[str], list[str]]:
    """Return the misses and notes of a flight, one sentence each."""
    s = f.setup.scenario
    tol = LENGTH_TOLERANCE
    misses, notes = [], []
    if out["status"] != 0:
        misses.append(f"the integration stopped: {f.message}")
    if out["slack_events"]:
        misses.append(slack_sentence(out))
    if abs(out["final_length_error"]) > tol:
        misses.append(f"the final length is off the design by "
                      f"{out['final_length_error'] * 1e3:+.3f} mm (tolerance {tol * 1e3:g} mm)")
    if out["final_length_amplitude"] > tol:
        misses.append(f"the length oscillates after deployment with an amplitude of "
                      f"{out['final_length_amplitude'] * 1e3:.3f} mm (tolerance "
                      f"{tol * 1e3:g} mm)")
    v = f.variables
    if out["reel_speed_saturated"]:
        misses.append(
            f"the reel cannot follow: its speed limit reel.max_speed = {s.reel.max_speed:g} "
            f"m/s saturates from t = {_first_time(f.time, v['speed_saturated']):.3f} s")
    if out["reel_accel_saturated"]:
        misses.append(
            f"the reel cannot follow: its acceleration limit reel.max_accel = "
            f"{s.reel.max_accel:g} m/s^2 saturates from t = "
            f"{_first_time(f.time, v['accel_saturated']):.3f} s")
    if out["reel_tracking_error"] > tol:
        notes.append(
            f"the reel lags the command by up to {out['reel_tracking_error'] * 1e3:.3f} mm "
            f"at t = {out['reel_tracking_error_time']:.3f} s (lag {f.plant.reel_lag:g} s, "
            f"dead band {s.reel.dead_band:g} m)")
    if out["replans_rejected"]:
        misses.append(
            f"re-planning could not respect the reel speed limit "
            f"{f.setup.replan.speed_limit:g} m/s: {out['replans_rejected']} plan(s) refused, "
            f"first at t = {out['first_rejected_time']:.3f} s (largest demand "
            f"{f.report.max_rejected_speed:.4g} m/s); the plan in force was flown instead")
    if out["max_tension"] > s.limits.max_tension:
        notes.append(f"the tension reaches {out['max_tension']:.6g} N, above "
                     f"limits.max_tension = {s.limits.max_tension:g} N")
    if recedes and np.isfinite(out["min_clearance"]):
        notes.append("the clearance grows throughout the run (min_clearance is the "
                     "clearance at the end)")
    if f.mode == "closed":
        notes.append(f"re-planned {out['replans']} times at {s.control.replan_rate:g} Hz, "
                     f"the last at t = {f.report.last_replan_time:.2f} s (no re-planning in "
                     f"the last {f.setup.replan.stop:g} s); final spin target "
                     f"{out['final_spin_target']:.6g} rad/s (hold = {s.control.hold})")
    return misses, notes


def deploy(scenario: Scenario, errors: Mapping[str, float] | None = None, *,
           mode: str | None = None, seed: int | None = None, **options: Any) -> Flight:
    """Prepare, build the plant and fly one run: the single-run convenience.

    Parameters
    ----------
    scenario : Scenario
    errors : mapping, optional
        Dispersed errors, see :func:`plant`.
    mode : {"open", "closed"}, optional
        Default ``control.mode``.
    seed : int, optional
        Seed of the measurement noise (closed loop with noise).
    **options
        Passed to :func:`prepare` (``design``, ``t_end``, ``samples``, ``rtol``, ...).
    """
    setup = prepare(scenario, **options)
    p = plant(scenario, errors, setup.design)
    rng = None if seed is None else np.random.default_rng(seed)
    return fly(setup, p, mode=mode, noise_rng=rng)
