"""Scenario: frozen parameter dataclasses, TOML in and out, validation.

A scenario is a set of sections (``[tether]``, ``[orbit]``, ``[deployment]``,
``[limits]``, ``[initial_errors]``), each a frozen dataclass whose fields carry their
unit and their allowed range in the field metadata. Every value is checked when the
scenario is built, so a :class:`Scenario` that exists is a valid one; a bad value
raises :class:`~tetherdeploy.errors.ScenarioError` naming the key, the value (at most
:data:`ECHO_LIMIT` characters of it) and what is allowed.

A number must pass its constraint (``positive``, ``nonnegative``, ...) and, when finite
and nonzero, lie within its key's physical bounds (``metadata["low"]``,
``metadata["high"]``; lengths from 1e-6 m, masses from 1e-9 kg, ...); a subnormal
number is refused for every key. ``metadata["allowed"]`` (:func:`key_allowed`) says it
in words, for messages and the scenario reference. An unknown key gets "did you mean".
A TOML file's values must have their keys' types (:meth:`Scenario.from_dict`); text
read from the command line (``--set``) is read as a number where one goes.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from tetherdeploy.errors import ScenarioError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The smallest positive normal float: a nonzero magnitude below it is subnormal (1e-320
#: reads as a number but divides to inf) and is refused for every key.
_NORMAL_MIN = sys.float_info.min
#: The largest finite float.
_FLOAT_MAX = sys.float_info.max
#: At most this many characters of a refused value are echoed in a message.
ECHO_LIMIT = 60

#: Constraint name -> (predicate, description of what is allowed). A value passes its
#: constraint and, where finite and nonzero, the key's magnitude bounds ``[low, high]``.
_CHECKS = {
    "positive": (lambda v: math.isfinite(v) and v > 0, "a finite number > 0"),
    "nonnegative": (lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0"),
    "real": (lambda v: math.isfinite(v), "a finite number"),
    "positive_or_inf": (lambda v: not math.isnan(v) and v > 0, "a number > 0 (inf allowed)"),
    "count": (lambda v: math.isfinite(v) and v == int(v) and v >= 1, "an integer >= 1"),
    "eccentricity": (lambda v: math.isfinite(v) and 0 <= v < 1, "a number >= 0 and < 1"),
}


def echo(value: Any, limit: int = ECHO_LIMIT) -> str:
    """Return ``repr(value)`` for a message, at most about `limit` characters.

    A longer text is cut with an ellipsis and its length: a 20 MB value is never
    echoed whole.
    """
    try:
        text = repr(value)
    except RecursionError:  # a value nested beyond Python's recursion limit
        return f"<a {type(value).__name__} nested too deep to show>"
    if len(text) <= limit:
        return text
    return f"{text[:limit - 10]}...{text[-6:]} ({len(text)} characters)"


def _allowed_text(check: str, low: float, high: float) -> str:
    """Return, in words, what a numeric field of constraint `check` allows."""
    if check == "count":
        return f"an integer from {int(low)} to {int(high)}"
    if low <= _NORMAL_MIN and high >= _FLOAT_MAX:
        return _CHECKS[check][1]
    if high >= _FLOAT_MAX:
        span = f"a number >= {low:g}"
    elif low <= _NORMAL_MIN:
        span = f"a number > 0 and <= {high:g}"
    else:
        span = f"a number from {low:g} to {high:g}"
    if check == "positive":
        return span
    if check == "nonnegative":
        return f"0, or {span}"
    if check == "positive_or_inf":
        return f"inf, or {span}"
    return f"0, or {span} in magnitude (either sign)"


def _param(default: float, unit: str, doc: str, check: str = "real", *,
           low: float = _NORMAL_MIN, high: float = _FLOAT_MAX) -> Any:
    """Declare a numeric scenario field: unit, meaning, constraint and magnitude bounds.

    Parameters
    ----------
    default : float
        The default value, in `unit`.
    unit : str
        The SI unit (``"1"``: dimensionless).
    doc : str
        What the value is, a few words.
    check : str
        The constraint, a key of :data:`_CHECKS`.
    low, high : float
        The physical bounds of a finite nonzero value's magnitude, in `unit` (default:
        any normal float; subnormal numbers are always refused).
    """
    return field(default=default, metadata={
        "unit": unit, "doc": doc, "check": check, "low": low, "high": high,
        "allowed": _allowed_text(check, low, high)})


def _choice(default: str, choices: tuple[str, ...], doc: str) -> Any:
    """Declare a scenario field that takes one of a few words."""
    return field(default=default, metadata={
        "unit": "", "doc": doc, "check": "choice", "choices": choices,
        "allowed": "one of " + ", ".join(repr(c) for c in choices)})


def _epoch(default: str, doc: str) -> Any:
    """Declare a scenario field holding a UTC date and time in ISO 8601."""
    return field(default=default, metadata={
        "unit": "UTC", "doc": doc, "check": "epoch",
        "allowed": "a UTC date and time in ISO 8601, e.g. '2026-03-20T12:00:00Z' (no offset "
                   "but Z or +00:00; no leap second)"})


def parse_epoch(key: str, value: Any):
    """Return the UTC ``datetime`` of an ISO 8601 text, or raise a ScenarioError naming `key`.

    A text without an offset is read as UTC; ``Z`` and ``+00:00`` are UTC; any other
    offset is refused (the key is a UTC epoch), and so is a leap second (``:60``).
    """
    from datetime import datetime, timezone

    allowed = _epoch("", "").metadata["allowed"]
    text = value.strip() if isinstance(value, str) else None
    try:
        if text is None or len(text) > 64:
            raise ValueError
        when = datetime.fromisoformat(text[:-1] + "+00:00" if text.endswith(("Z", "z"))
                                      else text)
    except ValueError:
        raise ScenarioError(f"{key} = {echo(value)} is not allowed: expected {allowed}") \
            from None
    offset = when.utcoffset()
    if offset is not None and offset.total_seconds() != 0:
        raise ScenarioError(f"{key} = {echo(value)} is not allowed: its offset is not UTC; "
                            f"expected {allowed}")
    return when.replace(tzinfo=timezone.utc)


def _distribution(default: str, unit: str, doc: str, *, nonnegative: bool = False) -> Any:
    """Declare a scenario field holding a probability distribution (see uncertainty.py).

    With `nonnegative`, a fixed value, a uniform's low end and a normal's mean must be
    >= 0 (a negative one is refused, not folded).
    """
    allowed = ('a number, "normal(sigma)", "normal(mean, sigma)" or "uniform(low, high)"'
               + (" with no negative value, low end or mean" if nonnegative else ""))
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": "distribution",
                                            "nonnegative": nonnegative, "allowed": allowed})


def _is_number(value: Any) -> bool:
    """True for an int or float (NumPy's included), False for bool, text and the rest."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _refuse(key: str, value: Any, allowed: str, unit: str = "") -> ScenarioError:
    unit = f" ({unit})" if unit and unit != "1" else ""
    try:
        subnormal = 0 < abs(float(value)) < _NORMAL_MIN
    except (TypeError, ValueError, OverflowError):
        subnormal = False
    why = " (a subnormal number, below 2.2e-308)" if subnormal else ""
    return ScenarioError(f"{key} = {echo(value)} is not allowed{why}: expected "
                         f"{allowed}{unit}")


def _validate_number(key: str, f: dataclasses.Field, value: Any) -> None:
    """Refuse a value of a numeric field that is not a number, or out of its bounds."""
    meta = f.metadata
    if not _is_number(value):
        what = "text" if isinstance(value, str) else f"a {type(value).__name__}"
        raise ScenarioError(f"{key} = {echo(value)} is {what}, not a number: expected "
                            f"{meta['allowed']} ({meta['unit']})")
    try:
        v = float(value)
    except OverflowError:
        raise _refuse(key, value, meta["allowed"], meta["unit"]) from None
    predicate, _ = _CHECKS[meta["check"]]
    in_bounds = not math.isfinite(v) or v == 0 or meta["low"] <= abs(v) <= meta["high"]
    if not (predicate(v) and in_bounds):
        raise _refuse(key, value, meta["allowed"], meta["unit"])


def _validate_section(section: str, obj: Any) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{section}.{f.name}"
        kind = f.metadata["check"]
        if kind == "choice":
            if value not in f.metadata["choices"]:
                choices = list(f.metadata["choices"])
                hint = _suggest(str(value), choices) if isinstance(value, str) else ""
                raise ScenarioError(
                    f"{key} = {echo(value)} is not allowed: choose one of "
                    + ", ".join(repr(c) for c in choices) + (f";{hint}" if hint else "")
                )
            continue
        if kind == "epoch":
            parse_epoch(key, value)
            continue
        if kind == "distribution":
            from tetherdeploy.uncertainty import parse_distribution

            if not isinstance(value, str) and not _is_number(value):
                raise ScenarioError(f"{key} = {echo(value)} is not allowed: expected "
                                    f"{f.metadata['allowed']}")
            dist = parse_distribution(key, value)
            if f.metadata["nonnegative"] and dist.a < 0:
                raise ScenarioError(f"{key} = {echo(value)} is not allowed: a negative "
                                    f"{f.metadata['doc']} is not physical; "
                                    f"expected {f.metadata['allowed']}")
            continue
        _validate_number(key, f, value)


@dataclass(frozen=True)
class Tether:
    """The two end bodies and the cable.

    Attributes
    ----------
    end_mass : float
        Mass of each end body, kg: from 1e-9 kg.
    axial_stiffness : float
        Axial stiffness ``EF`` of the cable (Young's modulus times area), N: from 1e-6 N.
    linear_density : float
        Mass of the cable per metre of unstretched length, kg/m (0: the paper's
        massless cable; no subnormal value: the law only multiplies by it, so any normal
        positive density is flown, its effect linear in it). ``end_mass`` is each body's mass at
        push-off; the deployer
        carries the cable not yet paid out (docs/method.md, "A cable with mass").
    segments : int
        Number of segments of the final length in the bead model (``model = "beads"``),
        an integer from 1 to 400 (default 10).
    """

    end_mass: float = _param(10.0, "kg", "each end body", "positive", low=1e-9)
    axial_stiffness: float = _param(2.6e5, "N", "EF", "positive", low=1e-6)
    linear_density: float = _param(0.0, "kg/m", "cable mass per unstretched metre",
                                   "nonnegative")
    segments: int = _param(10, "1", "segments of the final length in the bead model",
                           "count", low=1, high=400)

    def __post_init__(self) -> None:
        _validate_section("tether", self)


@dataclass(frozen=True)
class Orbit:
    """The Kepler orbit of the centre of mass.

    Attributes
    ----------
    radius : float
        Semi-major axis ``a`` of the orbit, m (the radius ``R`` of a circular orbit).
    mu : float
        Gravitational parameter of the central body, m^3/s^2 (0 switches gravity off).
    body_radius : float
        Radius of the central body, m (default the Earth's equatorial radius, WGS 84);
        the orbit, its perigee included, must lie outside it.
    eccentricity : float
        Eccentricity ``e`` of the orbit, in ``[0, 1)`` (default 0: a circle). The law for
        an ellipse is :mod:`tetherdeploy.core.orbit_law`; the designs, simulations and
        studies take a circular orbit so far and refuse ``e > 0``.
    true_anomaly : float
        True anomaly ``nu0`` of the centre of mass at push-off, rad (any finite angle;
        no effect on a circle).
    epoch : str
        UTC date and time of push-off (``t = 0``), ISO 8601 (default J2000,
        ``2000-01-01T12:00:00Z``): the time origin of exported files.
    inclination : float
        Inclination of the orbit to the EME2000 equator (J2000 mean equator and
        equinox), rad (any finite angle). Only exported ephemerides (``export --oem``)
        use the orientation: the relative motion does not depend on it.
    raan : float
        Right ascension of the ascending node in EME2000, rad (any finite angle).
    argument_of_periapsis : float
        Angle from the ascending node to the periapsis, rad (any finite angle); the
        centre of mass is at ``argument_of_periapsis + true_anomaly`` from the node at
        push-off (on a circle, where the periapsis is only a reference direction).
    """

    radius: float = _param(7.0e6, "m", "semi-major axis (a circle's radius)", "positive")
    mu: float = _param(3.986004418e14, "m^3/s^2", "gravitational parameter", "nonnegative")
    body_radius: float = _param(6378137.0, "m", "radius of the central body", "positive")
    eccentricity: float = _param(0.0, "1", "eccentricity (0: a circle)", "eccentricity")
    true_anomaly: float = _param(0.0, "rad", "true anomaly at push-off")
    epoch: str = _epoch("2000-01-01T12:00:00Z", "push-off time, ISO 8601")
    inclination: float = _param(0.0, "rad", "inclination (EME2000)")
    raan: float = _param(0.0, "rad", "right ascension of the ascending node (EME2000)")
    argument_of_periapsis: float = _param(0.0, "rad", "argument of periapsis")

    def __post_init__(self) -> None:
        _validate_section("orbit", self)
        if not self.radius > self.body_radius:
            raise ScenarioError(
                f"orbit.radius = {self.radius!r} is not allowed: the orbit lies inside the "
                f"central body (orbit.body_radius = {self.body_radius!r} m); expected a radius"
                f" above orbit.body_radius (m)"
            )
        perigee = self.radius * (1.0 - self.eccentricity)
        if not perigee > self.body_radius:
            raise ScenarioError(
                f"orbit.eccentricity = {self.eccentricity!r} is not allowed with orbit.radius"
                f" = {self.radius!r} m: the perigee, {perigee:.7g} m from the centre, lies "
                f"inside the central body (orbit.body_radius = {self.body_radius!r} m); "
                f"expected an eccentricity below 1 - body_radius / radius = "
                f"{1.0 - self.body_radius / self.radius:.6g}"
            )
        if not math.isfinite(self.rate):
            raise ScenarioError(
                f"orbit.radius = {self.radius!r} is not allowed with orbit.mu = {self.mu!r}:"
                f" the orbital rate sqrt(mu / R^3) overflows; expected a radius for which it"
                f" is finite (m)"
            )

    @property
    def altitude(self) -> float:
        """Altitude of the semi-major axis above ``body_radius``, ``a - body_radius``, m
        (the input key ``orbit.altitude``)."""
        return self.radius - self.body_radius

    @property
    def perigee_altitude(self) -> float:
        """Altitude of the perigee above ``body_radius``, ``a (1 - e) - body_radius``, m."""
        return self.radius * (1.0 - self.eccentricity) - self.body_radius

    @property
    def apogee_altitude(self) -> float:
        """Altitude of the apogee above ``body_radius``, ``a (1 + e) - body_radius``, m."""
        return self.radius * (1.0 + self.eccentricity) - self.body_radius

    @property
    def rate(self) -> float:
        """Orbital angular rate ``omega = sqrt(mu / R^3)``, rad/s (inf if it overflows)."""
        try:
            return math.sqrt(self.mu / self.radius**3)
        except OverflowError:  # R^3 beyond the floats: the same rate without it
            return math.sqrt(self.mu / self.radius) / self.radius
        except ZeroDivisionError:  # R^3 underflows to 0
            return math.inf


@dataclass(frozen=True)
class Deployment:
    """The deployment manoeuvre.

    Attributes
    ----------
    initial_length : float
        Distance between the bodies at push-off ``L0``, m: from 1e-6 m.
    initial_spin_rate : float
        Spin rate relative to the orbital frame at push-off ``w0``, rad/s.
    final_spin_rate : float
        Spin rate relative to the orbital frame at the end ``wF``, rad/s.
    turns : float
        Whole turns ``n_rot`` relative to the orbital frame during deployment (a real
        number in studies).
    duration : float
        Deployment time ``T_F``, s: from 1e-3 s.
    separation_speed : float
        Speed ``v0`` of the centre of mass away from the spacecraft, m/s.
    """

    initial_length: float = _param(4.0, "m", "L0", "positive", low=1e-6)
    initial_spin_rate: float = _param(15.0, "rad/s", "w0, relative to the orbital frame")
    final_spin_rate: float = _param(1.0, "rad/s", "wF, relative to the orbital frame")
    turns: float = _param(70.0, "1", "n_rot, whole turns during deployment")
    duration: float = _param(50.0, "s", "T_F", "positive", low=1e-3)
    separation_speed: float = _param(0.2, "m/s", "v0 of the centre of mass", "nonnegative")

    def __post_init__(self) -> None:
        _validate_section("deployment", self)


@dataclass(frozen=True)
class Limits:
    """What the cable and the reel allow.

    Attributes
    ----------
    retrieval_tolerance : float
        Cable that may be reeled back in and still count as monotone deployment, m.
    min_tension : float
        The tension must stay above this, N.
    max_tension : float
        The tension must stay below this, N (``inf``: no limit).
    max_reel_speed : float
        The reel speed ``|dl/dt|`` must stay below this, m/s (``inf``: no limit).
    max_strain : float
        The cable strain ``T / EF`` must stay below this, dimensionless (default 0.05;
        ``inf``: no limit). A tension at or above ``EF`` is outside the linear-elastic
        cable model whatever this limit: such a design is refused.
    """

    retrieval_tolerance: float = _param(1e-3, "m", "cable that may be reeled back", "nonnegative")
    min_tension: float = _param(0.0, "N", "the cable must stay above this")
    max_tension: float = _param(math.inf, "N", "upper tension limit", "positive_or_inf")
    max_reel_speed: float = _param(math.inf, "m/s", "upper reel speed", "positive_or_inf")
    max_strain: float = _param(0.05, "1", "largest cable strain T / EF", "positive_or_inf")

    def __post_init__(self) -> None:
        _validate_section("limits", self)
        if self.max_tension <= self.min_tension:
            raise ScenarioError(
                f"limits.max_tension = {self.max_tension!r} is not allowed: expected a number"
                f" above limits.min_tension = {self.min_tension!r} (N)"
            )


@dataclass(frozen=True)
class InitialErrors:
    """Perturbations of the initial state added to the nominal push-off.

    Attributes
    ----------
    spin_rate : float
        Added to the initial spin rate, rad/s.
    pitch : float
        Initial pitch angle, rad.
    roll : float
        Initial roll (out-of-plane) angle, rad.
    roll_rate : float
        Initial roll rate, rad/s.
    length_rate : float
        Initial rate of change of the distance between the bodies, m/s.
    """

    spin_rate: float = _param(0.0, "rad/s", "added to the initial spin rate")
    pitch: float = _param(0.0, "rad", "initial pitch angle")
    roll: float = _param(0.0, "rad", "initial roll angle")
    roll_rate: float = _param(0.0, "rad/s", "initial roll rate")
    length_rate: float = _param(0.0, "m/s", "initial length rate")

    def __post_init__(self) -> None:
        _validate_section("initial_errors", self)


@dataclass(frozen=True)
class Spacecraft:
    """The spacecraft that pushes the two bodies off.

    Attributes
    ----------
    keep_out_radius : float
        Radius of the sphere around the spacecraft that the tether must leave after
        push-off and never re-enter, m: from 1e-6 m. ``min_clearance`` is the closest approach from
        the moment the tether first leaves it; coming back inside is a recontact.
    """

    keep_out_radius: float = _param(1.0, "m", "sphere the tether must leave and not re-enter",
                                    "positive", low=1e-6)

    def __post_init__(self) -> None:
        _validate_section("spacecraft", self)


@dataclass(frozen=True)
class Reel:
    """The reel between the command and the cable (default: ideal).

    Attributes
    ----------
    lag : float
        Time constant of the first-order lag from commanded to paid-out length, s
        (0: ideal reel; else from 1e-6 s).
    max_speed : float
        Largest pay-out or retrieval speed the reel can give, m/s (``inf``: no limit).
    max_accel : float
        Largest reel acceleration, m/s^2 (``inf``: no limit).
    dead_band : float
        Length error the reel servo ignores, m (0: none).
    capacity : float
        Cable on the spool, m of unstretched cable (``inf``: no limit): a design that
        pays out more (its largest reel length less the one at push-off) is infeasible,
        constraint ``spool``.
    """

    lag: float = _param(0.0, "s", "first-order lag time constant (0: ideal)", "nonnegative",
                        low=1e-6)
    max_speed: float = _param(math.inf, "m/s", "reel speed limit", "positive_or_inf")
    max_accel: float = _param(math.inf, "m/s^2", "reel acceleration limit", "positive_or_inf")
    dead_band: float = _param(0.0, "m", "length error the servo ignores", "nonnegative")
    capacity: float = _param(math.inf, "m", "cable on the spool", "positive_or_inf",
                             low=1e-6)

    def __post_init__(self) -> None:
        _validate_section("reel", self)

    @property
    def ideal(self) -> bool:
        """True when the reel pays out exactly what is commanded."""
        return (self.lag == 0 and math.isinf(self.max_speed) and math.isinf(self.max_accel)
                and self.dead_band == 0)


@dataclass(frozen=True)
class Control:
    """Open-loop feedforward or closed-loop re-planning.

    Attributes
    ----------
    mode : str
        ``"open"`` (the designed program) or ``"closed"`` (re-planned from the state).
    hold : str
        What re-planning keeps when the angular momentum is off: ``"length"`` (the final
        spin follows from the measured momentum) or ``"spin"`` (the final length does).
    replan_rate : float
        Re-planning rate, Hz.
    tension_feedback : float
        Gain of the tension error on the reel rate, (m/s)/N (0: none).
    noise_pitch, noise_spin_rate, noise_length, noise_length_rate : float
        1-sigma measurement noise: rad, rad/s, m, m/s. In closed loop ``noise_length``
        is at most a tenth of ``deployment.initial_length`` (the shortest length
        measured), so that no draw short of ten sigmas measures a negative length.
    """

    mode: str = _choice("open", ("open", "closed"), "open or closed loop")
    hold: str = _choice("length", ("length", "spin"), "what re-planning keeps")
    replan_rate: float = _param(10.0, "Hz", "re-planning rate", "positive")
    tension_feedback: float = _param(0.0, "(m/s)/N", "tension error gain on reel rate",
                                     "nonnegative")
    noise_pitch: float = _param(0.0, "rad", "1-sigma pitch noise", "nonnegative")
    noise_spin_rate: float = _param(0.0, "rad/s", "1-sigma spin-rate noise", "nonnegative")
    noise_length: float = _param(0.0, "m", "1-sigma length noise", "nonnegative")
    noise_length_rate: float = _param(0.0, "m/s", "1-sigma length-rate noise", "nonnegative")

    def __post_init__(self) -> None:
        _validate_section("control", self)


@dataclass(frozen=True)
class Uncertainty:
    """Dispersions for Monte Carlo runs, each a distribution (``"0"``: none).

    A distribution is written ``"normal(sigma)"``, ``"normal(mean, sigma)"``,
    ``"uniform(low, high)"`` or a plain number (a fixed offset).

    Attributes
    ----------
    spin_rate : str
        Relative error of the initial spin rate, fraction of ``w0``.
    pitch, roll : str
        Initial pitch and roll angles, rad.
    roll_rate : str
        Initial roll rate, rad/s.
    length_rate : str
        Initial length rate, m/s.
    separation_speed : str
        Relative error of the separation speed, fraction of ``v0``.
    separation_direction : str
        Angle of the push direction off its nominal, rad.
    stiffness : str
        Relative error of ``EF``, fraction.
    mass_mismatch : str
        ``(m1 - m2) / m``, fraction (the reduced mass is used).
    reel_lag : str
        Reel lag time constant, s: a fixed value, a uniform's low end and a normal's mean
        must be >= 0 (the draws of a normal are folded to their absolute value).
    eccentricity : str
        Error of the orbit's eccentricity, added to ``orbit.eccentricity`` (1): each run
        flies the nominal design in the dispersed orbit; a draw outside ``[0, 1)`` or
        with the perigee inside ``orbit.body_radius`` makes the run invalid.
    true_anomaly : str
        Error of the true anomaly at push-off, added to ``orbit.true_anomaly``, rad.
    linear_density : str
        Error of the cable's linear density, added to ``tether.linear_density``, kg/m:
        flown by a model with a cable with mass (``beads``); refused for a massless
        cable or model; a draw that makes the density <= 0 makes the run invalid.
    sampling : str
        ``"random"``, ``"lhs"`` (Latin hypercube) or ``"sobol"``.
    """

    spin_rate: str = _distribution("0", "1", "relative initial spin-rate error")
    pitch: str = _distribution("0", "rad", "initial pitch angle")
    roll: str = _distribution("0", "rad", "initial roll angle")
    roll_rate: str = _distribution("0", "rad/s", "initial roll rate")
    length_rate: str = _distribution("0", "m/s", "initial length rate")
    separation_speed: str = _distribution("0", "1", "relative separation-speed error")
    separation_direction: str = _distribution("0", "rad", "push direction error")
    stiffness: str = _distribution("0", "1", "relative stiffness error")
    mass_mismatch: str = _distribution("0", "1", "(m1 - m2) / m")
    reel_lag: str = _distribution("0", "s", "reel lag time constant", nonnegative=True)
    eccentricity: str = _distribution("0", "1", "orbit eccentricity error")
    true_anomaly: str = _distribution("0", "rad", "true anomaly error at push-off")
    linear_density: str = _distribution("0", "kg/m", "cable linear-density error")
    sampling: str = _choice("random", ("random", "lhs", "sobol"), "sampling method")

    def __post_init__(self) -> None:
        _validate_section("uncertainty", self)


#: The reel programs ``law.kind`` chooses from: the paper's law, the simpler length
#: programs it is compared with, and the laws whose output is the tension (the cable
#: pays out against a brake or a tension controller) (:mod:`tetherdeploy.laws`,
#: docs/choosing-a-law.md).
LAW_KINDS = ("paper", "smoothstep", "exponential", "constant_speed", "friction", "tension")


@dataclass(frozen=True)
class Law:
    """Which reel program is designed and flown.

    Attributes
    ----------
    kind : str
        ``"paper"`` (default): the paper's feedforward law. The baselines go from ``L0``
        to the paper's ``L_F`` of the same scenario in the same ``T_F`` and hold the
        length after it: ``"smoothstep"`` (``L0 + (L_F - L0)(10 s^3 - 15 s^4 + 6 s^5)``,
        ``s = t / T_F``), ``"exponential"`` (``L0 (L_F / L0)^(t / T_F)``) and
        ``"constant_speed"`` (``L0 + (L_F - L0) t / T_F``). Two prescribe the tension,
        not the length, and stop at ``L_F`` at ``T_F``: ``"friction"`` (a passive brake
        ``T = T_c + c L'``) and ``"tension"`` (``T = k1 (L - L_F) + k2 L'`` with a
        feed-forward); they fly in the ``elastic_reel`` and ``payout`` models.
    """

    kind: str = _choice("paper", LAW_KINDS, "the reel program (the paper's law or a baseline)")

    def __post_init__(self) -> None:
        _validate_section("law", self)


#: Section name -> dataclass, in the order they are written.
SECTIONS: dict[str, type] = {
    "tether": Tether,
    "orbit": Orbit,
    "deployment": Deployment,
    "limits": Limits,
    "initial_errors": InitialErrors,
    "spacecraft": Spacecraft,
    "reel": Reel,
    "control": Control,
    "uncertainty": Uncertainty,
    "law": Law,
}


#: Keys read on input only, each standing for a field: ``orbit.altitude`` (above
#: ``orbit.body_radius``) sets ``orbit.radius = body_radius + altitude``. They are not
#: stored, written or listed by :func:`valid_keys`; :meth:`Scenario.get` reads them from
#: the fields (``Orbit.altitude``). Giving one with the field it stands for is refused.
INPUT_KEYS: dict[str, tuple[str, dataclasses.Field]] = {
    "orbit.altitude": ("orbit.radius", _param(
        621863.0, "m", "altitude of the semi-major axis above body_radius (instead of "
        "radius)", "positive")),
}


def _field(key: str) -> dataclasses.Field:
    section, name = _split_key(key)
    if f"{section}.{name}" in INPUT_KEYS:
        return INPUT_KEYS[f"{section}.{name}"][1]
    return next(f for f in dataclasses.fields(SECTIONS[section]) if f.name == name)


def is_numeric(key: str) -> bool:
    """Return True when ``key`` holds a number (sweepable), not a word or distribution."""
    return _field(key).metadata["check"] in _CHECKS


def _parse_value(key: str, value: Any) -> Any:
    """Return ``value`` converted to the type of ``key``'s field (text read as a number)."""
    if is_numeric(key):
        number = parse_number(key, value)
        if _field(key).metadata["check"] == "count" and number.is_integer():
            return int(number)
        return number
    return str(value).strip()


def valid_keys() -> list[str]:
    """Return every ``section.key`` a scenario accepts."""
    return [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]


def key_unit(key: str) -> str:
    """Return the unit of a ``section.key``."""
    return _field(key).metadata["unit"]


def key_allowed(key: str) -> str:
    """Return, in words, the values a ``section.key`` allows (with its bounds)."""
    return _field(key).metadata["allowed"]


def _suggest(word: str, candidates: list[str]) -> str:
    """Return ``" did you mean 'x'?"`` for the closest of `candidates`, or ``""``."""
    close = difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    return f" did you mean {close[0]!r}?" if close else ""


def _split_key(key: str) -> tuple[str, str]:
    section, _, name = str(key).partition(".")
    cls = SECTIONS.get(section)
    if cls is not None and name in {f.name for f in dataclasses.fields(cls)}:
        return section, name
    if str(key) in INPUT_KEYS:
        return section, name
    keys = valid_keys()
    by_name = {k.partition(".")[2]: k for k in reversed(keys)}
    own = {f.name: f"{section}.{f.name}" for f in dataclasses.fields(cls)} if cls else {}
    word = name if name else section  # "turns" alone: the name without its section
    close = (difflib.get_close_matches(word, list(own), n=1, cutoff=0.6)
             or difflib.get_close_matches(word, list(by_name), n=1, cutoff=0.75))
    if close:
        hint = f" did you mean {own.get(close[0], by_name.get(close[0]))!r}?"
    else:
        hint = "" if cls is not None else _suggest(str(key), keys)
    listed = [k for k in keys if k.startswith(f"{section}.")] if cls is not None else keys
    raise ScenarioError(f"unknown scenario key {echo(str(key))}:{hint} valid keys are "
                        + ", ".join(listed))


def parse_number(key: str, value: Any) -> float:
    """Return ``value`` as a float, or raise a ScenarioError naming ``key``.

    A number, or a text that reads as one (``--set`` values); a bool is refused.
    """
    if isinstance(value, bool):
        raise ScenarioError(f"{key} = {value!r} is not a number: expected a real number")
    try:
        if _is_number(value):
            return float(value)
        if not isinstance(value, str):
            raise ValueError
        number = float(value.strip())
        if math.isinf(number) and "inf" not in value.lower():  # "1e999", 400 digits
            raise OverflowError
        return number
    except OverflowError:  # beyond the floats: an integer, or a text that reads as inf
        text = str(value).strip()
        shown = text if len(text) <= 24 else f"{text[:10]}...{text[-6:]} ({len(text)} digits)"
        raise ScenarioError(
            f"{key} = {shown} is not allowed: it is beyond the range of floating-point "
            f"numbers; expected a real number of magnitude below 1.8e308"
        ) from None
    except ValueError:
        try:
            unit = f" ({key_unit(key)})"
        except ScenarioError:  # a CLI option rather than a scenario key
            unit = ""
        raise ScenarioError(
            f"{key} = {echo(value)} is not a number: expected a real number{unit}"
        ) from None


#: Largest scenario file read, bytes (a scenario is a few kilobytes).
MAX_TOML_BYTES = 1 << 20
_BOM = b"\xef\xbb\xbf"


def read_toml(path: str | Path, where: str | None = None) -> dict[str, Any]:
    """Read a scenario TOML file into nested dicts, refusing what is not one.

    Parameters
    ----------
    path : str or Path
        The file.
    where : str, optional
        How messages name the file (default ``--config 'PATH'``).

    Returns
    -------
    dict

    Raises
    ------
    ScenarioError
        The file is missing, a folder, not a regular file (``/dev/zero``, a pipe), larger
        than :data:`MAX_TOML_BYTES`, unreadable, not UTF-8 (a byte-order mark is
        accepted), not TOML, nested beyond Python's recursion limit, or holds an
        integer of more digits than Python converts.
    """
    import stat

    path = Path(path)
    where = where or f"--config {echo(str(path))}"
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ScenarioError(f"{where}: no such file") from None
    except OSError as exc:
        raise ScenarioError(f"{where} cannot be read: {_os_words(exc)}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError(f"{where} is a folder: expected a scenario TOML file")
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(f"{where} is not a regular file (a device, a pipe or a socket): "
                            "expected a scenario TOML file")
    if st.st_size > MAX_TOML_BYTES:
        raise ScenarioError(f"{where} is {st.st_size} bytes: expected a scenario TOML file "
                            f"of at most {MAX_TOML_BYTES} bytes (1 MiB)")
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{where} cannot be read: {_os_words(exc)}") from None
    if len(raw) > MAX_TOML_BYTES:  # it grew since
        raise ScenarioError(f"{where} is larger than {MAX_TOML_BYTES} bytes: expected a "
                            "scenario TOML file of at most 1 MiB")
    if raw.startswith(_BOM):  # UTF-8 with a byte-order mark (some Windows editors)
        raw = raw[len(_BOM):]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{where} is not UTF-8 text (byte {exc.start}): expected a "
                            "scenario TOML file") from None
    return parse_toml(text, where)


def parse_toml(text: str, where: str) -> dict[str, Any]:
    """Parse scenario TOML `text`; refuse, naming `where`, what is not a scenario file."""
    import re

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where} is not valid TOML: {' '.join(str(exc).split())}") \
            from None
    except RecursionError:
        raise ScenarioError(f"{where} is nested too deep (arrays or tables within one "
                            "another beyond Python's recursion limit): expected a scenario "
                            "TOML file, [section] then key = value") from None
    except ValueError:  # an integer beyond Python's int-to-text digit limit (4300)
        limit = getattr(sys, "get_int_max_str_digits", lambda: 4300)()
        digits = re.search(rf"\d{{{limit + 1},}}", text)
        line = f" (line {text.count(chr(10), 0, digits.start()) + 1})" if digits else ""
        raise ScenarioError(f"{where}: an integer of more than {limit} digits{line} is not "
                            "allowed: expected a finite number") from None


