"""The hardware and push-off of one run: the scenario's plant with dispersed errors.

:func:`tetherdeploy.simulation.simulate` flies the nominal design on a plant that may
differ from what the law was designed for, as it does in the Monte Carlo runs: a
push-off with errors (spin rate, pitch, roll, roll rate, length rate, separation speed
and direction), a cable whose stiffness is off, end bodies of unequal mass (the reduced
mass ``m1 m2 / (m1 + m2)`` enters the dynamics, the masses place the bodies for the
clearance), and a reel whose lag is off. :func:`build_plant` turns a scenario and a
mapping of such errors (the ``[uncertainty]`` keys, :data:`ERROR_KEYS`) into a
:class:`Plant`; nothing here integrates anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tetherdeploy.core.models.protocol import InitialConditions, reduced_mass
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import Design
from tetherdeploy.scenario import Scenario

__all__ = ["ERROR_KEYS", "Plant", "build_plant", "separation_unit_vector"]

#: The dispersed quantities (the ``[uncertainty]`` keys) and their units ("1": relative).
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
    "eccentricity": "1",
    "true_anomaly": "rad",
    "linear_density": "kg/m",
}

#: The dispersed quantities of the orbit (the law is written for the nominal orbit and
#: flown in the dispersed one).
ORBIT_ERROR_KEYS = ("eccentricity", "true_anomaly")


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
    errors : dict of str to float
        The dispersed errors applied (every key of :data:`ERROR_KEYS`).
    eccentricity, true_anomaly : float
        The orbit flown: its eccentricity (1) and true anomaly at push-off (rad), the
        scenario's plus the dispersed errors (the semi-major axis is the scenario's).
    linear_density : float
        The cable's linear density flown, kg/m.
    """

    initial: InitialConditions
    axial_stiffness: float
    mass_lower: float
    mass_upper: float
    reel_lag: float
    separation_velocity: tuple
    errors: dict
    eccentricity: float
    true_anomaly: float
    linear_density: float

    @property
    def reduced_mass(self) -> float:
        """``m1 m2 / (m1 + m2)``, kg."""
        return reduced_mass(self.mass_lower, self.mass_upper)


def separation_unit_vector(value: Sequence[float]) -> np.ndarray:
    """Return the separation direction ``value`` (orbital frame) as a unit vector.

    Raises
    ------
    ScenarioError
        Unless ``value`` is three finite numbers, not all zero.
    """
    try:
        d = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        d = np.full(3, np.nan)
    norm = float(np.linalg.norm(d)) if np.all(np.isfinite(d)) else math.nan
    if not norm > 0:
        raise ScenarioError(
            f"separation_direction = {value!r} is not allowed: expected three finite "
            "numbers, not all zero (x local vertical, y along the velocity, z orbit normal)"
        )
    return d / norm


def checked_errors(errors: Mapping[str, float] | None) -> dict[str, float]:
    """Return every key of :data:`ERROR_KEYS` with the given values (0 for the rest).

    Raises
    ------
    ScenarioError
        For an unknown key or a value that is not a finite number.
    """
    e = {k: 0.0 for k in ERROR_KEYS}
    for key, value in (errors or {}).items():
        if key not in ERROR_KEYS:
            raise ScenarioError(f"errors key {key!r} is not allowed: expected one of "
                                + ", ".join(ERROR_KEYS))
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if isinstance(value, bool) or not math.isfinite(number):
            raise ScenarioError(f"errors.{key} = {value!r} is not allowed: expected a "
                                f"finite number ({ERROR_KEYS[key]})")
        e[key] = number
    return e


