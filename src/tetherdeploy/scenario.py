"""Scenario: frozen parameter dataclasses, TOML in and out, validation.

A scenario is a set of sections (``[tether]``, ``[orbit]``, ``[deployment]``,
``[limits]``, ``[initial_errors]``), each a frozen dataclass whose fields carry their
unit and their allowed range in the field metadata. Every value is checked when the
scenario is built, so a :class:`Scenario` that exists is a valid one; a bad value
raises :class:`~tetherdeploy.errors.ScenarioError` naming the key, the value and
what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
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

#: Constraint name -> (predicate, description of what is allowed).
_CHECKS = {
    "positive": (lambda v: math.isfinite(v) and v > 0, "a finite number > 0"),
    "nonnegative": (lambda v: math.isfinite(v) and v >= 0, "a finite number >= 0"),
    "real": (lambda v: math.isfinite(v), "a finite number"),
    "positive_or_inf": (lambda v: not math.isnan(v) and v > 0, "a number > 0 (inf allowed)"),
}


def _param(default: float, unit: str, doc: str, check: str = "real") -> Any:
    """Declare a numeric scenario field with its unit, meaning and allowed range."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


def _choice(default: str, choices: tuple[str, ...], doc: str) -> Any:
    """Declare a scenario field that takes one of a few words."""
    return field(default=default, metadata={"unit": "", "doc": doc, "check": "choice",
                                            "choices": choices})