def _os_words(exc: OSError) -> str:
    import os

    return os.strerror(exc.errno) if exc.errno else (" ".join(str(exc).split())
                                                     or type(exc).__name__)


def _check_toml_value(key: str, value: Any) -> None:
    """Refuse a TOML value whose type is not that of `key` (text for a number, ...)."""
    if isinstance(value, (dict, list)):
        kind = "a table" if isinstance(value, dict) else "an array"
        raise ScenarioError(f"{key} is {kind}: expected {key_allowed(key)}")
    if not is_numeric(key):
        return
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            raise ScenarioError(f"{key} = an integer of {len(str(abs(value)))} "
                                "digits is not allowed: expected a finite number") from None
        return
    if isinstance(value, str):
        raise ScenarioError(
            f"{key} = {echo(value)} is text, not a number: write it without quotes; "
            f"expected {key_allowed(key)} ({key_unit(key)})")
    if not _is_number(value):
        raise ScenarioError(f"{key} = {echo(value)} is not a number: expected "
                            f"{key_allowed(key)} ({key_unit(key)})")


@dataclass(frozen=True)
class Scenario:
    """A complete, validated set of scenario parameters (SI units).

    Build one with :meth:`default`, :meth:`from_toml` or :meth:`from_dict`; derive
    variants with :meth:`with_overrides`.
    """

    tether: Tether = field(default_factory=Tether)
    orbit: Orbit = field(default_factory=Orbit)
    deployment: Deployment = field(default_factory=Deployment)
    limits: Limits = field(default_factory=Limits)
    initial_errors: InitialErrors = field(default_factory=InitialErrors)
    spacecraft: Spacecraft = field(default_factory=Spacecraft)
    reel: Reel = field(default_factory=Reel)
    control: Control = field(default_factory=Control)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    law: Law = field(default_factory=Law)

    def __post_init__(self) -> None:
        noise, shortest = self.control.noise_length, self.deployment.initial_length
        if self.control.mode == "closed" and noise > shortest / 10:
            raise ScenarioError(
                f"control.noise_length = {echo(noise)} is not allowed with "
                f"deployment.initial_length = {echo(shortest)} m in closed loop: expected at "
                f"most a tenth of the initial length, {shortest / 10:g} m (a 1-sigma noise "
                "beyond it measures lengths below zero)")

    @classmethod
    def default(cls) -> Scenario:
        """Return the paper's baseline scenario."""
        return cls()

    @classmethod
    def from_dict(cls, data: Mapping[str, Mapping[str, Any]], *,
                  where: str = "") -> Scenario:
        """Build a scenario from nested ``{section: {key: value}}``, defaults elsewhere.

        The values must have their keys' types (as in a TOML file): a number for a
        numeric key (text such as ``"4"`` and booleans are refused), text for a word or a
        distribution (a distribution may also be a number). `where` prefixes messages.
        """
        try:
            return cls._from_dict(data, where)
        except ScenarioError as exc:  # name the file first
            if where and not str(exc).startswith(where):
                raise ScenarioError(f"{where}: {exc}") from None
            raise

    @classmethod
    def _from_dict(cls, data: Mapping[str, Mapping[str, Any]], where: str) -> Scenario:
        flat: dict[str, Any] = {}
        for section, values in data.items():
            if section not in SECTIONS:
                hint = _suggest(str(section), list(SECTIONS))
                if not hint and not isinstance(values, Mapping):  # a key outside a section
                    same = [k for k in valid_keys() if k.partition(".")[2] == section]
                    hint = f" did you mean {same[0]!r}?" if same else ""
                raise ScenarioError(f"unknown scenario section {echo(str(section))}:"
                                    f"{hint} valid sections are " + ", ".join(SECTIONS))
            if not isinstance(values, Mapping):
                raise ScenarioError(f"{section} = {echo(values)} is not allowed: "
                                    f"expected a section [{section}] of key = value lines")
            for name, value in values.items():
                key = f"{section}.{name}"
                _split_key(key)
                _check_toml_value(key, value)
                flat[key] = value
        return cls.default().with_overrides(flat)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario TOML file; missing keys take their default values.

        The file is refused (:func:`read_toml`) when it is not a regular UTF-8 TOML file of
        at most 1 MiB; a byte-order mark is accepted.
        """
        return cls.from_dict(read_toml(path))

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """Return a copy with ``{"section.key": value}`` replaced (values may be strings)."""
        overrides = self._resolve_input_keys(overrides)
        grouped: dict[str, dict[str, Any]] = {}
        for key, value in overrides.items():
            section, name = _split_key(key)
            grouped.setdefault(section, {})[name] = _parse_value(key, value)
        changes = {
            section: dataclasses.replace(getattr(self, section), **values)
            for section, values in grouped.items()
        }
        return dataclasses.replace(self, **changes)

    def _resolve_input_keys(self, overrides: Mapping[str, Any]) -> Mapping[str, Any]:
        """Replace each of :data:`INPUT_KEYS` by the field it stands for."""
        given = {str(k).strip(): k for k in overrides}
        if not any(k in INPUT_KEYS for k in given):
            return overrides
        out = dict(overrides)
        for alias, (target, _) in INPUT_KEYS.items():
            if alias not in given:
                continue
            if target in given:
                raise ScenarioError(
                    f"{alias} and {target} are both given: give one ({target} is the "
                    f"semi-major axis, {alias} = {target} - orbit.body_radius)")
            altitude = _parse_value(alias, out.pop(given[alias]))
            _validate_number(alias, INPUT_KEYS[alias][1], altitude)
            body = (_parse_value("orbit.body_radius", out[given["orbit.body_radius"]])
                    if "orbit.body_radius" in given else self.orbit.body_radius)
            out[target] = body + altitude
        return out

    def get(self, key: str) -> Any:
        """Return the value of a ``section.key``."""
        section, name = _split_key(key)
        return getattr(getattr(self, section), name)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """Return the scenario as nested ``{section: {key: value}}``."""
        return {s: dataclasses.asdict(getattr(self, s)) for s in SECTIONS}

    def to_toml(self) -> str:
        """Return the scenario as TOML text with units in comments."""
        lines = []
        for section, cls in SECTIONS.items():
            lines.append(f"[{section}]")
            obj = getattr(self, section)
            for f in dataclasses.fields(cls):
                text = tomli_w.dumps({f.name: getattr(obj, f.name)}).strip()
                unit = f"{f.metadata['unit']}, " if f.metadata["unit"] else ""
                lines.append(f"{text:<32} # {unit}{f.metadata['doc']}")
            lines.append("")
        return "\n".join(lines)

    def flat(self) -> dict[str, Any]:
        """Return ``{"section.key": value}`` for every key."""
        return {k: self.get(k) for k in valid_keys()}
