"""simulate(scenario, ...) -> Trajectory: fly what the scenario says, from one place.

The one entry of the dynamics. :func:`simulate` validates the inputs, designs the law
(or takes a given design), tabulates the reel command, builds the plant of the run
(:mod:`tetherdeploy.hardware`: the push-off with ``[initial_errors]`` and any dispersed
``errors``), flies the deployment and the free phase after it with the compiled DOP853
loop of :mod:`tetherdeploy.core.integrate`, and returns a frozen :class:`Trajectory`
whose :meth:`~Trajectory.summary` says whether the run reached the design.

What is flown follows the scenario:

* ``[reel]`` (lag, speed and acceleration limits, dead band) and
  ``control.tension_feedback``: the reel model
  (:mod:`tetherdeploy.core.models.elastic_reel`) stands between the command and the
  cable. It is part of the flight, chosen here for the ``elastic`` model; an ideal reel
  (the defaults) flies the plain ``elastic`` model. The ``beads`` model carries the
  same servo's two states on its deployer segment (``beads.model_for(..., reel=True)``).
* ``control.mode = "closed"``: closed-loop re-planning at ``control.replan_rate`` from
  the measured state (:mod:`tetherdeploy.core.closed_loop`), with ``control.hold`` and
  the measurement noise of ``[control]``. The ``beads`` model (a cable with mass)
  re-plans with the massive law, in Python between its legs
  (:mod:`tetherdeploy.core.closed_loop_beads`).

``law = "massless"`` flies, on a cable with mass in the ``beads`` model, the law designed
as if the cable had none; the run is still judged against the scenario's own law.

A setting the chosen model cannot honour (a reel or a closed loop on ``rigid`` or
``cartesian``, a closed-loop setting in an open-loop run, ...) is refused with a
:class:`~tetherdeploy.errors.ScenarioError` naming the key, never ignored.

A Monte Carlo study flies every run through the same two steps (:func:`prepare_flight`
once, :func:`fly` per run), so a run of a study and :func:`simulate` with the same
errors give the same bits.

Slack, snap or wrap are physics: they are reported in the summary, never raised.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.fft

from tetherdeploy.core import models as _models
from tetherdeploy.core.clearance import clearance_series
from tetherdeploy.core.closed_loop import ClosedLoopReport, ReplanSettings, fly_closed_loop
from tetherdeploy.core.closed_loop import compile_kernel as compile_closed_loop
from tetherdeploy.core.closed_loop import replan_times as _replan_times
from tetherdeploy.core.integrate import STATUS_MESSAGES, compile_kernel, integrate
from tetherdeploy.core.models import elastic
from tetherdeploy.core.models.centre_of_mass import body_positions, cw_position, kepler_drift
from tetherdeploy.core.models.protocol import (
    SPHERICAL_UNITS,
    FlightSetup,
    Model,
    model_parameters,
    reduced_mass,
    spherical_angular_momentum,
    spherical_jacobi_integral,
)
from tetherdeploy.core.models.reel_table import build_table, programs_at
from tetherdeploy.core.orbit_motion import mean_anomaly_at
from tetherdeploy.core.run_reductions import reel_reductions
from tetherdeploy.core.sampled import gradient, program_values
from tetherdeploy.core.spectrum import detrended_windowed, padded_dft_magnitudes
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import Design
from tetherdeploy.feedforward import design as _design
from tetherdeploy.hardware import Plant, build_plant, separation_unit_vector
from tetherdeploy.laws import TENSION_LAWS, design_law
from tetherdeploy.progress import ProgressCallback, ProgressStage
from tetherdeploy.run_metrics import (
    LENGTH_TOLERANCE,
    RUN_NUMBER_UNITS,
    run_numbers,
    slack_sentence,
)
from tetherdeploy.scenario import Control, Scenario

__all__ = [
    "LAWS",
    "LENGTH_TOLERANCE",
    "MODELS",
    "REEL_SUMMARY_UNITS",
    "REPLAN_STOP",
    "RUN_SUMMARY_UNITS",
    "SIMULATION_SUMMARY_UNITS",
    "SPIN_RATE_TOLERANCE",
    "FlightOptions",
    "FlightPlan",
    "Trajectory",
    "check_t_end",
    "fly",
    "integrate_legs",
    "prepare_flight",
    "sample_times",
    "simulate",
]

#: The dynamics models by name: the registry of :mod:`tetherdeploy.core.models` (one
#: file each). ``elastic_reel`` is the elastic model with the reel servo as states:
#: :func:`simulate` flies it whenever the scenario's reel is not ideal, so a user never
#: has to name it.
MODELS: dict[str, Model] = _models.REGISTRY


def _first_model(**capabilities: bool) -> str:
    """Return the name of the first registered model with these capabilities (what a
    refusal advises)."""
    return next(m.name for m in MODELS.values()
                if all(getattr(m.capabilities, k) == v for k, v in capabilities.items()))

#: The laws a run may fly, by name: ``"cable"`` the law of the scenario's own cable;
#: ``"massless"`` the law designed as if the cable had no mass (the scenario with
#: ``tether.linear_density = 0``), flown on the real cable to measure what ignoring its
#: mass in the design costs. Either way the run is judged against the scenario's own
#: law (its final length) and ``deployment.final_spin_rate``.
LAWS = ("cable", "massless")

#: How far the mean spin rate after deployment may be from ``wF``, rad/s.
SPIN_RATE_TOLERANCE = 1e-3

#: How far the closed loop may leave ``2 pi n`` at ``T_F`` and still count as aligned, rad.
PITCH_TOLERANCE = 0.01

#: Roll beyond which a spherical model is reported as near its singularity, rad.
ROLL_WARNING = math.radians(80.0)

#: Default time before ``T_F`` after which no new plan is made, s. Measured on 40
#: reference-set runs with tension feedback 1e-3 (m/s)/N (99th percentiles): stopping
#: 0.3 s before the end aligns the tether to 3e-4 rad but leaves 1.4 mm of final length
#: error and 0.8 mm of axial oscillation (the last plans' corrections shake the cable);
#: 1 s gives 4e-3 rad, 0.04 mm and 0.014 mm; 2 s about the same as 1 s.
REPLAN_STOP = 1.0

#: Most re-plans a closed-loop run may make (each holds its plan's table: memory).
MAX_REPLANS = 1_000_000

#: What the summary adds to the numbers of :data:`RUN_NUMBER_UNITS`, and after which key.
_DESIGN_KEYS = {"final_length_amplitude": ("design_final_length", "m"),
                "spin_rate_ripple": ("spin_ripple_frequency", "rad/s"),
                "spin_ripple_frequency": ("design_final_spin_rate", "rad/s")}


def _summary_units() -> dict[str, str]:
    out: dict[str, str] = {}
    for key, unit in RUN_NUMBER_UNITS.items():
        out[key] = unit
        while key in _DESIGN_KEYS:  # the design's value beside the simulated one
            key, unit = _DESIGN_KEYS[key]
            out[key] = unit
    return out


#: Numeric keys of :meth:`Trajectory.summary` (and ``simulate --json``), with units:
#: the run's numbers (:data:`RUN_NUMBER_UNITS`) with the designed values beside them.
SIMULATION_SUMMARY_UNITS = _summary_units()

#: Keys the summary gains when a reel model or the closed loop is flown, with units:
#: the largest tracking error (command minus paid out) and its time, the largest reel
#: speed, whether the reel saturated (speed or acceleration limit), the plans flown and
#: refused, the first refusal, and the final spin the last plan aimed at.
REEL_SUMMARY_UNITS = {
    "reel_tracking_error": "m",
    "reel_tracking_error_time": "s",
    "max_reel_speed": "m/s",
    "reel_saturated": "1",
    "reel_speed_saturated": "1",
    "reel_accel_saturated": "1",
    "replans": "1",
    "replans_rejected": "1",
    "first_rejected_time": "s",
    "final_spin_target": "rad/s",
}

#: The numbers of one run that a Monte Carlo study keeps (:meth:`Trajectory.numbers`):
#: the ``simulate --json`` numbers and what the reel and the re-planning did.
RUN_SUMMARY_UNITS = {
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

#: Variables of a trajectory, with units.
_VARIABLE_UNITS = {
    **SPHERICAL_UNITS,
    "tension": "N",
    "reel_length": "m",
    "reel_command": "m",
    "tracking_error": "m",
    "reel_speed": "m/s",
    "speed_saturated": "1",
    "accel_saturated": "1",
    "clearance": "m",
    "transverse_deflection": "m",
    "active_nodes": "1",
    "x": "m",
    "y": "m",
    "z": "m",
    "centre_x": "m",
    "centre_y": "m",
    "centre_z": "m",
    "upper_x": "m",
    "upper_y": "m",
    "upper_z": "m",
    "lower_x": "m",
    "lower_y": "m",
    "lower_z": "m",
}

#: Variables computed on first access (positions in the orbital frame): the summary
#: needs none of them.
_POSITION_VARIABLES = tuple(k for k in _VARIABLE_UNITS if k[0] in "xyz"
                            or k.startswith(("centre_", "upper_", "lower_")))

#: Design programs kept for comparison (NaN after the deployment).
_DESIGN_COMPARED = ("length", "length_rate", "pitch", "spin_rate", "tension", "reel_length")

_MAX_DEFAULT_SAMPLES = 400_001

#: Most output samples a run may ask for (8 bytes x states x samples of memory).
_MAX_SAMPLES = 100_000_000

#: The closed-loop settings of ``[control]``: an open-loop run cannot honour them.
_CLOSED_LOOP_KEYS = ("hold", "replan_rate", "noise_pitch", "noise_spin_rate",
                     "noise_length", "noise_length_rate")


@functools.lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    """Return the Hann window of ``n`` samples (read only: shared between calls)."""
    w = np.hanning(n)
    w.flags.writeable = False
    return w


#: Below this many samples the whole 8x zero-padded transform is cheaper than the search.
_DIRECT_SPECTRUM = 2048


def dominant_frequency(t: np.ndarray, signal: np.ndarray) -> float:
    """Return the angular frequency of the strongest line of ``signal``, rad/s.

    The signal (uniformly sampled at ``t``, s) is detrended, Hann-windowed and zero-padded
    8x; the peak of its spectrum is refined by a parabola through the log magnitudes. NaN
    when fewer than 16 samples or no variation.

    The peak is found without the whole padded transform (most of a run's summary cost):
    a 2x padded FFT names the candidate lines (its local maxima within 80 % of its
    largest), only the 8x bins around them are summed directly, and the largest is
    climbed to a local maximum of the 8x spectrum. The result is that of the whole
    transform to rounding (tests/test_simulate.py compares both on many signals).
    """
    n = signal.size
    if n < 16 or not np.all(np.isfinite(signal)):
        return math.nan
    dt = (t[-1] - t[0]) / (n - 1)
    # Detrended by the least-squares line through the samples (closed form), windowed.
    x, varies = detrended_windowed(t, signal, _hann(n))
    if not varies:
        return math.nan
    pad = scipy.fft.next_fast_len(8 * n, real=True)  # an awkward length costs 30x
    k, magnitude = _padded_peak(x, pad)
    shift = 0.0
    if 1 <= k < pad // 2:
        a, b, c = magnitude(k - 1), magnitude(k), magnitude(k + 1)
        if a > 0 and b > 0 and c > 0:
            a, b, c = math.log(a), math.log(b), math.log(c)
            denom = a - 2.0 * b + c
            shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    return float(2.0 * np.pi * (k + shift) / (pad * dt))


def _whole_transform_peak(x: np.ndarray, pad: int):
    """:func:`_padded_peak` from the whole ``|rfft(x, pad)|``."""
    spectrum = np.abs(scipy.fft.rfft(x, pad))
    return 1 + int(np.argmax(spectrum[1:])), lambda j: float(spectrum[j])


def _padded_peak(x: np.ndarray, pad: int):
    """Return the bin ``k >= 1`` of the largest ``|rfft(x, pad)|`` and a function giving
    any bin's magnitude."""
    top = pad // 2
    if x.size < _DIRECT_SPECTRUM:
        return _whole_transform_peak(x, pad)
    coarse_pad = 1 << (2 * x.size - 1).bit_length()  # any length: it only names lines
    coarse = np.abs(scipy.fft.rfft(x, coarse_pad))
    inner = coarse[1:]
    right = np.append(coarse[2:], -np.inf)
    lines = 1 + np.flatnonzero((inner >= 0.8 * inner.max()) & (inner >= coarse[:-1])
                               & (inner >= right))
    if lines.size > 8:  # no clear line: the whole transform
        return _whole_transform_peak(x, pad)
    ratio = pad / coarse_pad
    bins = np.unique(np.concatenate([
        np.arange(max(1, math.floor((j - 1) * ratio)), min(top, math.ceil((j + 1) * ratio))
                  + 1) for j in lines]))
    known = dict(zip(bins.tolist(), padded_dft_magnitudes(x, bins, pad).tolist(), strict=True))

    def magnitude(j: int) -> float:
        if j not in known:
            known[j] = float(padded_dft_magnitudes(x, np.array([j]), pad)[0])
        return known[j]

    k = max(known, key=lambda j: (known[j], -j))  # the first of equal largest, as argmax
    while True:  # climb to a local maximum of the padded spectrum
        up = [j for j in (k - 1, k + 1) if 1 <= j <= top and magnitude(j) > known[k]]
        if not up:
            return k, magnitude
        k = max(up, key=lambda j: known[j])


# ---------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------
def check_t_end(value: Any, scenario: Scenario, name: str = "t_end") -> float:
    """Return the end time of a run, s, checked against the deployment.

    ``None`` gives the default ``2 T_F``; anything else must be a finite number of
    seconds (a number or a numeric string) not below ``deployment.duration``.

    Raises
    ------
    ScenarioError
        Naming ``name``, the value and what is allowed.
    """
    T_F = scenario.deployment.duration
    if value is None:
        return 2.0 * T_F
    allowed = (f"expected a finite number of seconds >= deployment.duration = {T_F:g} s"
               f" (default {2 * T_F:g} s)")
    number = math.nan
    if not isinstance(value, bool):
        try:
            number = float(str(value).strip()) if isinstance(value, str) else float(value)
        except (TypeError, ValueError):
            number = math.nan
    if not math.isfinite(number) or number < T_F:
        raise ScenarioError(f"{name} = {value!r} is not allowed: {allowed}")
    return number


def _positive_finite(name: str, value: Any, unit: str, *, zero: bool = False) -> float:
    """Return ``value`` as a float if finite and > 0 (>= 0 with ``zero``)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not math.isfinite(number) or number < 0 or (
        number == 0 and not zero
    ):
        allowed = "a finite number >= 0" if zero else "a finite number > 0"
        raise ScenarioError(f"{name} = {value!r} is not allowed: expected {allowed} ({unit})")
    return number


def _model(model: Any) -> Model:
    if isinstance(model, Model):
        return model
    if not isinstance(model, str) or model not in MODELS:
        raise ScenarioError(
            f"model = {model!r} is not allowed: expected one of {', '.join(MODELS)}"
        )
    return MODELS[model]


def _refuse(key: str, value: Any, why: str) -> ScenarioError:
    return ScenarioError(f"{key} = {value!r} is not allowed: {why}")


def _check_honoured(scenario: Scenario, spec: Model, mode: str, mode_given: bool,
                    compensate: bool, damping: float) -> None:
    """Refuse every setting of ``scenario`` that ``spec`` flown in ``mode`` ignores."""
    name = spec.name
    caps = spec.capabilities
    reel, control = scenario.reel, scenario.control
    other = (f"model = {name!r} flies an ideal reel in open loop; use model = "
             f"{_first_model(reel_model=True, closed_loop=True, cable_mass=False)!r}")
    if mode == "closed" and not caps.closed_loop:
        raise _refuse("control.mode", "closed", f"{other} for closed-loop re-planning")
    if not caps.reel_model:
        for key, value, default in (("lag", reel.lag, 0.0), ("max_speed", reel.max_speed,
                                    math.inf), ("max_accel", reel.max_accel, math.inf),
                                    ("dead_band", reel.dead_band, 0.0)):
            if value != default:
                raise _refuse(f"reel.{key}", value, f"{other} for the reel model "
                              f"(expected {default:g} here)")
        if control.tension_feedback != 0.0:
            raise _refuse("control.tension_feedback", control.tension_feedback,
                          f"{other} for the reel's tension feedback (expected 0 here)")
    if not caps.stretch:
        # the payout model's length is a state (its rate at push-off may be perturbed),
        # but its cable is inextensible
        why = (f"the {name} model's cable is inextensible" if caps.tension_law else
               f"the {name} model prescribes the length")
        if scenario.initial_errors.length_rate != 0.0 and not caps.tension_law:
            raise _refuse("initial_errors.length_rate", scenario.initial_errors.length_rate,
                          f"{why}, so its rate cannot be perturbed (expected 0 with "
                          f"model = {name!r})")
        if not compensate:
            raise _refuse("compensate", False, f"{why}: it has no cable stretch to compensate"
                          f" (expected True with model = {name!r})")
        if damping != 0.0:
            raise _refuse("damping", damping, f"{why}: it has no cable to damp (expected 0"
                          f" with model = {name!r})")
    if mode == "closed" and not compensate:
        raise _refuse("compensate", False, "closed-loop re-planning always pays out the "
                      "stretch-compensated length (expected True with control.mode = "
                      "'closed')")
    if mode == "open" and not mode_given:
        defaults = Control()
        _refuse_closed_loop_only((f"control.{key}", getattr(control, key),
                                  getattr(defaults, key)) for key in _CLOSED_LOOP_KEYS)


def _refuse_closed_loop_only(settings) -> None:
    """Refuse any ``(key, value, default)`` set away from its default in an open loop."""
    for key, value, default in settings:
        if value != default:
            raise _refuse(key, value, "it applies to closed-loop re-planning only; set "
                          f"control.mode = 'closed' or leave it at {default!r}")


def _check_cable_mass(scenario: Scenario, spec: Model) -> None:
    """Refuse a flight of a massless cable or a bad segment count in a model that
    carries the cable's mass."""
    t = scenario.tether
    if not t.linear_density > 0.0:
        massless = ", ".join(repr(m.name) for m in MODELS.values() if m.capabilities.stretch
                             and not (m.capabilities.cable_mass or m.capabilities.reel_always))
        raise _refuse("tether.linear_density", t.linear_density, f"the {spec.name} model "
                      f"needs a cable with mass (expected > 0 kg/m with model = "
                      f"{spec.name!r}); the massless models ({massless}) cover a massless "
                      "cable")
    n = t.segments
    if isinstance(n, bool) or int(n) != n or not 1 <= n <= 400:
        raise _refuse("tether.segments", n, "expected an integer from 1 to 400")


def flown_orbit(scenario: Scenario, plant: Plant):
    """Return the orbit a run flies: the scenario's, with the plant's eccentricity and
    true anomaly (the dispersed ``[uncertainty]`` errors, checked by ``build_plant``)."""
    o = scenario.orbit
    if (plant.eccentricity, plant.true_anomaly) == (o.eccentricity, o.true_anomaly):
        return o
    return dataclasses.replace(o, eccentricity=plant.eccentricity,
                               true_anomaly=plant.true_anomaly)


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


def _check_errors_honoured(spec: Model, plant: Plant, law_kind: str = "paper") -> None:
    """Refuse dispersed errors that ``spec`` cannot fly (with ``law.kind`` ``law_kind``)."""
    if plant.errors["linear_density"] != 0.0 and not spec.capabilities.cable_mass:
        raise _refuse("errors.linear_density", plant.errors["linear_density"],
                      f"the {spec.name} model cannot honour it: its cable is massless (use "
                      f"model = {_first_model(cable_mass=True)!r})")
    e = plant.errors
    for key, why in spec.capabilities.refused_errors:
        if e[key] != 0.0:
            use = _first_model(reel_model=True, closed_loop=True, cable_mass=False)
            raise _refuse(f"errors.{key}", e[key], f"the {spec.name} model {why} (use "
                          f"model = {use!r})")
    if e["reel_lag"] != 0.0 and law_kind in TENSION_LAWS and spec.capabilities.tension_reel:
        raise _refuse("errors.reel_lag", e["reel_lag"], f"with law.kind = {law_kind!r} the "
                      f"{spec.name} model's reel holds the cable at the law's tension (an "
                      "ideal tension servo, no lag); expected 0")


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


# ---------------------------------------------------------------------------------
# What every run of a scenario shares
# ---------------------------------------------------------------------------------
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


def flight_orbit_problem(scenario: Scenario, spec: Model, mode: str) -> str | None:
    """Return why the flight cannot fly the scenario's elliptic orbit, or None.

    The models fly the Kepler orbit (their frame turns at ``nu'(t)``, their gradient is
    ``mu / r(t)^3``), the open loop flies any design in it (the bead chain the law of a
    cable with mass written for the ellipse), and the closed loop of the massless models
    re-plans with the orbit's law (:mod:`tetherdeploy.core.orbit_segment`); the chain's
    closed loop re-plans with the circle's law of a cable with mass, so it is refused.
    """
    e = scenario.orbit.eccentricity
    if e == 0.0:
        return None
    if spec.capabilities.cable_mass and mode == "closed":
        how = ("control.mode = 'closed'" if scenario.control.mode == "closed" else
               "mode = 'closed' (montecarlo --closed-loop or --compare)")
        return (f"{how} is not allowed with orbit.eccentricity = {e!r} and model = "
                f"{spec.name!r}: its closed loop re-plans with the circular orbit's law of a "
                f"cable with mass; expected the open loop, a massless model or "
                f"orbit.eccentricity = 0")
    return None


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


def _check_kind_flown(kind: str, spec: Model) -> None:
    """Refuse a law of ``law.kind`` whose command the model does not fly: a tension law
    (the cable pays out under its tension) needs a model whose length is its state, a
    length program one that prescribes or pays it out (a model with a tension reel flies
    both)."""
    tension_model = spec.capabilities.tension_law
    if (kind in TENSION_LAWS) == tension_model or (
            kind in TENSION_LAWS and spec.capabilities.tension_reel):
        return
    if tension_model:
        why = (f"model = {spec.name!r} flies a law whose output is the tension (expected "
               "law.kind = " + " or ".join(repr(k) for k in TENSION_LAWS) + ")")
    else:
        why = (f"its output is the tension, not a length, and model = {spec.name!r} flies "
               f"a length program; expected model = {_first_model(tension_reel=True)!r} "
               f"or {_first_model(tension_law=True)!r}")
    raise _refuse("law.kind", kind, why)


def _check_tension_reel(scenario: Scenario, spec: Model, damping: float) -> None:
    """Refuse what a reel holding the cable at a tension law's tension cannot honour:
    its servo settings (it is the law's ideal tension servo) and a damped cable."""
    kind = scenario.law.kind
    if kind not in TENSION_LAWS or not spec.capabilities.tension_reel:
        return
    why = (f"with law.kind = {kind!r} the {spec.name} model's reel holds the cable at the "
           "law's tension (an ideal tension servo)")
    r = scenario.reel
    for key, value, default in (("reel.lag", r.lag, 0.0), ("reel.max_speed", r.max_speed,
                                math.inf), ("reel.max_accel", r.max_accel, math.inf),
                                ("reel.dead_band", r.dead_band, 0.0),
                                ("control.tension_feedback",
                                 scenario.control.tension_feedback, 0.0)):
        if value != default:
            raise _refuse(key, value, f"{why}; expected {default:g} here")
    if damping != 0.0:
        raise _refuse("damping", damping, f"{why} of an undamped cable; expected 0 here")


def _check_law(law: Any, rho: float, spec: Model) -> None:
    """Refuse a law of :data:`LAWS` that is unknown or changes nothing for this run."""
    if not isinstance(law, str) or law not in LAWS:
        raise ScenarioError(f"law = {law!r} is not allowed: expected 'cable' (the law of "
                            "the scenario's cable) or 'massless' (the law designed as if "
                            "the cable had no mass)")
    if law == "cable":
        return
    if not rho > 0.0:
        raise _refuse("law", law, f"tether.linear_density = {rho:g}: the cable is "
                      "massless, so its own law is the massless law (expected law = "
                      "'cable', or a cable with mass)")
    if not spec.capabilities.cable_mass:
        raise _refuse("law", law, f"model = {spec.name!r} flies a massless cable, on which "
                      "the massless law is the cable's own law; expected model = "
                      f"{_first_model(cable_mass=True)!r} to fly it on the cable with mass")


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


# ---------------------------------------------------------------------------------
# One run
# ---------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------------
def centre_drift(t, velocity, orbit) -> np.ndarray:
    """Return the drift of the centre of mass from the spacecraft, shape (3, m), m.

    It leaves the spacecraft at push-off with ``velocity`` (m/s, orbital frame). On a
    circle the Clohessy-Wiltshire solution at ``orbit.rate``; in an ellipse the
    difference of the two Kepler orbits
    (:func:`~tetherdeploy.core.models.centre_of_mass.kepler_drift`), in the
    spacecraft's orbital frame (the one the models fly).
    """
    if orbit.eccentricity == 0.0:
        return cw_position(t, np.zeros(3), np.asarray(velocity, dtype=float), orbit.rate)
    return kepler_drift(t, velocity, semi_major_axis=orbit.radius,
                        eccentricity=orbit.eccentricity, mu=orbit.mu,
                        true_anomaly=orbit.true_anomaly)


class _Variables(dict):
    """The variables of a run; the positions in the orbital frame come on first access."""

    def __init__(self, values: dict, t: np.ndarray, plant: Plant, orbit) -> None:
        super().__init__(values)
        self._t, self._plant, self._orbit = t, plant, orbit

    def __missing__(self, key: str) -> np.ndarray:
        if key not in _POSITION_VARIABLES:
            raise KeyError(key)
        self.fill()
        return dict.__getitem__(self, key)

    def fill(self) -> None:
        """Compute the relative vector, the centre of mass and both bodies, m."""
        if "x" in self.keys():
            return
        L, th, ph = self["length"], self["pitch"], self["roll"]
        p = self._plant
        with np.errstate(all="ignore"):
            rel = np.stack([L * np.cos(ph) * np.cos(th), L * np.cos(ph) * np.sin(th),
                            L * np.sin(ph)])
            centre = centre_drift(self._t, p.separation_velocity, self._orbit)
            lower, upper = body_positions(centre, rel, p.mass_lower, p.mass_upper)
        for i, axis in enumerate("xyz"):
            self[axis] = rel[i]
            self["centre_" + axis] = centre[i]
            self["upper_" + axis] = upper[i]
            self["lower_" + axis] = lower[i]

    def __contains__(self, key: object) -> bool:
        return dict.__contains__(self, key) or key in _POSITION_VARIABLES


@dataclass(frozen=True)
class Trajectory:
    """A simulated deployment and free phase, with the design it flew.

    Variables are also attributes: ``traj.length``, ``traj.tension``, ...

    Attributes
    ----------
    scenario : Scenario
        What was simulated (including ``[initial_errors]``, ``[reel]``, ``[control]``).
    design : Design
        The law whose reel program was flown (its programs are
        :attr:`design_programs`).
    model : str
        Name of the dynamics model asked for (a key of :data:`MODELS`).
    compensated : bool or None
        Whether the reel paid out the compensated unstretched length
        ``l = L / (1 + T / EF)`` (True) or ``l = L`` (False); None for the rigid model.
    damping : float
        Viscous damping coefficient of the cable stretch rate, N s/m.
    time : ndarray, shape (m,)
        Sample times, s; the deployment ends at a sample (``T_F``).
    states : dict of str to ndarray
        The flown model's own integrated state by name (units in ``state_units``).
    state_units : dict of str to str
        Unit of each state.
    variables : dict of str to ndarray
        The common view: ``length`` m, ``length_rate`` m/s, ``pitch`` rad,
        ``spin_rate`` rad/s, ``roll`` rad, ``roll_rate`` rad/s, ``tension`` N,
        ``reel_length`` (paid out; the rigid model's prescribed length) m,
        ``reel_command`` m, ``tracking_error`` (command minus paid out) m,
        ``reel_speed`` m/s, ``speed_saturated`` and ``accel_saturated`` (bool),
        ``clearance`` from the spacecraft to the tether m; on first access also the
        relative vector ``x, y, z`` m in the orbital frame, the centre of mass
        ``centre_*``, the upper (``upper_*``, up at push-off) and lower body
        (``lower_*``) relative to the spacecraft, m.
    nsteps, nfev : int
        Accepted steps and right-hand-side evaluations of the integrator.
    status : int
        0 success; else see ``message``.
    slack_events : int
        Times the model's monitor went from > 0 to <= 0 (the cable went slack).
    first_slack_time : float
        Time of the first, s (NaN when none).
    rtol, atol : float
        Tolerances of the integration.
    separation_direction : tuple of float
        Unit vector of the nominal separation velocity (orbital frame).
    elapsed : float
        Wall-clock time of the integration (with the re-planning in closed loop), s.
    notes : list of str
        What is worth knowing about how the run was flown.
    mode : str
        ``"open"`` or ``"closed"`` (re-planning).
    flown_model : str
        The model integrated: ``model``, or ``elastic_reel`` when the reel is modelled.
    reel_model : bool
        Whether the reel servo was modelled.
    plant : Plant or None
        The hardware and push-off flown (:mod:`tetherdeploy.hardware`).
    report : ClosedLoopReport or None
        What re-planning did (closed loop only).
    design_length : ndarray or None
        The designed length at ``time`` that the run is judged against, m (NaN after
        the deployment): that of :attr:`target_design` when there is one.
    law : str
        The law flown, one of :data:`LAWS`.
    target_design : Design or None
        The law of the scenario's own cable when another was flown (``law =
        "massless"``): the summary's ``design_final_length`` and the misses are its.
    flight : tuple or None
        ``(model, params, table)`` flown: the model integrated, its parameters at
        push-off and the design's command table (the invariants are the model's).
    """

    scenario: Scenario
    design: Design
    model: str
    compensated: bool | None
    damping: float
    time: np.ndarray
    states: dict
    state_units: dict
    variables: dict
    nsteps: int
    nfev: int
    status: int
    slack_events: int
    first_slack_time: float
    rtol: float
    atol: float
    separation_direction: tuple = (0.0, 0.0, 1.0)
    elapsed: float = 0.0
    notes: list = field(default_factory=list)
    mode: str = "open"
    flown_model: str = ""
    reel_model: bool = False
    plant: Plant | None = None
    report: ClosedLoopReport | None = None
    design_length: np.ndarray | None = None
    law: str = "cable"
    target_design: Design | None = None
    flight: tuple | None = field(default=None, repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.plant is not None and not isinstance(self.variables, _Variables):
            object.__setattr__(self, "variables", _Variables(
                self.variables, self.time, self.plant, flown_orbit(self.scenario, self.plant)))

    def __getattr__(self, name: str) -> np.ndarray:
        variables = self.__dict__.get("variables", {})
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return variables[name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def message(self) -> str:
        """The integrator's sentence for ``status``."""
        return STATUS_MESSAGES.get(self.status, f"unknown status {self.status}")

    @property
    def deployment(self) -> np.ndarray:
        """Mask of the samples of the deployment, ``t <= T_F``."""
        return self.time <= self.scenario.deployment.duration

    @property
    def free_phase(self) -> np.ndarray:
        """Mask of the samples after the deployment, ``t > T_F`` (reel stopped)."""
        return self.time > self.scenario.deployment.duration

    @property
    def design_programs(self) -> dict[str, np.ndarray]:
        """The design's ``length``, ``length_rate``, ``pitch``, ``spin_rate``,
        ``tension`` and ``reel_length`` at ``time`` (NaN after the deployment).

        Interpolated (quintic Hermite) from the design's samples and their closed-form
        derivatives: within 1e-12 m on the length, 1e-10 rad/s on the spin rate and
        1e-7 N on the tension of the closed form.
        """
        if "design_programs" not in self._cache:
            self._cache["design_programs"] = _design_programs_at(
                self.design, self.time, self.deployment)
        return self._cache["design_programs"]

    def _flown(self) -> tuple:
        """Return ``(model, Y, params, table)`` of the flight (Y rebuilt from states)."""
        spec, params, table = self.flight
        Y = np.column_stack([self.states[n] for n in spec.state_names])
        return spec, Y, params, table

    def angular_momentum(self) -> np.ndarray:
        """Return the angular momentum about the orbit normal at the samples, kg m^2/s.

        The model's (:meth:`~tetherdeploy.core.models.protocol.Model.angular_momentum_at`):
        the inertial angular momentum of the whole system about its centre of mass,
        ``K = m* L^2 cos^2(phi) (omega + theta')`` for the two bodies of a massless
        cable (docs/method.md, in 3-D), the sum over the nodes of the chain; conserved
        without gravity (``mu = 0``).
        """
        if self.flight is None:  # a trajectory built by hand: the two-body formula
            return spherical_angular_momentum(self.variables, self.scenario.orbit.rate,
                                              self._reduced_mass)
        spec, Y, params, table = self._flown()
        return spec.angular_momentum_at(self.time, Y, params, table, self.variables)

    def jacobi_integral(self) -> np.ndarray:
        """Return the Jacobi-like energy of the relative motion at the samples, J.

        The model's (:meth:`~tetherdeploy.core.models.protocol.Model.jacobi_integral_at`):
        for two bodies ``m* [|v|^2 / 2 - 3 omega^2 x^2 / 2 + omega^2 z^2 / 2] + EF (L -
        l)^2 / (2 l)`` with ``v`` the velocity in the orbital frame and the spring term
        only while taut (none for the rigid model); for the chain the sum over its nodes
        and segments. Conserved while the unstretched length is constant and the cable
        undamped (the free phase).
        """
        if self.flight is None:  # a trajectory built by hand: the two-body formula
            EF = self.plant.axial_stiffness if self.plant else \
                self.scenario.tether.axial_stiffness
            return spherical_jacobi_integral(self.variables, self.scenario.orbit.rate,
                                             self._reduced_mass, EF)
        spec, Y, params, table = self._flown()
        return spec.jacobi_integral_at(self.time, Y, params, table, self.variables)

    @property
    def _reduced_mass(self) -> float:
        if self.plant is not None:
            return self.plant.reduced_mass
        m = self.scenario.tether.end_mass
        return reduced_mass(m, m)

    def _design_length(self) -> np.ndarray:
        if self.design_length is not None:
            return self.design_length
        if self.target_design is not None:
            return _design_programs_at(self.target_design, self.time,
                                       self.deployment)["length"]
        return self.design_programs["length"]

    @property
    def _target_final_length(self) -> float:
        """The final length the run is judged against, m (the scenario's own law)."""
        return float((self.target_design or self.design).scalars["final_length"])

    def numbers(self) -> dict[str, float]:
        """Return the numbers of the run that a Monte Carlo study keeps.

        The keys and units of :data:`RUN_SUMMARY_UNITS`: those of ``simulate --json``
        (same definitions, same samples) and what the reel and the re-planning did.
        """
        if "numbers" in self._cache:
            return dict(self._cache["numbers"])
        s = self.scenario
        t = self.time
        v = self.variables
        out, recedes = run_numbers(
            t, v, self._design_length(), duration=s.deployment.duration,
            turns=s.deployment.turns, final_length=self._target_final_length,
            slack_events=self.slack_events, first_slack_time=self.first_slack_time,
            keep_out_radius=s.spacecraft.keep_out_radius)
        # One compiled pass (a constant given as a scalar counts at every sample).
        reel = [np.broadcast_to(np.asarray(v[k]), t.shape)
                for k in ("tracking_error", "reel_speed", "speed_saturated", "accel_saturated")]
        (out["reel_tracking_error"], out["reel_tracking_error_time"], out["max_reel_speed"],
         out["reel_speed_saturated"], out["reel_accel_saturated"]) = reel_reductions(
            t, reel[0], reel[1], v["length"], reel[2], reel[3])
        rep = self.report
        out["replans"] = rep.replans if rep else 0
        out["replans_rejected"] = rep.rejected if rep else 0
        out["first_rejected_time"] = rep.first_rejected_time if rep else math.nan
        out["final_spin_target"] = (rep.final_spin_target if rep
                                    else float(s.deployment.final_spin_rate))
        out["nsteps"] = self.nsteps
        out["status"] = self.status
        self._cache["numbers"] = out
        self._cache["recedes"] = recedes
        return dict(out)

    def summary(self) -> dict[str, Any]:
        """Return the ``simulate --json`` dictionary (SI units, see the keys' units in
        :data:`SIMULATION_SUMMARY_UNITS` and :data:`REEL_SUMMARY_UNITS`).

        Amplitudes and ripples are half the peak-to-peak range over the free phase;
        ``max_length_deviation`` is the largest ``|L - L_design|`` during deployment;
        ``misses`` lists, one sentence each, how the run misses the design (empty when
        it follows it: ``follows_design``), ``notes`` what else is worth knowing. The
        reel keys (``reel_tracking_error``, ``reel_saturated``, ``replans``) are there
        when the reel model or the closed loop is flown.
        """
        s = self.scenario
        t = self.time
        v = self.variables
        numbers = self.numbers()
        recedes = self._cache["recedes"]
        ok = np.isfinite(v["length"])
        if ok.all():  # the free phase is the tail of the samples: a view, not a copy
            sel = slice(int(np.searchsorted(t, s.deployment.duration, side="right")), None)
        else:
            sel = self.free_phase & ok
        numbers["spin_ripple_frequency"] = (dominant_frequency(t[sel], v["spin_rate"][sel])
                                            if t[sel].size else math.nan)
        numbers["design_final_length"] = self._target_final_length
        numbers["design_final_spin_rate"] = s.deployment.final_spin_rate
        numbers["reel_saturated"] = bool(numbers["reel_speed_saturated"]
                                         or numbers["reel_accel_saturated"])
        numbers["recontact"] = bool(numbers["recontact"])
        out: dict[str, Any] = {
            "model": self.model,
            "mode": self.mode,
            "flown_model": self.flown_model or self.model,
            "law": self.law,
            "compensated": self.compensated,
            "damping": self.damping,
            "t_end": float(t[-1]),
            **{k: numbers[k] for k in SIMULATION_SUMMARY_UNITS},  # in the documented order
        }
        if self.reel_model or self.mode == "closed":
            out.update({k: numbers[k] for k in REEL_SUMMARY_UNITS})
        if self.flight is not None:  # the model's own keys (the chain's deflection, m)
            out.update(self.flight[0].extra_summary(v))
        elif "transverse_deflection" in v:
            out["max_transverse_deflection"] = float(np.nanmax(v["transverse_deflection"]))
        out.update({"status": int(self.status), "message": self.message,
                    "nsteps": int(self.nsteps), "nfev": int(self.nfev)})
        misses, notes = self._sentences(out, numbers, recedes)
        out["follows_design"] = not misses
        out["misses"] = misses
        out["notes"] = notes
        return out

    def _sentences(self, out: dict, numbers: dict, recedes: bool) -> tuple[list, list]:
        """Return one sentence per way the run misses the design, and the notes."""
        s = self.scenario
        t, v = self.time, self.variables
        tol = LENGTH_TOLERANCE
        misses = []
        if out["status"] != 0:
            done = t[np.isfinite(v["length"])]
            reached = float(done[-1]) if done.size else 0.0
            misses.append(f"the integration stopped after t = {reached:.4g} s: {out['message']}")
        if out["slack_events"]:
            misses.append(slack_sentence(out))
        radius = s.spacecraft.keep_out_radius
        if out["recontact"]:
            misses.append(
                f"recontact: the tether comes back within {out['min_clearance']:.4g} m of "
                f"the spacecraft at t = {out['min_clearance_time']:.3f} s, inside "
                f"spacecraft.keep_out_radius = {radius:g} m (it left it at t = "
                f"{out['keep_out_exit_time']:.3f} s)")
        elif out["status"] == 0 and not np.isfinite(out["keep_out_exit_time"]):
            misses.append(
                f"the tether never leaves spacecraft.keep_out_radius = {radius:g} m "
                f"(the clearance reaches {np.nanmax(v['clearance']):.4g} m by "
                f"t = {t[-1]:.4g} s)")
        if abs(out["final_length_error"]) > tol:
            misses.append(
                f"the final length {out['final_length_mean']:.6f} m misses the designed "
                f"{out['design_final_length']:.6f} m by {out['final_length_error'] * 1e3:+.3f} mm"
                f" (tolerance {tol * 1e3:g} mm)"
            )
        if out["final_length_amplitude"] > tol:
            misses.append(
                f"after deployment the length oscillates by +-"
                f"{out['final_length_amplitude'] * 1e3:.3f} mm (tolerance {tol * 1e3:g} mm)"
            )
        closed = self.mode == "closed"
        notes = list(self.notes)
        deviation = (f"the length leaves the design by up to "
                     f"{out['max_length_deviation'] * 1e3:.3f} mm at t = "
                     f"{out['max_length_deviation_time']:.3f} s")
        if out["max_length_deviation"] > tol:
            if closed:  # re-planning leaves the nominal program on purpose
                notes.append(f"re-planning from the measured state: {deviation}")
            else:
                misses.append(f"during deployment {deviation} (tolerance {tol * 1e3:g} mm)")
        # The closed loop aims at the spin its plans allow (hold = "length": the spin
        # that the measured angular momentum gives at L_F); the open loop at wF.
        target = numbers["final_spin_target"] if closed else out["design_final_spin_rate"]
        spin_error = out["spin_rate_mean"] - target
        what = "re-planned target" if closed else "designed"
        if abs(spin_error) > SPIN_RATE_TOLERANCE:
            misses.append(
                f"the spin rate after deployment is {out['spin_rate_mean']:.6g} rad/s, "
                f"{spin_error:+.3g} rad/s from the {what} {target:.6g}"
                f" rad/s (tolerance {SPIN_RATE_TOLERANCE:g} rad/s)"
            )
        if closed and abs(target - out["design_final_spin_rate"]) > SPIN_RATE_TOLERANCE:
            notes.append(
                f"the final spin is {target:.6g} rad/s, not the designed "
                f"{out['design_final_spin_rate']:g} rad/s: with control.hold = "
                f"{s.control.hold!r} angular momentum sets it (the reel cannot change it), "
                "so the push-off errors moved it")
        if closed and abs(out["pitch_error_at_end"]) > PITCH_TOLERANCE:
            misses.append(
                f"the pitch at T_F is {out['pitch_error_at_end']:+.3g} rad from 2 pi n "
                f"(tolerance {PITCH_TOLERANCE:g} rad with re-planning)")
        if out["status"] == 0 and not all(
            np.isfinite(out[k]) for k in ("final_length_mean", "spin_rate_mean")
        ):
            misses.append("the run produced non-finite results")
        if numbers["reel_speed_saturated"]:
            misses.append(
                f"the reel cannot follow: its speed limit reel.max_speed = "
                f"{s.reel.max_speed:g} m/s saturates from t = "
                f"{_first_time(t, v['speed_saturated']):.3f} s")
        if numbers["reel_accel_saturated"]:
            misses.append(
                f"the reel cannot follow: its acceleration limit reel.max_accel = "
                f"{s.reel.max_accel:g} m/s^2 saturates from t = "
                f"{_first_time(t, v['accel_saturated']):.3f} s")
        rep = self.report
        if numbers["replans_rejected"]:
            misses.append(
                f"re-planning could not respect the reel speed limit "
                f"{min(s.reel.max_speed, s.limits.max_reel_speed):g} m/s: "
                f"{numbers['replans_rejected']} plan(s) refused, first at t = "
                f"{numbers['first_rejected_time']:.3f} s (largest demand "
                f"{rep.max_rejected_speed:.4g} m/s); the plan in force was flown instead")

        if self.reel_model and numbers["reel_tracking_error"] > tol:
            lag = self.plant.reel_lag if self.plant else s.reel.lag
            notes.append(
                f"the reel lags the command by up to "
                f"{numbers['reel_tracking_error'] * 1e3:.3f} mm at t = "
                f"{numbers['reel_tracking_error_time']:.3f} s (lag {lag:g} s, dead band "
                f"{s.reel.dead_band:g} m)")
        if rep is not None:
            cfg_stop = s.deployment.duration - (rep.last_replan_time if rep.replans else 0.0)
            notes.append(
                f"re-planned {numbers['replans']} times at {s.control.replan_rate:g} Hz, the "
                f"last at t = {rep.last_replan_time:.2f} s ({cfg_stop:.2f} s before the end"
                f" of the deployment); final spin target {numbers['final_spin_target']:.6g} "
                f"rad/s (hold = {s.control.hold})")
        if recedes and np.isfinite(out["min_clearance"]):
            notes.append(
                "the clearance grows throughout the run: the tether never turns back "
                f"towards the spacecraft (min_clearance is where it left "
                f"spacecraft.keep_out_radius = {radius:g} m, at t = "
                f"{out['keep_out_exit_time']:.3f} s)"
            )
        roll_max = out["max_roll"]
        singular = (MODELS[self.model].capabilities.spherical_singularity
                    if self.model in MODELS else True)
        if singular and roll_max > ROLL_WARNING:
            notes.append(
                f"the roll reaches {math.degrees(roll_max):.1f} deg: the spherical "
                "coordinates are singular at 90 deg; the cartesian model has no such point"
            )
        if out["max_tension"] > s.limits.max_tension:
            k = int(np.nanargmax(v["tension"]))
            notes.append(
                f"the tension reaches {out['max_tension']:.6g} N at t = {t[k]:.3f} s, above "
                f"limits.max_tension = {s.limits.max_tension:g} N: the cable would snap"
            )
        L = v["length"]
        if np.isfinite(L).any() and np.nanmin(L) < 0.5 * s.deployment.initial_length:
            k = int(np.nanargmin(L))
            notes.append(
                f"the bodies come within {L[k]:.4g} m of each other at t = {t[k]:.3f} s "
                "(the tether collapses or wraps)"
            )
        return misses, notes

    def to_xarray(self):
        """Return the trajectory as an xarray Dataset (time in s, units in attributes).

        Write it with ``.to_netcdf(path, engine="h5netcdf")``.
        """
        import xarray as xr

        data = {}
        for name, values in self.states.items():
            data["state_" + name] = ("time", values, {"units": self.state_units[name]})
        if isinstance(self.variables, _Variables):
            self.variables.fill()
        for name, values in self.variables.items():
            if np.asarray(values).dtype == bool:
                values = np.asarray(values, dtype=np.int8)
            data[name] = ("time", values, {"units": _VARIABLE_UNITS.get(name, "1")})
        for name, values in self.design_programs.items():
            data["design_" + name] = ("time", values, {"units": _VARIABLE_UNITS[name]})
        ds = xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"})})
        for key, value in self.summary().items():
            if isinstance(value, bool) or value is None:
                value = "none" if value is None else int(value)
            elif isinstance(value, list):
                value = "\n".join(value)
            ds.attrs[key] = value
            units = {**SIMULATION_SUMMARY_UNITS, **REEL_SUMMARY_UNITS}
            if key in units:
                ds.attrs[key + "_units"] = units[key]
        ds.attrs["rtol"] = self.rtol
        ds.attrs["atol"] = self.atol
        ds.attrs["separation_direction"] = np.asarray(self.separation_direction)
        ds.attrs["scenario"] = self.scenario.to_toml()
        return ds


def _first_time(t: np.ndarray, flags: np.ndarray) -> float:
    k = np.flatnonzero(flags)
    return float(t[k[0]]) if k.size else math.nan


def _design_programs_at(d: Design, t: np.ndarray, dep: np.ndarray) -> dict:
    """Return the design's programs of :data:`_DESIGN_COMPARED` at ``t`` (NaN after T_F).

    Interpolated (quintic Hermite) from the design's samples and their closed-form
    derivatives rather than re-evaluated in closed form: within 1e-12 m on the length,
    1e-10 rad/s on the spin rate and 1e-7 N on the tension, at a tenth of the cost.
    The tension is the design's own: the paper's (20) for a massless cable, the tension
    program of the law with cable mass (at the deployer) for a cable with mass.
    """
    P = d.programs
    massive = d.scenario.tether.linear_density > 0.0
    programs = [
        (P["length"], P["length_rate"], P["length_accel"]),
        (P["pitch"], P["spin_rate"], P["spin_accel"]),
        (P["reel_length"], P["reel_speed"], P["reel_accel"]),
    ]
    if massive or d.scenario.orbit.eccentricity > 0.0:  # the law's own tension: (20)
        # holds for a massless cable in a circular orbit only
        programs.append((P["tension"], P["tension_rate"], gradient(P["tension_rate"], d.t)))
    table, grid = build_table(d.t, programs)
    inside = t[dep]
    L, Ld, Ldd = programs_at(table, grid, 0, inside)
    th, thd, _ = programs_at(table, grid, 6, inside)
    reel = programs_at(table, grid, 12, inside)[0]
    if massive:
        T = programs_at(table, grid, 18, inside)[0]
    else:
        omega = d.scenario.orbit.rate
        m = d.scenario.tether.end_mass
        # docs/method.md, "Feedforward law, as implemented": the paper's (20) in the plane.
        T = reduced_mass(m, m) * (
            -Ldd + L * ((omega + thd) ** 2 + 3 * omega**2 * np.cos(th) ** 2 - omega**2))
    out = {}
    for k, values in zip(_DESIGN_COMPARED, (L, Ld, th, thd, T, reel), strict=True):
        a = np.full(t.size, np.nan)
        a[dep] = values
        out[k] = a
    return out


def simulate(
    scenario: Scenario,
    options: FlightOptions | None = None,
    *,
    errors: Mapping[str, float] | None = None,
    seed: int | np.random.Generator = 0,
    progress: ProgressCallback | bool | None = None,
    **settings: Any,
) -> Trajectory:
    """Simulate the deployment of ``scenario`` under its designed reel program.

    The run starts at push-off from the nominal state plus ``scenario.initial_errors``
    (and ``errors``), flies the deployment for ``T_F`` seconds as the scenario says
    (``[reel]``, ``[control]``) and continues with the reel stopped until ``t_end``.

    The settings (``model`` to ``law``, "Other Parameters") are the fields of
    :class:`FlightOptions`: one object ``options``, or keywords (that replace its
    fields).

    Parameters
    ----------
    scenario : Scenario
    options : FlightOptions, optional
        The settings of the flight as one object (default: the keywords below).
    errors : mapping, optional
        Dispersed hardware errors, as a Monte Carlo run samples them: keys and units of
        :data:`tetherdeploy.hardware.ERROR_KEYS` (``spin_rate`` relative, ``stiffness``
        relative, ``mass_mismatch``, ``reel_lag`` s, ...).
    seed : int or numpy.random.Generator
        Source of the closed loop's measurement noise (``[control] noise_*``).
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate` of the simulated
        time, s, over ``[0, t_end]`` (stage ``"simulate (MODEL model)"``): at the start
        (while the model is compiled on its first use), after each leg of the ``beads``
        model (between node insertions; the free phase is one leg) and at the end;
        True: the command line's :class:`~tetherdeploy.progress.ProgressReporter`.
        Default none.
    **settings
        The fields of :class:`FlightOptions` as keywords (below, "Other Parameters").

    Other Parameters
    ----------------
    model : str
        A name of :data:`MODELS` (``rigid``, ``elastic``, ``cartesian``,
        ``elastic_reel``, ``beads``).
        ``rigid``: the paper's model, length prescribed by the design, tension the
        constraint force; ``elastic``: the length is a state and the cable a
        unilateral spring paid out by the reel (through the reel model of ``[reel]``
        when that is not ideal); ``cartesian``: the elastic physics in the Hill-frame
        relative vector, free of the roll singularity; ``elastic_reel``: ``elastic``
        with the reel model always on.
    t_end : float, optional
        End of the run, s, at least ``deployment.duration`` (default twice it).
    compensate : bool
        Pay out the compensated unstretched length ``l = L / (1 + T / EF)`` (default)
        or ``l = L``, to show what skipping the compensation does (refused for the rigid
        model, which has no stretch, and in closed loop).
    damping : float
        Viscous material damping ``c`` of the cable, N s/m: the tension gains
        ``c (L' - l')`` while the cable is taut (the total is clipped at zero).
    rtol, atol : float
        Tolerances of the integrator (as in ``scipy.integrate.solve_ivp``).
    samples : int or {"summary", "fine"}, optional
        Output samples over ``[0, t_end]``. The default (``"summary"``) is what the
        summary needs: 32 per turn of the spin and 8 per period of the axial
        oscillation of the elastic cable; ``"fine"`` doubles the axial resolution for
        plots and files (at most 400001 either way).
    design : Design, optional
        A design of this scenario to reuse; designed here by default.
    separation_direction : sequence of 3 floats
        Direction of the separation velocity ``v0`` of the centre of mass in the
        orbital frame (default the orbit normal, the spin axis).
    max_steps : int
        Integrator step budget; reaching it is reported, not raised.
    replan_stop : float
        Closed loop: no re-planning in the last ``replan_stop`` seconds of the
        deployment, s (:data:`REPLAN_STOP`).
    length_rate : {"plan", "measured"}
        Closed loop: initial length rate of a re-plan (see
        :mod:`tetherdeploy.core.closed_loop`).
    length_source : {"reel", "measured"}
        Closed loop: initial length of a re-plan.
    ignore_cable_mass : bool
        Fly a massive cable (``tether.linear_density > 0``) in a massless model anyway,
        to measure what the massless approximation costs (a note says so); refused by
        default. The ``beads`` model carries the cable's mass.
    law : {"cable", "massless"}
        The law whose reel program (and push-off) is flown: ``"cable"`` (default) the
        law of the scenario's own cable; ``"massless"`` the law designed as if the cable
        had no mass (the scenario with ``tether.linear_density = 0``), flown on the real
        cable in the ``beads`` model, to measure what the massless law costs. The run
        is judged against the scenario's own law (``design_final_length``, the misses)
        and ``deployment.final_spin_rate``; a note says which law was flown. Refused
        on a massless cable and in the massless models (it would change nothing). A
        given ``design`` must then be one of the massless scenario.

    Returns
    -------
    Trajectory

    Raises
    ------
    ScenarioError
        For an unknown model, a bad ``t_end``, tolerance, damping, sample count,
        direction or error, non-finite initial errors, a design of another scenario,
        a ``law`` that changes nothing, or a setting the model cannot honour (a reel
        or a closed loop on ``rigid`` or ``cartesian``, closed-loop keys in an open-loop
        run).
    SingularLawError
        When the law of the scenario is singular (no design exists).

    References
    ----------
    .. [1] docs/method.md; the paper's simulation of Fig. 12 and Fig. 13.
    """
    plan = prepare_flight(scenario, options, **settings)
    rng = seed if isinstance(seed, np.random.Generator) else None
    if rng is None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ScenarioError(f"seed = {seed!r} is not allowed: expected an integer >= 0")
        rng = np.random.default_rng(int(seed))
    return fly(plan, errors, noise_rng=rng, progress=progress)