def _distribution(default: str, unit: str, doc: str) -> Any:
    """Declare a scenario field holding a probability distribution (see uncertainty.py)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": "distribution"})


def _validate_section(section: str, obj: Any) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        kind = f.metadata["check"]
        if kind == "choice":
            if value not in f.metadata["choices"]:
                raise ScenarioError(
                    f"{section}.{f.name} = {value!r} is not allowed: choose one of "
                    + ", ".join(repr(c) for c in f.metadata["choices"])
                )
            continue
        if kind == "distribution":
            from tetherdeploy.uncertainty import parse_distribution

            parse_distribution(f"{section}.{f.name}", value)
            continue
        predicate, allowed = _CHECKS[kind]
        if not predicate(value):
            raise ScenarioError(
                f"{section}.{f.name} = {value!r} is not allowed: expected {allowed}"
                f" ({f.metadata['unit']})"
            )


@dataclass(frozen=True)
class Tether:
    """The two end bodies and the cable.

    Attributes
    ----------
    end_mass : float
        Mass of each end body, kg.
    axial_stiffness : float
        Axial stiffness ``EF`` of the cable (Young's modulus times area), N.
    linear_density : float
        Mass of the cable per metre of unstretched length, kg/m (0: the paper's
        massless cable). ``end_mass`` is each body's mass at push-off; the deployer
        carries the cable not yet paid out (docs/method.md, "A cable with mass").
    segments : int
        Number of segments of the final length in the bead model (``model = "beads"``),
        an integer >= 1 (default 10).
    """

    end_mass: float = _param(10.0, "kg", "each end body", "positive")
    axial_stiffness: float = _param(2.6e5, "N", "EF", "positive")
    linear_density: float = _param(0.0, "kg/m", "cable mass per unstretched metre",
                                   "nonnegative")
    segments: float = _param(10, "1", "segments of the final length in the bead model",
                             "positive")

    def __post_init__(self) -> None:
        _validate_section("tether", self)


@dataclass(frozen=True)
class Orbit:
    """The circular orbit of the centre of mass.

    Attributes
    ----------
    radius : float
        Orbit radius ``R``, m.
    mu : float
        Gravitational parameter of the central body, m^3/s^2 (0 switches gravity off).
    body_radius : float
        Radius of the central body, m (default the Earth's equatorial radius, WGS 84);
        the orbit must lie outside it.
    """

    radius: float = _param(7.0e6, "m", "circular orbit", "positive")
    mu: float = _param(3.986004418e14, "m^3/s^2", "gravitational parameter", "nonnegative")
    body_radius: float = _param(6378137.0, "m", "radius of the central body", "positive")

    def __post_init__(self) -> None:
        _validate_section("orbit", self)
        if not self.radius > self.body_radius:
            raise ScenarioError(
                f"orbit.radius = {self.radius!r} is not allowed: the orbit lies inside the "
                f"central body (orbit.body_radius = {self.body_radius!r} m); expected a radius"
                f" above orbit.body_radius (m)"
            )
        if not math.isfinite(self.rate):
            raise ScenarioError(
                f"orbit.radius = {self.radius!r} is not allowed with orbit.mu = {self.mu!r}:"
                f" the orbital rate sqrt(mu / R^3) overflows; expected a radius for which it"
                f" is finite (m)"
            )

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
        Distance between the bodies at push-off ``L0``, m.
    initial_spin_rate : float
        Spin rate relative to the orbital frame at push-off ``w0``, rad/s.
    final_spin_rate : float
        Spin rate relative to the orbital frame at the end ``wF``, rad/s.
    turns : float
        Whole turns ``n_rot`` relative to the orbital frame during deployment (a real
        number in studies).
    duration : float
        Deployment time ``T_F``, s.
    separation_speed : float
        Speed ``v0`` of the centre of mass away from the spacecraft, m/s.
    """

    initial_length: float = _param(4.0, "m", "L0", "positive")
    initial_spin_rate: float = _param(15.0, "rad/s", "w0, relative to the orbital frame")
    final_spin_rate: float = _param(1.0, "rad/s", "wF, relative to the orbital frame")
    turns: float = _param(70.0, "1", "n_rot, whole turns during deployment")
    duration: float = _param(50.0, "s", "T_F", "positive")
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
        push-off and never re-enter, m. ``min_clearance`` is the closest approach from
        the moment the tether first leaves it; coming back inside is a recontact.
    """

    keep_out_radius: float = _param(1.0, "m", "sphere the tether must leave and not re-enter",
                                    "positive")

    def __post_init__(self) -> None:
        _validate_section("spacecraft", self)


@dataclass(frozen=True)
class Reel:
    """The reel between the command and the cable (default: ideal).

    Attributes
    ----------
    lag : float
        Time constant of the first-order lag from commanded to paid-out length, s
        (0: ideal reel).
    max_speed : float
        Largest pay-out or retrieval speed the reel can give, m/s (``inf``: no limit).
    max_accel : float
        Largest reel acceleration, m/s^2 (``inf``: no limit).
    dead_band : float
        Length error the reel servo ignores, m (0: none).
    """

    lag: float = _param(0.0, "s", "first-order lag time constant (0: ideal)", "nonnegative")
    max_speed: float = _param(math.inf, "m/s", "reel speed limit", "positive_or_inf")
    max_accel: float = _param(math.inf, "m/s^2", "reel acceleration limit", "positive_or_inf")
    dead_band: float = _param(0.0, "m", "length error the servo ignores", "nonnegative")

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
        1-sigma measurement noise: rad, rad/s, m, m/s.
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
        Reel lag time constant, s (drawn values are folded to their absolute value).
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
    reel_lag: str = _distribution("0", "s", "reel lag time constant")
    sampling: str = _choice("random", ("random", "lhs", "sobol"), "sampling method")

    def __post_init__(self) -> None:
        _validate_section("uncertainty", self)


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
}


def _field(key: str) -> dataclasses.Field:
    section, name = _split_key(key)
    return next(f for f in dataclasses.fields(SECTIONS[section]) if f.name == name)


def is_numeric(key: str) -> bool:
    """Return True when ``key`` holds a number (sweepable), not a word or distribution."""
    return _field(key).metadata["check"] in _CHECKS


def _parse_value(key: str, value: Any) -> Any:
    """Return ``value`` converted to the type of ``key``'s field."""
    if is_numeric(key):
        return parse_number(key, value)
    return str(value).strip()


def valid_keys() -> list[str]:
    """Return every ``section.key`` a scenario accepts."""
    return [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]


def key_unit(key: str) -> str:
    """Return the unit of a ``section.key``."""
    return _field(key).metadata["unit"]


def _split_key(key: str) -> tuple[str, str]:
    section, _, name = key.partition(".")
    cls = SECTIONS.get(section)
    if cls is None or name not in {f.name for f in dataclasses.fields(cls)}:
        raise ScenarioError(
            f"unknown scenario key {key!r}: valid keys are " + ", ".join(valid_keys())
        )
    return section, name


def parse_number(key: str, value: Any) -> float:
    """Return ``value`` as a float, or raise a ScenarioError naming ``key``."""
    if isinstance(value, bool):
        raise ScenarioError(f"{key} = {value!r} is not a number: expected a real number")
    try:
        if isinstance(value, (int, float)):
            return float(value)
        number = float(str(value).strip())
        if math.isinf(number) and "inf" not in str(value).lower():  # "1e999", 400 digits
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
            f"{key} = {value!r} is not a number: expected a real number{unit}"
        ) from None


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

    @classmethod
    def default(cls) -> Scenario:
        """Return the paper's baseline scenario."""
        return cls()

    @classmethod
    def from_dict(cls, data: Mapping[str, Mapping[str, Any]]) -> Scenario:
        """Build a scenario from nested ``{section: {key: value}}``, defaults elsewhere."""
        flat: dict[str, Any] = {}
        for section, values in data.items():
            if section not in SECTIONS or not isinstance(values, Mapping):
                raise ScenarioError(
                    f"unknown scenario section {section!r}: valid sections are "
                    + ", ".join(SECTIONS)
                )
            for name, value in values.items():
                flat[f"{section}.{name}"] = value
        return cls.default().with_overrides(flat)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario TOML file; missing keys take their default values."""
        path = Path(path)
        try:
            with path.open("rb") as fh:
                data = tomllib.load(fh)
        except FileNotFoundError:
            raise ScenarioError(f"--config {str(path)!r}: no such file") from None
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"--config {str(path)!r} is not valid TOML: {exc}") from None
        return cls.from_dict(data)

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """Return a copy with ``{"section.key": value}`` replaced (values may be strings)."""
        grouped: dict[str, dict[str, Any]] = {}
        for key, value in overrides.items():
            section, name = _split_key(key)
            grouped.setdefault(section, {})[name] = _parse_value(key, value)
        changes = {
            section: dataclasses.replace(getattr(self, section), **values)
            for section, values in grouped.items()
        }
        return dataclasses.replace(self, **changes)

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