def build_plant(scenario: Scenario, design: Design, errors: Mapping[str, float] | None = None,
                direction: Sequence[float] = (0.0, 0.0, 1.0)) -> Plant:
    """Return the plant of ``scenario`` with the dispersed ``errors`` applied.

    Parameters
    ----------
    scenario : Scenario
        Its ``[initial_errors]`` and ``[reel]`` apply; ``errors`` come on top.
    design : Design
        The nominal design of ``scenario`` (its initial length, rate and spin).
    errors : mapping, optional
        Values of the keys of :data:`ERROR_KEYS` (missing ones are 0): ``spin_rate``
        relative error of ``w0``; ``pitch``, ``roll`` rad; ``roll_rate`` rad/s;
        ``length_rate`` m/s; ``separation_speed`` relative error of ``v0``;
        ``separation_direction`` rad, the push direction turned about the along-track
        axis (from the orbit normal towards the local vertical for the default
        direction); ``stiffness`` relative error of ``EF``; ``mass_mismatch``
        ``(m1 - m2) / m`` at constant total mass; ``reel_lag`` s, added to ``reel.lag``
        (its magnitude: a lag is never negative); ``eccentricity`` (1) and
        ``true_anomaly`` (rad) added to the orbit's (the orbit flown; the design is the
        nominal orbit's); ``linear_density`` kg/m, added to ``tether.linear_density``.
    direction : sequence of 3 floats
        Nominal direction of the separation velocity (orbital frame).

    Raises
    ------
    ScenarioError
        For an unknown key or a value that makes the plant impossible.
    """
    e = checked_errors(errors)
    P = design.programs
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
        raise ScenarioError(f"errors.mass_mismatch = {e['mass_mismatch']!r} is not allowed: "
                            "expected a value in (-2, 2) (both masses positive)")
    if not EF > 0:
        raise ScenarioError(f"errors.stiffness = {e['stiffness']!r} is not allowed: expected "
                            "a relative error > -1 (a positive stiffness)")
    speed = dep.separation_speed * (1.0 + e["separation_speed"])
    d = separation_unit_vector(direction)
    a = e["separation_direction"]
    ca, sa = math.cos(a), math.sin(a)
    # Turned about the along-track axis y; for d = (0, 0, 1): (sin a, 0, cos a).
    velocity = (speed * (d[0] * ca + d[2] * sa), speed * d[1], speed * (d[2] * ca - d[0] * sa))
    lag = scenario.reel.lag + abs(e["reel_lag"])
    ecc, nu0 = _flown_orbit(scenario, e)
    rho = _flown_density(scenario, e)
    return Plant(ic, EF, m1, m2, lag, tuple(float(v) for v in velocity), e,
                 eccentricity=ecc, true_anomaly=nu0, linear_density=rho)


def _flown_orbit(scenario: Scenario, e: Mapping[str, float]) -> tuple[float, float]:
    """Return the eccentricity and true anomaly flown (the scenario's plus the errors).

    Raises
    ------
    ScenarioError
        An eccentricity outside ``[0, 1)``, or a perigee inside the body: the sample is
        no orbit (the message names the error, its value and what is allowed).
    """
    o = scenario.orbit
    if e["eccentricity"] == 0.0 and e["true_anomaly"] == 0.0:
        return o.eccentricity, o.true_anomaly
    ecc = o.eccentricity + e["eccentricity"]
    if not 0.0 <= ecc < 1.0:
        raise ScenarioError(f"errors.eccentricity = {e['eccentricity']!r} is not allowed: "
                            f"the orbit flown would have the eccentricity {ecc:.6g} "
                            f"(orbit.eccentricity = {o.eccentricity!r} plus the error); "
                            f"expected one >= 0 and < 1")
    perigee = o.radius * (1.0 - ecc)
    if not perigee > o.body_radius:
        raise ScenarioError(f"errors.eccentricity = {e['eccentricity']!r} is not allowed: "
                            f"the orbit flown (eccentricity {ecc:.6g}) has its perigee "
                            f"{perigee:.7g} m from the centre, inside orbit.body_radius = "
                            f"{o.body_radius:g} m; expected an eccentricity below "
                            f"{1.0 - o.body_radius / o.radius:.6g}")
    return ecc, o.true_anomaly + e["true_anomaly"]


def _flown_density(scenario: Scenario, e: Mapping[str, float]) -> float:
    """Return the cable's linear density flown, kg/m (the scenario's plus the error).

    Raises
    ------
    ScenarioError
        A density error on a massless cable, or one that makes the density <= 0.
    """
    rho, d = scenario.tether.linear_density, e["linear_density"]
    if d == 0.0:
        return rho
    if rho == 0.0:
        raise ScenarioError(f"errors.linear_density = {d!r} is not allowed with "
                            f"tether.linear_density = 0: a massless cable has no density "
                            f"to disperse; expected 0, or a cable with mass")
    if not rho + d > 0.0:
        raise ScenarioError(f"errors.linear_density = {d!r} is not allowed: the cable flown"
                            f" would have the density {rho + d:.6g} kg/m "
                            f"(tether.linear_density = {rho:g} kg/m plus the error); "
                            f"expected one > 0")
    return rho + d
