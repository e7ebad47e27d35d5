"""A flight prepared once: the design, the plant, the sample times, the model's set-up.

:func:`prepare_flight` validates and builds a frozen :class:`FlightPlan` from a scenario
and :class:`FlightOptions`; :func:`tetherdeploy.flight.fly` flies it (a Monte Carlo
study prepares once and flies each run).

Part of the flight path behind :func:`tetherdeploy.simulation.simulate`.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tetherdeploy.core.closed_loop import ReplanSettings
from tetherdeploy.core.closed_loop import replan_times as _replan_times
from tetherdeploy.core.models.protocol import (
    Model,
    reduced_mass,
)
from tetherdeploy.core.models.reel_table import build_table
from tetherdeploy.core.sampled import gradient, program_values
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import Design
from tetherdeploy.feedforward import design as _design
from tetherdeploy.flight_checks import (
    MAX_REPLANS,
    REPLAN_STOP,
    _check_cable_mass,
    _check_honoured,
    _check_kind_flown,
    _check_law,
    _check_tension_reel,
    _first_model,
    _model,
    _positive_finite,
    _refuse,
    _refuse_closed_loop_only,
    check_t_end,
    flight_orbit_problem,
)
from tetherdeploy.hardware import separation_unit_vector
from tetherdeploy.laws import design_law
from tetherdeploy.scenario import Scenario

__all__ = [
    "AXIAL_SAMPLES",
    "FlightOptions",
    "FlightPlan",
    "prepare_flight",
    "sample_times",
]


_MAX_DEFAULT_SAMPLES = 400_001


#: Most output samples a run may ask for (8 bytes x states x samples of memory).
_MAX_SAMPLES = 100_000_000


#: Samples per period of the cable's axial oscillation (at the shortest reel length) of
#: the default output, and of ``samples="fine"``. Eight keep the sampled extrema that the
#: summary reports within 1e-5 relative of the fine ones on the baseline (measured,
#: compensated and uncompensated), at half the samples; the slack events come from the
#: integrator's monitor, not from the samples.
AXIAL_SAMPLES = {"summary": 8.0, "fine": 16.0}


def sample_times(scenario: Scenario, d: Design, t_end: float,
                 samples: int | str | None, *, elastic: bool = True) -> np.ndarray:
    """Return output times over ``[0, t_end]`` with ``T_F`` among them, s.

    ``samples`` None (or ``"summary"``) gives 32 per turn of the fastest spin and, for
    an ``elastic`` cable, 8 per period of its axial oscillation at the shortest reel
    length; ``"fine"`` 16 per axial period (at most 400001 either way); a given count
    must be an integer of at least 8 per turn.
    """
    T_F = scenario.deployment.duration
    omega = scenario.orbit.rate
    spin = float(np.max(np.abs(d.programs["spin_rate"]))) + abs(
        scenario.initial_errors.spin_rate) + omega
    # The pitch of the cartesian model is unwrapped from the samples: keep 8 per turn.
    turns = t_end * spin / (2.0 * np.pi)
    if not turns * 8.0 < _MAX_SAMPLES:
        err = scenario.initial_errors.spin_rate
        key, value = (("initial_errors.spin_rate", err) if abs(err) > omega + 1.0
                      else ("t_end", t_end))
        raise ScenarioError(
            f"{key} = {value!r} is not allowed: the run would spin {turns:.3g} turns, "
            f"more than {_MAX_SAMPLES / 8:.3g} that {_MAX_SAMPLES:.0e} samples resolve "
            "(8 per turn)")
    least = int(math.ceil(turns * 8.0)) + 2
    if samples is None or isinstance(samples, str):
        resolution = "summary" if samples is None else samples
        if resolution not in AXIAL_SAMPLES:
            raise ScenarioError(
                f"samples = {samples!r} is not allowed: expected 'summary', 'fine' or an "
                f"integer >= {least} (8 samples per turn of the fastest spin)")
        dt = 2.0 * np.pi / (32.0 * spin)
        if elastic:
            m = scenario.tether.end_mass
            shortest = float(np.min(d.programs["reel_length"]))
            axial = math.sqrt(scenario.tether.axial_stiffness / (reduced_mass(m, m) * shortest))
            dt = min(dt, 2.0 * np.pi / (AXIAL_SAMPLES[resolution] * axial))
        samples = min(max(int(math.ceil(t_end / dt)) + 1, least), _MAX_DEFAULT_SAMPLES)
    else:
        if isinstance(samples, bool) or int(samples) != samples or samples < least:
            raise ScenarioError(
                f"samples = {samples!r} is not allowed: expected an integer >= {least}"
                " (8 samples per turn of the fastest spin), 'summary' or 'fine'"
            )
        samples = int(samples)
    if t_end == T_F:
        return np.linspace(0.0, T_F, samples)
    n_dep = max(2, int(round(samples * T_F / t_end)))
    n_free = max(1, samples - n_dep)
    return np.concatenate([
        np.linspace(0.0, T_F, n_dep),
        np.linspace(T_F, t_end, n_free + 1)[1:],
    ])


@dataclass(frozen=True)
class FlightPlan:
    """What every run of a scenario shares: the design, its reel command, the samples.

    Build it with :func:`prepare_flight`; fly it with :func:`fly`. SI units.

    Attributes
    ----------
    scenario : Scenario
    design : Design
        The nominal law whose reel program is flown.
    model : Model
        The dynamics model asked for (``elastic`` switches to ``elastic_reel`` for a
        run whose reel is not ideal).
    mode : str
        ``"open"`` or ``"closed"``.
    compensated : bool or None
        Whether the reel pays out the compensated length ``L / (1 + T / EF)``; None for
        the rigid model.
    t_eval : ndarray
        Output times, s, with ``T_F`` among them.
    table, grid : ndarray
        The tabulated command (program 0, m) and, for the elastic models, the planned
        tension (program 1, N), on the uniform grid ``(t_first, h, nodes)``.
    design_length : ndarray
        The designed length at ``t_eval`` (m, NaN after ``T_F``).
    replan : ReplanSettings or None
        The closed loop's settings (None in open loop).
    rtol, atol, damping : float
        Integrator tolerances; viscous damping of the cable, N s/m.
    max_steps : int
        Integrator step budget per run.
    direction : tuple of 3 floats
        Unit vector of the nominal separation velocity (orbital frame).
    cable_mass_ignored : bool
        A massive cable flown in a massless model (``ignore_cable_mass=True``).
    law : str
        The law flown, one of :data:`LAWS`.
    target : Design or None
        The law of the scenario's own cable when another law is flown (``law =
        "massless"``): the run is judged against it; None when it is ``design``.
    """

    scenario: Scenario
    design: Design
    model: Model
    mode: str
    compensated: bool | None
    t_eval: np.ndarray
    table: np.ndarray
    grid: np.ndarray
    design_length: np.ndarray
    replan: ReplanSettings | None
    rtol: float
    atol: float
    damping: float
    max_steps: int
    direction: tuple
    cable_mass_ignored: bool = False
    law: str = "cable"
    target: Design | None = None


@dataclass(frozen=True)
class FlightOptions:
    """The settings of a flight that :func:`prepare_flight` and :func:`simulate` share.

    Each is the keyword of the same name of :func:`simulate` (see its parameters, SI
    units), with the same default; they are validated by :func:`prepare_flight`. Pass
    one object (``simulate(s, FlightOptions(model="rigid"))``) or the keywords
    (``simulate(s, model="rigid")``); keywords given with an object replace its fields.
    """

    model: str | Model = "elastic"
    t_end: float | None = None
    compensate: bool = True
    damping: float = 0.0
    rtol: float = 1e-10
    atol: float = 1e-10
    samples: int | str | None = None
    design: Design | None = None
    separation_direction: Sequence[float] = (0.0, 0.0, 1.0)
    max_steps: int = 10_000_000
    replan_stop: float = REPLAN_STOP
    length_rate: str = "plan"
    length_source: str = "reel"
    ignore_cable_mass: bool = False
    law: str = "cable"


def _flight_options(options: FlightOptions | None, settings: dict) -> FlightOptions:
    """Return ``options`` (default :class:`FlightOptions`) with ``settings`` replacing
    its fields; an unknown keyword is a TypeError, as for any function."""
    if options is not None and not isinstance(options, FlightOptions):
        raise TypeError(f"options must be a FlightOptions, not {type(options).__name__}")
    names = {f.name for f in dataclasses.fields(FlightOptions)}
    unknown = sorted(set(settings) - names)
    if unknown:
        raise TypeError(f"unexpected keyword argument {unknown[0]!r} (expected one of "
                        f"{', '.join(sorted(names))})")
    return dataclasses.replace(options or FlightOptions(), **settings)


def prepare_flight(
    scenario: Scenario,
    options: FlightOptions | None = None,
    *,
    mode: str | None = None,
    **settings: Any,
) -> FlightPlan:
    """Validate the settings of a flight, design ``scenario`` and tabulate what runs share.

    ``options`` and the keywords ``settings`` are those of :func:`simulate`
    (:class:`FlightOptions`), plus ``mode`` (``"open"`` or ``"closed"``, default
    ``control.mode``: a Monte Carlo comparison flies both loops of one scenario, so the
    closed-loop keys of ``[control]`` are not refused when a mode is given).

    Raises
    ------
    ScenarioError
        For a bad setting, or one that the model cannot honour.
    SingularLawError
        When the law of the scenario is singular.
    """
    o = _flight_options(options, settings)
    model, t_end, compensate, damping, rtol, atol = (o.model, o.t_end, o.compensate,
                                                     o.damping, o.rtol, o.atol)
    samples, design, separation_direction, max_steps = (o.samples, o.design,
                                                        o.separation_direction, o.max_steps)
    replan_stop, length_rate, length_source = o.replan_stop, o.length_rate, o.length_source
    ignore_cable_mass, law = o.ignore_cable_mass, o.law
    spec = _model(model)
    mode_given = mode is not None
    mode = scenario.control.mode if mode is None else mode
    if mode not in ("open", "closed"):
        raise ScenarioError(f"mode = {mode!r} is not allowed: expected 'open' or 'closed'")
    if (problem := flight_orbit_problem(scenario, spec, mode)) is not None:
        raise ScenarioError(problem)  # a given design too
    T_F = scenario.deployment.duration
    t_end = check_t_end(t_end, scenario)
    damping = _positive_finite("damping", damping, "N s/m", zero=True)
    rtol = _positive_finite("rtol", rtol, "1")
    atol = _positive_finite("atol", atol, "1")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) \
            or max_steps < 1:
        raise ScenarioError(f"max_steps = {max_steps!r} is not allowed: expected an "
                            "integer >= 1")
    if compensate not in (True, False):
        raise ScenarioError(f"compensate = {compensate!r} is not allowed: expected True "
                            "or False")
    direction = separation_unit_vector(separation_direction)
    for f in dataclasses.fields(scenario.initial_errors):
        value = getattr(scenario.initial_errors, f.name)
        if not math.isfinite(value):
            raise ScenarioError(f"initial_errors.{f.name} = {value!r} is not allowed: "
                                "expected a finite number")
    _check_honoured(scenario, spec, mode, mode_given, bool(compensate), damping)
    rho = scenario.tether.linear_density
    _check_law(law, rho, spec)
    massive = spec.capabilities.cable_mass
    if rho > 0 and not massive and not ignore_cable_mass:
        raise _refuse("tether.linear_density", rho, f"model = {spec.name!r} has a massless "
                      f"cable; fly a cable with mass in model = "
                      f"{_first_model(cable_mass=True)!r}, or ignore its mass "
                      "(--ignore-cable-mass) to fly the massless approximation")
    if rho > 0 and mode == "closed" and not massive:
        raise _refuse("tether.linear_density", rho, "closed-loop re-planning of a cable "
                      f"with mass flies model = "
                      f"{_first_model(cable_mass=True, closed_loop=True)!r}; expected 0 "
                      f"with control.mode = 'closed' and model = {spec.name!r}")
    if law != "cable" and mode == "closed":
        raise _refuse("law", law, "closed-loop re-planning plans with the law of the "
                      "scenario's cable (expected law = 'cable' with control.mode = "
                      "'closed')")
    if massive:
        _check_cable_mass(scenario, spec)
    replan_stop = _positive_finite("replan_stop", replan_stop, "s", zero=True)
    if mode == "open" and not mode_given:
        _refuse_closed_loop_only((("replan_stop", replan_stop, REPLAN_STOP),
                                  ("length_rate", length_rate, "plan"),
                                  ("length_source", length_source, "reel")))
    if mode == "closed":
        rate = scenario.control.replan_rate
        if not rate * (T_F - min(replan_stop, T_F)) <= MAX_REPLANS:
            raise _refuse("control.replan_rate", rate, f"it would re-plan more than "
                          f"{MAX_REPLANS:.0e} times over the deployment; expected at most "
                          f"{MAX_REPLANS / T_F:.4g} Hz for deployment.duration = {T_F:g} s")
        if replan_stop >= T_F:
            raise ScenarioError(f"replan_stop = {replan_stop!r} is not allowed: expected a "
                                f"time below deployment.duration = {T_F:g} s")
        if length_rate not in ("plan", "measured"):
            raise ScenarioError(f"length_rate = {length_rate!r} is not allowed: expected "
                                "'plan' or 'measured'")
        if length_source not in ("reel", "measured"):
            raise ScenarioError(f"length_source = {length_source!r} is not allowed: "
                                "expected 'reel' or 'measured'")
        if length_source == "measured" and not spec.capabilities.measured_length_source:
            # Measured on 0.05 kg/m, 5 segments: the end bodies' distance carries the
            # chain's axial motion, and the re-based plans diverge (metres by 40 s).
            raise _refuse("length_source", length_source, "the bead chain's end-body "
                          "distance carries its axial modes and re-basing the plans on it "
                          f"diverges; expected 'reel' with model = {spec.name!r}")
    # The law flown is designed for law_scenario; the run is judged against the law of
    # the scenario's own cable (target), designed first: a cable it cannot supply is
    # refused before anything is flown.
    target = _design(scenario) if law == "massless" else None
    law_scenario = (scenario.with_overrides({"tether.linear_density": 0.0})
                    if law == "massless" else scenario)
    _check_kind_flown(scenario.law.kind, spec)
    _check_tension_reel(scenario, spec, damping)
    if scenario.law.kind != "paper" and (mode == "closed" or law != "cable"):
        why = ("closed-loop re-planning plans with the paper's law (expected "
               "control.mode = 'open')" if mode == "closed" else
               "law = 'massless' flies the paper's massless law (expected law = 'cable')")
        raise _refuse("law.kind", scenario.law.kind, why)
    if design is None:
        d = design_law(law_scenario)
    else:
        d = design
        if any(getattr(d.scenario, sec) != getattr(law_scenario, sec)
               for sec in ("tether", "orbit", "deployment")):
            which = (" (with law = 'massless': a design of this scenario with "
                     "tether.linear_density = 0)" if law == "massless" else "")
            raise ScenarioError(
                "design is not allowed: it was made for another scenario (its tether, "
                f"orbit or deployment differ){which}; pass design=None to design this one"
            )

    P = d.programs
    rigid_model = spec.command == "length"
    if rigid_model or not compensate:
        command = (P["length"], P["length_rate"], P["length_accel"])
    else:
        command = (P["reel_length"], P["reel_speed"], P["reel_accel"])
    if rigid_model:
        table, grid = build_table(d.t, [command])
    else:
        tension_accel = gradient(P["tension_rate"], d.t)  # np.gradient's numbers
        table, grid = build_table(d.t, [command,
                                        (P["tension"], P["tension_rate"], tension_accel)])
    t_eval = sample_times(scenario, d, t_end, samples,
                          elastic=spec.capabilities.axial_modes)
    dep = t_eval <= T_F
    design_length = np.full(t_eval.size, np.nan)
    # The length the run is judged against: the law of the scenario's own cable.
    # Interpolated from the design's samples (within 1e-12 m of the closed form).
    judged = d if target is None else target
    J = judged.programs
    length_table, length_grid = build_table(
        judged.t, [(J["length"], J["length_rate"], J["length_accel"])])
    design_length[dep] = program_values(length_table, length_grid, 0, t_eval[dep])
    replan = _replan_settings(scenario, d, replan_stop, length_rate, length_source) \
        if mode == "closed" else None
    return FlightPlan(scenario, d, spec, mode, None if rigid_model else bool(compensate),
                      t_eval, table, grid, design_length, replan, rtol, atol, damping,
                      int(max_steps), tuple(float(x) for x in direction),
                      bool(ignore_cable_mass and rho > 0 and not massive),
                      law, target)


def _replan_settings(scenario: Scenario, d: Design, replan_stop: float, length_rate: str,
                     length_source: str) -> ReplanSettings:
    T_F = scenario.deployment.duration
    P = d.programs
    c = scenario.control
    m = scenario.tether.end_mass
    times = _replan_times(c.replan_rate, T_F, replan_stop)
    return ReplanSettings(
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
        initial_reel_length=float(P["reel_length"][0]),
        initial_reel_rate=float(P["reel_speed"][0]), reel_lag=scenario.reel.lag,
        length_rate=length_rate, length_source=length_source,
        initial_tension=float(P["tension"][0]),
        # the cable with mass (the bead chain's loop): its stretch is the mean tension's
        linear_density=scenario.tether.linear_density, end_mass=m,
        final_reel_length=float(P["reel_length"][-1]),
        initial_mean_tension=scenario.tether.axial_stiffness * float(
            P["length"][0] / P["reel_length"][0] - 1.0),
    )
