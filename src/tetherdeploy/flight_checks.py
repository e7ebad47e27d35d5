"""What a flight refuses: the checks of its inputs against the model's capabilities.

Every refusal is a one-line :class:`~tetherdeploy.errors.ScenarioError` naming the key,
its value and what is allowed; what a model cannot honour comes from its declared
capabilities (:mod:`tetherdeploy.core.models`), never from its name.

Part of the flight path behind :func:`tetherdeploy.simulation.simulate`.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from tetherdeploy.core import models as _models
from tetherdeploy.core.models.protocol import Model
from tetherdeploy.errors import ScenarioError
from tetherdeploy.hardware import Plant
from tetherdeploy.laws import TENSION_LAWS
from tetherdeploy.scenario import Control, Scenario

__all__ = [
    "LAWS",
    "MAX_REPLANS",
    "MODELS",
    "PITCH_TOLERANCE",
    "REPLAN_STOP",
    "ROLL_WARNING",
    "SPIN_RATE_TOLERANCE",
    "check_t_end",
    "flight_orbit_problem",
    "flown_orbit",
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


#: The closed-loop settings of ``[control]``: an open-loop run cannot honour them.
_CLOSED_LOOP_KEYS = ("hold", "replan_rate", "noise_pitch", "noise_spin_rate",
                     "noise_length", "noise_length_rate")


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
