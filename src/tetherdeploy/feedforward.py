"""design(scenario) -> Design: the feedforward law, its diagnostics and feasibility.

The law itself (docs/method.md) is computed in one place, the compiled
:mod:`tetherdeploy.core.deployment_law`: :func:`design`, :func:`design_batch` and
:meth:`Design.evaluate` call it, and a design gives the bits of the same point of a
batch.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tetherdeploy.core import feasibility
from tetherdeploy.core.deployment_law import (
    CABLE_MASS_PROGRAM_UNITS,
    CABLE_MASS_SCALARS,
    PROGRAM_UNITS,
    SCALARS,
    LawParameters,
    default_samples,
    gravity_integral_at,
    law_arrays,
    law_batch,
    massless_cable_scalars,
)
from tetherdeploy.core.pitch_program import (
    PITCH_RTOL,
    closed_form_coefficients,
    closed_form_one,
    pitch_error_clear,
    rounding_error,
    spin_zero_crossing,
)
from tetherdeploy.errors import CableModelError, ScenarioError, SingularLawError, Status
from tetherdeploy.scenario import Scenario

#: Keys of :meth:`Design.summary` (and of ``tetherdeploy design --json``), with units.
SUMMARY_UNITS = {
    "final_length": "m",
    "initial_tension": "N",
    "final_tension": "N",
    "min_tension": "N",
    "max_tension": "N",
    "deployer_tension_max": "N",
    "far_tension_max": "N",
    "min_deployer_mass": "kg",
    "max_elongation": "m",
    "max_strain": "1",
    "max_reel_speed": "m/s",
    "retrieval_length": "m",
    "overshoot": "m",
    "reel_work": "J",
    "payout": "m",
}

#: Readable names of the summary keys, for tables.
SUMMARY_LABELS = {
    "final_length": "final length L_F",
    "initial_tension": "initial tension",
    "final_tension": "final tension",
    "min_tension": "minimum tension",
    "max_tension": "maximum tension",
    "deployer_tension_max": "maximum tension at the deployer",
    "far_tension_max": "maximum tension at the far body",
    "min_deployer_mass": "smallest deployer mass",
    "max_elongation": "maximum elongation",
    "max_strain": "maximum strain T/EF",
    "max_reel_speed": "maximum reel speed",
    "retrieval_length": "cable to retrieve",
    "overshoot": "length overshoot",
    "reel_work": "reel work",
    "payout": "cable paid out",
}


def law_parameters(scenarios: Sequence[Scenario]) -> LawParameters:
    """Return the parameter arrays of a batch of scenarios (SI units)."""

    def arr(fn) -> np.ndarray:
        return np.array([fn(s) for s in scenarios], dtype=float)

    return LawParameters(
        omega=arr(lambda s: s.orbit.rate),
        initial_length=arr(lambda s: s.deployment.initial_length),
        initial_spin_rate=arr(lambda s: s.deployment.initial_spin_rate),
        final_spin_rate=arr(lambda s: s.deployment.final_spin_rate),
        turns=arr(lambda s: s.deployment.turns),
        duration=arr(lambda s: s.deployment.duration),
        reduced_mass=arr(lambda s: s.tether.end_mass / 2.0),
        axial_stiffness=arr(lambda s: s.tether.axial_stiffness),
        linear_density=arr(lambda s: s.tether.linear_density),
    )


def singular_time(scenario: Scenario) -> float | None:
    """Return the first time at which the law of ``scenario`` is singular, or None, s."""
    p = law_parameters([scenario])
    c = closed_form_coefficients(
        p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega
    )[:, 0]
    return spin_zero_crossing(c, scenario.orbit.rate, scenario.deployment.duration)


def singular_message(scenario: Scenario, t_sing: float) -> str:
    """Return the one-line explanation of a singular law."""
    d = scenario.deployment
    return (
        f"deployment.turns = {d.turns:g} with deployment.initial_spin_rate = "
        f"{d.initial_spin_rate:g} rad/s and deployment.final_spin_rate = "
        f"{d.final_spin_rate:g} rad/s make the length law singular: the absolute spin "
        f"omega + theta' reaches zero at t = {t_sing:.3f} s; allowed are values for which "
        f"it keeps its sign over the whole deployment (for example more turns)"
    )


#: Scenario keys the law depends on, in the order a non-finite result is blamed on them.
LAW_KEYS = (
    "deployment.turns", "deployment.initial_spin_rate", "deployment.final_spin_rate",
    "deployment.duration", "deployment.initial_length", "tether.end_mass",
    "tether.axial_stiffness", "tether.linear_density", "orbit.radius", "orbit.mu",
)


def _culprit(scenario: Scenario) -> str:
    """Return the law key farthest from its default (in decades): the likely culprit."""
    default = Scenario.default()

    def decades(key: str) -> float:
        v, d = abs(float(scenario.get(key))), abs(float(default.get(key)))
        if v == 0.0 or d == 0.0:  # zero spins, mu = 0: legitimate, never the culprit
            return 0.0
        return abs(np.log10(v) - np.log10(d))

    return max(LAW_KEYS, key=decades)


def _value_of(scenario: Scenario, key: str) -> str:
    return f"{key} = {float(scenario.get(key)):g}"




def orbit_cable_problem(scenario: Scenario) -> str | None:
    """Return why the searches over designs cannot take the scenario's orbit and cable, or
    None.

    :func:`design` and :func:`design_batch` (so the sweeps) take an elliptic orbit on a
    cable with mass: the law of :mod:`tetherdeploy.core.orbit_law`, one design at a time
    (its fixed point in NumPy: about 16 ms each against 1.2 ms on a circle); the searches
    over designs (ranges, maps, inverse design, optimisation, reports) take an ellipse on
    a massless cable only.
    """
    e, rho = scenario.orbit.eccentricity, scenario.tether.linear_density
    if e == 0.0 or rho == 0.0:
        return None
    return (f"tether.linear_density = {rho:g} kg/m is not allowed with orbit.eccentricity = "
            f"{e!r} here: the searches over designs take an elliptic orbit on a massless "
            f"cable (design and sweep take it on a cable with mass); expected "
            f"tether.linear_density = 0 (a massless cable) or orbit.eccentricity = 0")


def precision_problems(scenarios: Sequence[Scenario], p: LawParameters | None = None,
                       coeffs: np.ndarray | None = None) -> list:
    """Return, per scenario, why its pitch program cannot be computed accurately, or None.

    The rounding error of ``theta'``
    (:func:`~tetherdeploy.core.pitch_program.rounding_error`) must stay within
    :data:`~tetherdeploy.core.pitch_program.PITCH_RTOL` of ``Omega``, the smaller
    absolute end spin ``|omega + w|``: the length goes as ``(omega + theta')^(-1/2)``.
    (The higher derivatives enter the tension, whose accuracy is not claimed to that
    level.) Coefficients that overflow are refused too. The messages name the key, its
    value and the limit.
    """
    p = law_parameters(scenarios) if p is None else p
    if coeffs is None:
        with np.errstate(all="ignore"):
            coeffs = closed_form_coefficients(
                p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega)
    with np.errstate(all="ignore"):
        E0, E1 = rounding_error(p.initial_spin_rate, p.final_spin_rate, p.turns,
                                p.duration, p.omega)
        n = np.abs(p.turns)
        est = E0[1] + E1[1] * n  # theta', rad/s
        om0 = np.abs(p.omega + p.initial_spin_rate)
        omF = np.abs(p.omega + p.final_spin_rate)
        Om = np.minimum(om0, omF)
        rel = est / Om
        finite = (np.all(np.isfinite(coeffs), axis=0) & np.all(np.isfinite(E0), axis=0)
                  & np.all(np.isfinite(E0 + E1 * n), axis=0))
        limit = np.where(E1[1] > 0, (PITCH_RTOL * Om - E0[1]) / E1[1], np.inf)
    out: list = [None] * len(scenarios)
    for i, s in enumerate(scenarios):
        if s.orbit.eccentricity > 0.0:
            continue  # an ellipse's coefficients come from a linear solve, checked there
        if not finite[i]:
            key = _culprit(s)
            out[i] = (f"{_value_of(s, key)} is not allowed: the pitch program's "
                      f"coefficients overflow; expected values for which they stay finite")
            continue
        if not rel[i] > PITCH_RTOL:
            continue
        what = (f"the pitch program's rounding error ({float(est[i]):.2g} rad/s) exceeds "
                f"{PITCH_RTOL:g} of the smaller end spin |omega + w| = {float(Om[i]):.3g} "
                f"rad/s, the accuracy of the final length")
        if E1[1, i] * n[i] >= E0[1, i] and limit[i] > 0:
            out[i] = (f"{_value_of(s, 'deployment.turns')} is not allowed: {what}; expected "
                      f"|turns| below about {float(limit[i]):.3g} for deployment.duration = "
                      f"{float(p.duration[i]):g} s")
        else:
            key = ("deployment.initial_spin_rate" if om0[i] <= omF[i]
                   else "deployment.final_spin_rate")
            out[i] = (f"{_value_of(s, key)} is not allowed with {_value_of(s, 'deployment.turns')}"
                      f" and {_value_of(s, 'deployment.duration')}: {what}; expected end spins "
                      f"farther from zero or slower spins")
    return out


def overflow_problem(scenario: Scenario, scalars: dict, programs: dict | None = None):
    """Return why a computed design has non-finite numbers (naming the key), or None."""
    for k, unit in SUMMARY_UNITS.items():
        v = float(scalars[k])
        if not np.isfinite(v):
            key = _culprit(scenario)
            return (f"{_value_of(scenario, key)} is not allowed: the {SUMMARY_LABELS[k]} "
                    f"overflows ({v} {unit}); expected values for which the law's numbers stay"
                    f" finite")
    programs = programs or {}
    # A sum of finite numbers only (or it would be inf or NaN); np.add.reduce is np.sum
    # without its Python wrapper (half the cost on a design's 2001-sample programs).
    if programs and math.isfinite(math.fsum([float(np.add.reduce(v, axis=None))
                                             for v in programs.values()])):
        return None
    for k, v in programs.items():
        if not np.all(np.isfinite(v)):
            key = _culprit(scenario)
            unit = PROGRAM_UNITS.get(k, "1")
            return (f"{_value_of(scenario, key)} is not allowed: the {k.replace('_', ' ')} "
                    f"program overflows (non-finite {unit}); expected values for which the "
                    f"law's numbers stay finite")
    return None


def _violations(s: Scenario, d: dict) -> list[str]:
    lim = s.limits
    out = []
    if d["retrieval_length"] > lim.retrieval_tolerance:
        out.append(
            f"the reel must retrieve {d['retrieval_length']:.4g} m of cable between "
            f"t = {d['retrieval_start']:.2f} s and t = {d['retrieval_end']:.2f} s, more than "
            f"limits.retrieval_tolerance = {lim.retrieval_tolerance:g} m"
            + (f" (the length overshoots the final length by {d['overshoot']:.4g} m "
               f"at t = {d['overshoot_time']:.2f} s)" if d["overshoot"] > lim.retrieval_tolerance
               else "")
        )
    if d["min_tension"] < lim.min_tension:
        out.append(
            f"the tension falls to {d['min_tension']:.4g} N at t = {d['min_tension_time']:.2f} s,"
            f" below limits.min_tension = {lim.min_tension:g} N"
            + (" (the cable would have to push: it goes slack)" if d["min_tension"] < 0 else "")
        )
    if d["max_tension"] > lim.max_tension:
        out.append(
            f"the tension reaches {d['max_tension']:.4g} N at t = {d['max_tension_time']:.2f} s,"
            f" above limits.max_tension = {lim.max_tension:g} N"
        )
    if d["max_reel_speed"] > lim.max_reel_speed:
        out.append(
            f"the reel speed reaches {d['max_reel_speed']:.4g} m/s at "
            f"t = {d['max_reel_speed_time']:.2f} s, above limits.max_reel_speed = "
            f"{lim.max_reel_speed:g} m/s"
        )
    if d["payout"] > s.reel.capacity:
        out.append(
            f"the reel pays out {d['payout']:.6g} m of cable (by t = {d['payout_time']:.2f} s),"
            f" more than the spool holds: reel.capacity = {s.reel.capacity:g} m"
        )
    if d["max_strain"] > lim.max_strain:
        out.append(
            f"the cable strain T/EF reaches {d['max_strain']:.4g} ({d['max_strain']:.2%}) at "
            f"t = {d['max_tension_time']:.2f} s (tension {d['max_tension']:.4g} N on "
            f"tether.axial_stiffness = {s.tether.axial_stiffness:g} N), above "
            f"limits.max_strain = {lim.max_strain:g}"
        )
    return out


def cable_model_problem(scenario: Scenario, d: dict) -> str | None:
    """Return why a design is outside the linear-elastic cable model, or None.

    The law pays out ``l = L / (1 + T/EF)`` and the elastic models fly
    ``T = EF (L - l) / l``: a tension at or above ``EF`` (a strain of 100 %, or a
    compression to nothing at ``-EF``) is no cable. ``d`` holds the design's
    ``max_tension``, ``min_tension`` and their times.
    """
    ef = scenario.tether.axial_stiffness
    if d["max_tension"] >= ef:
        eps = d["max_tension"] / ef
        return (f"the design is outside the linear-elastic cable model: the tension reaches "
                f"{d['max_tension']:.4g} N at t = {d['max_tension_time']:.2f} s, at or above EF"
                f" = tether.axial_stiffness = {ef:g} N (a strain T/EF of {eps:.3g}, "
                f"{eps:.0%}); expected a design whose tension stays below EF (a stiffer "
                f"cable, lighter end bodies, a shorter cable or a slower spin; "
                f"limits.max_strain = {scenario.limits.max_strain:g} bounds a feasible one)")
    if d["min_tension"] <= -ef:
        return (f"the design is outside the linear-elastic cable model: the tension falls to "
                f"{d['min_tension']:.4g} N at t = {d['min_tension_time']:.2f} s, at or below "
                f"-EF = -tether.axial_stiffness = {-ef:g} N (the cable would be compressed to "
                f"nothing); expected a design whose tension stays above -EF")
    return None


def cable_supply_problem(scenario: Scenario, d: dict) -> str | None:
    """Return why a design pays out more cable than the deployer carries, or None.

    The deployer body (``end_mass`` at push-off) carries the cable not yet paid out and
    loses ``linear_density`` kg per metre of unstretched cable it pays out
    (docs/method.md, "A cable with mass"); ``d`` holds ``min_deployer_mass``, kg.
    """
    m = d["min_deployer_mass"]
    if not m <= 0.0:
        return None
    tt = scenario.tether
    return (f"tether.linear_density = {tt.linear_density:g} kg/m is not allowed with "
            f"tether.end_mass = {tt.end_mass:g} kg: the design pays out more cable than the "
            f"deployer carries (its mass would reach zero: the {tt.end_mass:g} kg at push-off "
            f"are {tt.end_mass / tt.linear_density:.4g} m of this cable); expected a lighter "
            f"cable, heavier end bodies or a shorter deployment")


def _programs_of(out: dict, i: int) -> dict:
    """Return design ``i``'s programs of a :func:`law_batch` answer."""
    programs = {k: out[k][i] for k in PROGRAM_UNITS}
    programs["gravity_integral"] = out["gravity_integral"][i]
    programs.update({k: out[k][i] for k in CABLE_MASS_PROGRAM_UNITS if k in out})
    return programs


def limit_arrays(scenarios: Sequence[Scenario]) -> dict:
    """Return the ``[limits]`` of a batch of scenarios as arrays, with the cable's EF.

    ``axial_stiffness`` (N) is what ``max_strain`` is measured against, ``capacity``
    (m, ``[reel] capacity``) what the cable paid out is.
    """
    out = {
        k: np.array([getattr(s.limits, k) for s in scenarios], dtype=float)
        for k in ("retrieval_tolerance", "min_tension", "max_tension", "max_reel_speed",
                  "max_strain")
    }
    out["axial_stiffness"] = np.array([s.tether.axial_stiffness for s in scenarios],
                                      dtype=float)
    out["capacity"] = np.array([s.reel.capacity for s in scenarios], dtype=float)
    return out


@dataclass(frozen=True)
class Design:
    """A feedforward deployment law, sampled and callable, with its diagnostics.

    Attributes
    ----------
    scenario : Scenario
        What was designed.
    t : ndarray, shape (N,)
        Sample times, s.
    programs : dict of str to ndarray
        Sampled programs, units in :data:`tetherdeploy.core.deployment_law.PROGRAM_UNITS`
        (``length`` m, ``length_rate`` m/s, ``tension`` N, ``reel_length`` m, ...). On a
        cable with mass (``tether.linear_density > 0``) ``tension`` is the tension at the
        deployer end, and the programs of
        :data:`~tetherdeploy.core.deployment_law.CABLE_MASS_PROGRAM_UNITS` come too
        (``tension_far``, ``tension_max_along``, ``deployer_mass``, ...).
    coefficients : ndarray, shape (8,)
        Pitch polynomial ``c0..c7`` in ``t`` (rad/s^i).
    scalars : dict of str to float
        Diagnostics (see :data:`SUMMARY_UNITS`, plus the times of the extrema in s).
    violations : list of str
        One sentence per violated limit, with its time and value.
    """

    scenario: Scenario
    t: np.ndarray
    programs: dict
    coefficients: np.ndarray
    scalars: dict
    violations: list = field(default_factory=list)
    #: the law in an elliptic orbit (:class:`tetherdeploy.core.orbit_law.OrbitLaw`) that
    #: :meth:`evaluate` calls; None on a circle (the compiled law)
    orbit_law: Any = field(default=None, repr=False, compare=False)

    @property
    def feasible(self) -> bool:
        """True when no limit is violated."""
        return not self.violations

    def __getattr__(self, name: str) -> np.ndarray:
        programs = self.__dict__.get("programs", {})
        if name in programs:
            return programs[name]
        raise AttributeError(name)

    def summary(self) -> dict[str, Any]:
        """Return the ``design --json`` dictionary (SI units)."""
        out: dict[str, Any] = {k: float(self.scalars[k]) for k in SUMMARY_UNITS}
        out["pitch_coefficients"] = [float(c) for c in self.coefficients]
        out["feasible"] = self.feasible
        out["violations"] = list(self.violations)
        return out

    def evaluate(self, t) -> dict[str, np.ndarray]:
        """Return every program at arbitrary times ``t`` in ``[0, T_F]`` (s)."""
        t = np.asarray(t, dtype=float)
        T = self.scenario.deployment.duration
        if np.any((t < 0) | (t > T)):
            raise ValueError(f"t must lie in [0, {T:g}] s (the deployment)")
        if self.orbit_law is not None:
            return orbit_programs(self.orbit_law, t)
        return law_arrays(law_parameters([self.scenario]), self.coefficients, t,
                          self.gravity_integral_at(t))

    def gravity_integral_at(self, t) -> np.ndarray:
        """Return the gravity part ``G_g(t)`` of the length-law integral (dimensionless)."""
        if self.orbit_law is not None:
            return self.orbit_law.gravity_integral(t)
        return gravity_integral_at(
            np.asarray(t, dtype=float), self.t, self.programs["gravity_integral"],
            self.coefficients, self.scenario.orbit.rate,
        )

    def program(self, name: str):
        """Return the program ``name`` as a callable of time (s)."""
        names = self._program_names()
        if name not in names:
            raise KeyError(f"unknown program {name!r}: choose from {', '.join(names)}")
        return lambda t: self.evaluate(t)[name]

    def _program_names(self) -> list[str]:
        return [*PROGRAM_UNITS, *(k for k in CABLE_MASS_PROGRAM_UNITS if k in self.programs)]

    def to_xarray(self):
        """Return the sampled law as an xarray Dataset (time in s)."""
        import xarray as xr

        units = {**PROGRAM_UNITS, **CABLE_MASS_PROGRAM_UNITS}
        data = {
            k: ("time", self.programs[k], {"units": units[k]}) for k in self._program_names()
        }
        ds = xr.Dataset(data, coords={"time": ("time", self.t, {"units": "s"})})
        ds["pitch_coefficients"] = ("power", self.coefficients, {"units": "rad/s^power"})
        for k, u in SUMMARY_UNITS.items():
            ds.attrs[k] = float(self.scalars[k])
            ds.attrs[k + "_units"] = u
        ds.attrs["feasible"] = int(self.feasible)
        ds.attrs["violations"] = "\n".join(self.violations)
        ds.attrs["scenario"] = self.scenario.to_toml()
        return ds

    def to_csv(self, path: str | Path) -> None:
        """Write the sampled law as CSV, one column per program, units in the header."""
        names = self._program_names()
        units = {**PROGRAM_UNITS, **CABLE_MASS_PROGRAM_UNITS}
        from tetherdeploy.output_files import open_for_writing

        with open_for_writing(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time [s]"] + [f"{n} [{units[n]}]" for n in names])
            cols = np.column_stack([self.t] + [self.programs[n] for n in names])
            w.writerows([[repr(float(v)) for v in row] for row in cols])


def refuse_baseline(scenario: Scenario) -> None:
    """Refuse a scenario whose ``law.kind`` is not the paper's law.

    The closed form designed here, its batches, ranges, inverse design, sweeps and
    optimisation are the paper's law; a baseline is designed by
    :func:`tetherdeploy.laws.design_law` and flown by the simulation.
    """
    kind = scenario.law.kind
    if kind != "paper":
        raise ScenarioError(
            f"law.kind = {kind!r} is not allowed here: this designs the paper's law only "
            "(its permissible ranges, inverse design, sweeps and optimisation are the "
            "paper's); expected 'paper', or fly the baseline with simulate, run, "
            "montecarlo or compare")


def design(scenario: Scenario, *, samples: int | None = None) -> Design:
    """Design the feedforward law of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    samples : int, optional
        Number of samples of the programs over ``[0, T_F]``, at least 3 (default: at
        least 2001 and enough to resolve the spin).

    Returns
    -------
    Design

    Raises
    ------
    SingularLawError
        When the absolute spin ``omega + theta'`` reaches zero during deployment.
    ScenarioError
        When the pitch program cannot be computed to the accuracy the law needs
        (:func:`precision_problems`: too many turns for the duration), or a number of
        the law overflows (the message names the key that makes it so). An elliptic
        orbit is designed by :mod:`tetherdeploy.core.orbit_law` (:func:`elliptic_design`),
        on a massless cable or one with mass.
    CableModelError
        A :class:`ScenarioError` too: the tension reaches ``EF`` (or ``-EF``), outside
        the linear-elastic cable model (:func:`cable_model_problem`). A scenario whose
        ``law.kind`` is not ``"paper"`` is refused (:func:`refuse_baseline`).
    """
    refuse_baseline(scenario)
    if scenario.orbit.eccentricity > 0.0:
        return elliptic_design(scenario, samples=samples)
    p = law_parameters([scenario])
    dep = scenario.deployment
    args = (dep.initial_spin_rate, dep.final_spin_rate, dep.turns, dep.duration,
            scenario.orbit.rate)
    with np.errstate(all="ignore"):  # one evaluation of the closed form for every check
        try:  # one design: Python floats, the same numbers as the batch's arrays
            coeffs = closed_form_one(*args)[:, None]
            clear = pitch_error_clear(*args, coeffs[:, 0])
        except (OverflowError, ZeroDivisionError):  # NumPy's inf and NaN instead
            coeffs = closed_form_coefficients(
                p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega)
            clear = False
    problem = None if clear else precision_problems([scenario], p, coeffs)[0]
    if problem is not None:
        raise ScenarioError(problem)
    t_sing = spin_zero_crossing(coeffs[:, 0], scenario.orbit.rate,
                                scenario.deployment.duration)  # singular_time's
    if t_sing is not None:
        raise SingularLawError(singular_message(scenario, t_sing))
    with np.errstate(all="ignore"):
        out = law_batch(p, samples, coefficients=coeffs)
        massless_cable_scalars(out, scenario.tether.end_mass / 2.0)
    programs = _programs_of(out, 0)
    scalars = {
        k: float(v[0]) for k, v in out.items() if isinstance(v, np.ndarray) and v.ndim == 1
    }
    scalars["max_strain"] = scalars["max_tension"] / scenario.tether.axial_stiffness
    problem = cable_supply_problem(scenario, scalars)
    if problem is not None:
        raise ScenarioError(problem)
    problem = overflow_problem(scenario, scalars, programs)
    if problem is not None:
        raise ScenarioError(problem)
    problem = cable_model_problem(scenario, scalars)
    if problem is not None:
        raise CableModelError(problem, scalars)
    return Design(
        scenario=scenario,
        t=out["t"][0],
        programs=programs,
        coefficients=out["coefficients"][:, 0],
        scalars=scalars,
        violations=_violations(scenario, scalars),
    )


def orbit_programs(law, t, *, gravity: bool = False) -> dict[str, np.ndarray]:
    """Every program of :data:`PROGRAM_UNITS` of an elliptic-orbit law at ``t`` (s)
    (with ``gravity``, the ``gravity_integral`` too: the law computes it on the way).

    :meth:`~tetherdeploy.core.orbit_law.OrbitLaw.evaluate`'s, with the gravity-gradient
    torque ``-3 (mu/r^3) I sin theta cos theta`` (N m) and the angular momentum
    ``I (nu' + theta')`` (kg m^2/s) of the circle's law with ``mu/r^3`` and ``nu'``
    (``I = m* L^2``; on a cable with mass ``L^2 J(l)``, with the programs of
    :data:`CABLE_MASS_PROGRAM_UNITS` too).
    """
    ev, orbit = law.evaluate_with_orbit(t)
    k = orbit.gradient
    out = {name: ev[name] for name in PROGRAM_UNITS if name in ev}
    if gravity:
        out["gravity_integral"] = ev["gravity_integral"]
    if law.linear_density != 0.0:  # I = L^2 J(l) (docs/method.md, "A cable with mass")
        inertia = ev["moment_of_inertia"]
        out["gravity_torque"] = -1.5 * k * inertia * np.sin(2.0 * ev["pitch"])
        out["angular_momentum"] = inertia * (ev["orbit_rate"] + ev["spin_rate"])
        out.update({name: ev[name] for name in CABLE_MASS_PROGRAM_UNITS})
        return out
    L2 = ev["length"] ** 2
    out["gravity_torque"] = -1.5 * k * law.reduced_mass * L2 * np.sin(2.0 * ev["pitch"])
    out["angular_momentum"] = law.reduced_mass * L2 * (ev["orbit_rate"] + ev["spin_rate"])
    return out


def sampled_scalars(t: np.ndarray, P: dict, reduced_mass: float, stiffness: float) -> dict:
    """The diagnostics of a sampled design (SI units), by the rules of the compiled law's
    (:mod:`tetherdeploy.core.extrema`: refined extrema, the retrieval, the overshoot,
    Simpson's reel work, the payout off the spool); on a cable with mass (programs with
    ``tension_max_along``) the tensions along the cable and the deployer's mass too."""
    from scipy.integrate import simpson

    from tetherdeploy.core.extrema import hermite_max, refined_max, refined_min, retrieval_length

    L, Ld, T = P["length"], P["length_rate"], P["tension"]
    out: dict[str, float] = {"final_length": float(L[-1]), "initial_tension": float(T[0]),
                             "final_tension": float(T[-1])}
    for key, value in (("min_tension", refined_min(t, T)), ("max_tension", refined_max(t, T)),
                       ("max_elongation", refined_max(t, P["elongation"])),
                       ("max_reel_speed", refined_max(t, np.abs(P["reel_speed"])))):
        out[key], out[key + "_time"] = float(value[0]), float(value[1])
    total, t0, t1 = retrieval_length(t, L, Ld)
    out["retrieval_length"], out["retrieval_start"], out["retrieval_end"] = (
        float(total), float(t0), float(t1))
    top, top_t = hermite_max(t, L, Ld)
    out["overshoot"], out["overshoot_time"] = max(float(top) - float(L[-1]), 0.0), float(top_t)
    out["reel_work"] = float(simpson(T * Ld, x=t))
    pay, pay_t = refined_max(t, P["reel_length"])
    out["payout"], out["payout_time"] = float(pay) - float(P["reel_length"][0]), float(pay_t)
    if "tension_max_along" in P:  # a cable with mass: the compiled law's diagnostics
        for key, value in (("deployer_tension_max", refined_max(t, T)),
                           ("far_tension_max", refined_max(t, P["tension_far"])),
                           ("min_tension", refined_min(t, P["tension_min_along"])),
                           ("max_tension", refined_max(t, P["tension_max_along"]))):
            out[key], out[key + "_time"] = float(value[0]), float(value[1])
        out["min_deployer_mass"] = float(np.min(P["deployer_mass"]))
    else:
        for end in ("deployer", "far"):
            out[f"{end}_tension_max"] = out["max_tension"]
            out[f"{end}_tension_max_time"] = out["max_tension_time"]
        out["min_deployer_mass"] = 2.0 * reduced_mass
    out["max_strain"] = out["max_tension"] / stiffness
    return out


def elliptic_design(scenario: Scenario, *, samples: int | None = None) -> Design:
    """Design the law of ``scenario`` in its elliptic orbit (a massless cable or one with mass).

    The law of :func:`tetherdeploy.core.orbit_law.orbit_law` (docs/method.md, "The law
    in an elliptic orbit"), sampled as :func:`design` samples the circle's, with the
    same diagnostics, limits and refusals. ``samples`` as for :func:`design`.
    """
    from tetherdeploy.core.orbit_law import orbit_law

    o, dep, tt = scenario.orbit, scenario.deployment, scenario.tether
    with np.errstate(all="ignore"):
        try:
            law = orbit_law(initial_length=dep.initial_length,
                            initial_spin_rate=dep.initial_spin_rate,
                            final_spin_rate=dep.final_spin_rate, turns=dep.turns,
                            duration=dep.duration, reduced_mass=tt.end_mass / 2.0,
                            axial_stiffness=tt.axial_stiffness, semi_major_axis=o.radius,
                            eccentricity=o.eccentricity, mu=o.mu, true_anomaly=o.true_anomaly,
                            linear_density=tt.linear_density)
        except ValueError as exc:  # the absolute spin nu' + theta' reaches zero
            raise SingularLawError(
                f"deployment.turns = {dep.turns:g} with deployment.initial_spin_rate = "
                f"{dep.initial_spin_rate:g} rad/s and deployment.final_spin_rate = "
                f"{dep.final_spin_rate:g} rad/s in orbit.eccentricity = {o.eccentricity!r} "
                f"make the length law singular: {exc}") from None
        if not np.all(np.isfinite(law.coefficients)):
            key = _culprit(scenario)
            raise ScenarioError(f"{_value_of(scenario, key)} is not allowed: the pitch "
                                f"program's coefficients overflow; expected values for which "
                                f"they stay finite")
        n = int(samples or default_samples(law_parameters([scenario])))
        if n < 3:
            raise ValueError(f"samples = {n} is too few for the law: at least 3")
        t = dep.duration * np.linspace(0.0, 1.0, n)
        programs = orbit_programs(law, t, gravity=True)  # G_g once: a third of the cost
        scalars = sampled_scalars(t, programs, tt.end_mass / 2.0, tt.axial_stiffness)
    problem = cable_supply_problem(scenario, scalars)
    if problem is not None:
        raise ScenarioError(problem)
    problem = overflow_problem(scenario, scalars, programs)
    if problem is not None:
        raise ScenarioError(problem)
    problem = cable_model_problem(scenario, scalars)
    if problem is not None:
        raise CableModelError(problem, scalars)
    return Design(scenario=scenario, t=t, programs=programs, coefficients=law.coefficients,
                  scalars=scalars, violations=_violations(scenario, scalars), orbit_law=law)


def _singular_times(coeffs: np.ndarray, omega: np.ndarray, duration: np.ndarray) -> list:
    """Return :func:`spin_zero_crossing` of every design (s, or None), bit for bit.

    The same operations as the one-design function, with the companion-matrix
    eigenvalues of all designs in one batched call (LAPACK runs matrix by matrix, so
    each design gets the eigenvalues ``np.roots`` would give it); the few designs that
    ``np.roots`` would trim (a zero leading coefficient) take the one-design function.
    """
    P = coeffs.shape[1]
    T = [float(x) for x in duration]
    powers = np.array([[x**j for x in T] for j in range(7)])  # Python's pow, as there
    d = (np.arange(1, 8)[:, None] * coeffs[1:8]) * powers
    d[0] = d[0] + np.asarray(omega, dtype=float)
    out: list = [None] * P
    zero = d[0] == 0.0
    scale = np.max(np.abs(d), axis=0)
    regular = ~zero & np.any(d[1:] != 0, axis=0) & (d[6] != 0)
    for i in np.flatnonzero(~regular & ~zero):
        out[i] = spin_zero_crossing(coeffs[:, i], float(omega[i]), T[i])
    for i in np.flatnonzero(zero):
        out[i] = 0.0
    idx = np.flatnonzero(regular)
    if idx.size:
        poly = (d[::-1, idx] / scale[idx]).T  # np.roots' coefficients, highest first
        A = np.zeros((idx.size, 6, 6))
        A[:, np.arange(1, 6), np.arange(5)] = 1.0
        A[:, 0, :] = -poly[:, 1:] / poly[:, :1]
        roots = np.linalg.eigvals(A)
        real = np.where(np.abs(roots.imag) <= 1e-7, roots.real, np.nan)
        inside = np.where((real >= -1e-12) & (real <= 1 + 1e-12), real, np.inf)
        first = np.min(inside, axis=1)
        for m, i in enumerate(idx):
            if np.isfinite(first[m]):
                out[i] = float(np.clip(first[m], 0.0, 1.0) * T[i])
    return out


def design_batch_groups(scenarios: Sequence[Scenario], where: Sequence, **kwargs
                        ) -> tuple[list[tuple[list, dict]], list[tuple[Any, Exception]]]:
    """Design `scenarios` in one :func:`design_batch`; when the batch fails, each alone.

    One bad point must not sink all (as in a sweep). `where` labels each scenario
    (an index, a point of a box); `kwargs` go to :func:`design_batch`.

    Returns
    -------
    groups : list of (labels, output)
        The labels of the scenarios each :func:`design_batch` output holds, in order.
    failures : list of (label, exception)
        The scenarios that fail even alone.
    """
    try:
        return [(list(where), design_batch(scenarios, **kwargs))], []
    except Exception:  # noqa: BLE001 - one bad point must not sink all
        groups, failures = [], []
        for label, sc in zip(where, scenarios, strict=True):
            try:
                groups.append(([label], design_batch([sc], **kwargs)))
            except Exception as exc:  # noqa: BLE001 - reported to the caller
                failures.append((label, exc))
        return groups, failures


def _elliptic_points(scenarios, points, samples: int, programs: bool, out: dict,
                     problems: list, invalid: np.ndarray, singular: np.ndarray) -> dict:
    """Design the batch's points in an elliptic orbit (:func:`elliptic_design`) into
    ``out``; mark the refused ones ``invalid`` (their reason in ``problems``) and the
    singular ones ``singular``. Returns the singular points' reasons by index."""
    reasons = {}
    names = (*SCALARS, *CABLE_MASS_SCALARS, "max_strain")
    for i in points:
        try:
            d = elliptic_design(scenarios[i], samples=samples)
        except SingularLawError as exc:
            singular[i] = True
            reasons[int(i)] = str(exc)
            continue
        except ScenarioError as exc:  # CableModelError too
            problems[i] = str(exc)
            invalid[i] = True
            continue
        for k in names:
            out[k][i] = d.scalars[k]
        out["coefficients"][:, i] = d.coefficients
        if programs:
            out["t"][i] = d.t
            for k in (*PROGRAM_UNITS, "gravity_integral", *CABLE_MASS_PROGRAM_UNITS):
                if k in out and k in d.programs:
                    out[k][i] = d.programs[k]
    return reasons


def design_batch(scenarios: Sequence[Scenario], *, samples: int | None = None,
                 programs: bool = True) -> dict:
    """Design many scenarios at once, never raising for one bad point.

    Parameters
    ----------
    scenarios : sequence of Scenario
    samples : int, optional
        Samples per program, at least 3, the same for every design (default: enough for
        the fastest-spinning design, as :func:`design` chooses for one).
    programs : bool
        Return the sampled programs (``"t"``, the keys of
        :data:`~tetherdeploy.core.deployment_law.PROGRAM_UNITS` and
        ``"gravity_integral"``, each of shape (P, N)). Without them every scalar still
        comes back, faster: on a grid, storing the programs costs more than computing
        them.

    Returns
    -------
    dict
        The arrays of :func:`tetherdeploy.core.deployment_law.law_batch` (singular points
        set to NaN), the normalised margins of every constraint (``margin_<name>``,
        dimensionless), their slacks in the constraint's unit (``slack_<name>``,
        :data:`tetherdeploy.core.feasibility.SLACK_UNITS`), ``margin`` (NaN where
        singular) and ``binding`` (index into
        :data:`tetherdeploy.core.feasibility.CONSTRAINTS`),
        ``feasible`` (bool), ``status`` (:class:`~tetherdeploy.errors.Status`) and
        ``reason`` (str, empty when feasible).

    Raises
    ------
    ScenarioError
        A scenario whose ``law.kind`` is not ``"paper"`` (:func:`refuse_baseline`).
    """
    for s in scenarios:
        refuse_baseline(s)
    p = law_parameters(scenarios)
    with np.errstate(all="ignore"):
        coeffs = closed_form_coefficients(
            p.initial_spin_rate, p.final_spin_rate, p.turns, p.duration, p.omega
        )
    problems = precision_problems(scenarios, p, coeffs)
    invalid = np.array([m is not None for m in problems], dtype=bool)
    valid = np.flatnonzero(~invalid)
    # designed one by one by elliptic_design (the compiled law takes a circle)
    elliptic = np.array([s.orbit.eccentricity > 0.0 for s in scenarios], dtype=bool) & ~invalid
    # One sample count for the whole batch, as if it were computed in one block (from
    # the points that can be designed: a refused one may hold an infinite rate).
    if not samples:
        samples = default_samples(LawParameters(**{
            f.name: np.asarray(getattr(p, f.name))[valid] for f in dataclasses.fields(p)
        })) if valid.size else 3
    t_sing: list = [None] * len(scenarios)
    circle = np.flatnonzero(~invalid & ~elliptic)
    for i, ts in zip(circle, _singular_times(coeffs[:, circle], p.omega[circle],
                                             p.duration[circle]), strict=True):
        t_sing[i] = ts
    singular = np.array([ts is not None for ts in t_sing], dtype=bool)
    with np.errstate(all="ignore"):
        out = law_batch(p, samples, skip=singular | invalid | elliptic, programs=programs)
        massless_cable_scalars(out, p.reduced_mass)
        out["max_strain"] = out["max_tension"] / p.axial_stiffness
    singular_reasons = _elliptic_points(scenarios, np.flatnonzero(elliptic), samples,
                                        programs, out, problems, invalid, singular)
    for i in np.flatnonzero(~singular & ~invalid):
        problem = cable_supply_problem(scenarios[i], {"min_deployer_mass":
                                                      out["min_deployer_mass"][i]})
        if problem is None:
            problem = overflow_problem(scenarios[i], {k: out[k][i] for k in SUMMARY_UNITS})
        if problem is None:
            problem = cable_model_problem(scenarios[i], {k: out[k][i] for k in SCALARS})
        if problem is not None:
            problems[i] = problem
            invalid[i] = True
    if invalid.any():  # no numbers for a point that is not a valid design
        for k in (*SCALARS, *CABLE_MASS_SCALARS, "max_strain"):
            out[k][invalid] = np.nan
        if programs:
            for k in (*PROGRAM_UNITS, "gravity_integral",
                      *(k for k in CABLE_MASS_PROGRAM_UNITS if k in out)):
                out[k][invalid] = np.nan
    m = feasibility.margins(out, limit_arrays(scenarios), singular)
    margin, binding = feasibility.overall_margin(m)
    margin = np.where(invalid, np.nan, margin)
    for k, v in m.items():
        out["margin_" + k] = np.where(invalid, np.nan, v)
    for k, v in feasibility.slacks(out, limit_arrays(scenarios), singular).items():
        out["slack_" + k] = np.where(invalid, np.nan, v)
    out["margin"] = margin
    out["binding"] = binding
    out["feasible"] = margin >= 0
    status = np.where(singular, Status.SINGULAR, np.where(margin >= 0, Status.OK,
                                                          Status.INFEASIBLE))
    status = np.where(invalid, Status.INVALID, status)
    out["status"] = status.astype(int)
    scalar_keys = [k for k, v in out.items() if v.ndim == 1 and v.dtype.kind == "f"]
    columns = {k: out[k].tolist() for k in scalar_keys}
    reasons = []
    for i, s in enumerate(scenarios):
        if invalid[i]:
            reasons.append(problems[i])
        elif singular[i]:
            reasons.append(singular_reasons.get(i) or singular_message(s, t_sing[i]))
        else:
            reasons.append("; ".join(_violations(s, {k: c[i] for k, c in columns.items()})))
    out["reason"] = np.array(reasons, dtype=object)
    return out
