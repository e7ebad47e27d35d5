"""design_law(scenario) -> Design: the paper's law or a simpler length program.

``law.kind`` (:data:`~tetherdeploy.scenario.LAW_KINDS`) chooses the reel program.
``"paper"`` is :func:`tetherdeploy.feedforward.design`. The baselines prescribe the
distance ``L(t)`` between the bodies, from ``L0`` to the paper's ``L_F`` of the same
scenario in the same ``T_F`` (a fair comparison), held after ``T_F``; with
``s = t / T_F``:

- ``smoothstep``: ``L = L0 + (L_F - L0)(10 s^3 - 15 s^4 + 6 s^5)`` (zero speed and
  acceleration at both ends);
- ``exponential`` (Kissel's form): ``L = L0 (L_F / L0)^s``;
- ``constant_speed``: ``L = L0 + (L_F - L0) s`` (the speed jumps at both ends).

A baseline leaves the pitch free: its design integrates the in-plane pitch equation of
the rigid model under the prescribed length (docs/method.md, the paper's (1) with
``phi = 0``)::

    theta'' = -2 (omega + theta') L' / L - 3 omega^2 sin theta cos theta

from the push-off ``theta(0) = 0``, ``theta'(0) = w0`` (:func:`scipy.integrate.solve_ivp`,
DOP853), and takes its tension from the length equation, ``T = m* {L [(omega + theta')^2
+ omega^2 (3 cos^2 theta - 1)] - L''}``. The reel pays out, like the paper's law, the
unstretched length that this tension stretches to ``L``: ``l = L / (1 + T / EF)``. The
diagnostics (extrema, retrieval, reel work) and the feasibility against ``[limits]``
follow the rules of the paper's design (:mod:`tetherdeploy.core.extrema`,
``feedforward``'s violations), so a :class:`ProgramDesign` reads like a
:class:`~tetherdeploy.feedforward.Design`. Its derivatives (tension rate, reel
acceleration) are in closed form from the pitch equation, not finite differences.

Two kinds prescribe the tension, not the length (:data:`TENSION_LAWS`,
:mod:`tetherdeploy.core.tension_law`): the cable pays out under the law's tension from
the push-off of the paper's law (its ``L'(0)``) and stops at ``L_F`` at ``T_F``:

- ``friction``: the passive brake ``T = T_c + c L'``, ``(T_c, c)`` fitted by least
  squares so that ``L(T_F) = L_F`` and ``L'(T_F) = 0``;
- ``tension``: ``T = k1 (L - L_F) + k2 L' + m* L [(omega + theta')^2 + omega^2 (3 cos^2
  theta - 1)]``, critically damped (``k1 = m* w_n^2``, ``k2 = 2 m* w_n``), ``w_n`` the
  smallest that brings the closed-form length error at ``T_F`` within
  ``LENGTH_TOLERANCE / 10``.

Their design (:class:`TensionDesign`) integrates the in-plane pitch and length
equations under the law, with the same diagnostics and feasibility; a brake that cannot
stop the cable at ``L_F`` at ``T_F`` (within ``LENGTH_TOLERANCE``, and ``|L'(T_F)| T_F``
within it) is infeasible, with that reason. They fly in the ``payout`` model
(inextensible) and in ``elastic_reel``, whose reel holds the elastic cable at the law's
tension (its law mode).

The baselines are designed for a massless cable (``tether.linear_density = 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from tetherdeploy.core.tension_law import (
    TENSION_KINDS,
    PlanarStart,
    TensionLaw,
    brake_law,
    fly_planar,
    tension_gains,
)
from tetherdeploy.errors import ScenarioError
from tetherdeploy.feedforward import (
    SUMMARY_UNITS,
    CableModelError,
    Design,
    _violations,
    cable_model_problem,
    sampled_scalars,
)
from tetherdeploy.feedforward import design as paper_design
from tetherdeploy.run_metrics import LENGTH_TOLERANCE
from tetherdeploy.scenario import LAW_KINDS, Scenario

__all__ = ["BASELINES", "LAW_KINDS", "PITCH_RTOL", "TENSION_LAWS", "ProgramDesign",
           "TensionDesign", "design_law", "length_program", "paper_scenario"]

#: The kinds whose output is the tension (the cable pays out against it).
TENSION_LAWS = TENSION_KINDS

#: The length programs (every kind but the paper's law and the tension laws).
BASELINES = tuple(k for k in LAW_KINDS if k != "paper" and k not in TENSION_LAWS)

#: Relative (and, in rad and rad/s, absolute) tolerance of the pitch integration of a
#: baseline's design. Its error over the paper's 70 turns is then about 1e-9 rad
#: (measured against rtol 1e-13), far below the misses the baselines are compared by.
PITCH_RTOL = 1e-12


def paper_scenario(scenario: Scenario) -> Scenario:
    """Return ``scenario`` with ``law.kind = "paper"`` (the law its baselines end like)."""
    if scenario.law.kind == "paper":
        return scenario
    return scenario.with_overrides({"law.kind": "paper"})


def length_program(kind: str, L0: float, LF: float, duration: float, t) -> tuple:
    """Return ``L`` and its first four time derivatives of a baseline at times ``t``.

    Parameters
    ----------
    kind : str
        One of :data:`BASELINES`.
    L0, LF : float
        Length at ``t = 0`` and at ``t = duration``, m.
    duration : float
        ``T_F``, s.
    t : array_like
        Times in ``[0, duration]``, s.

    Returns
    -------
    tuple of 5 ndarrays
        ``L`` m, ``L'`` m/s, ``L''`` m/s^2, ``L'''`` m/s^3, ``L''''`` m/s^4.
    """
    t = np.asarray(t, dtype=float)
    s = t / duration
    dL = LF - L0
    if kind == "smoothstep":
        p = s**3 * (10.0 + s * (-15.0 + 6.0 * s))
        p1 = 30.0 * s**2 * (1.0 - s) ** 2
        p2 = 60.0 * s * (1.0 + s * (-3.0 + 2.0 * s))
        p3 = 60.0 + s * (-360.0 + 360.0 * s)
        p4 = -360.0 + 720.0 * s
        return (L0 + dL * p, dL * p1 / duration, dL * p2 / duration**2,
                dL * p3 / duration**3, dL * p4 / duration**4)
    if kind == "exponential":
        k = math.log(LF / L0) / duration
        L = L0 * np.exp(k * t)
        return L, k * L, k**2 * L, k**3 * L, k**4 * L
    if kind == "constant_speed":
        zero = np.zeros_like(t)
        return L0 + dL * s, zero + dL / duration, zero, zero, zero
    raise ScenarioError(f"law.kind = {kind!r} is not allowed: expected one of "
                        + ", ".join(repr(k) for k in BASELINES) + " (a length program)")


@dataclass(frozen=True)
class ProgramDesign(Design):
    """A baseline's design: a prescribed length program, its pitch, tension and reel.

    The attributes of :class:`~tetherdeploy.feedforward.Design`, with ``coefficients``
    NaN (no pitch polynomial: the pitch is integrated) and ``kind`` the baseline
    (:data:`BASELINES`). The ``gravity_integral`` program is NaN: it belongs to the
    paper's length law.
    """

    kind: str = "smoothstep"

    def summary(self) -> dict[str, Any]:
        """Return the diagnostics (SI units), the feasibility and the law's kind."""
        out: dict[str, Any] = {k: float(self.scalars[k]) for k in SUMMARY_UNITS}
        out["law"] = self.kind
        out["feasible"] = self.feasible
        out["violations"] = list(self.violations)
        return out

    def evaluate(self, t) -> dict[str, np.ndarray]:
        """Return every program at times ``t`` in ``[0, T_F]`` (s).

        The length programs in closed form; the others by the cubic Hermite
        interpolant of their samples and derivatives (linear where no derivative is
        sampled).
        """
        t = np.asarray(t, dtype=float)
        T = self.scenario.deployment.duration
        if np.any((t < 0) | (t > T)):
            raise ValueError(f"t must lie in [0, {T:g}] s (the deployment)")
        P = self.programs
        L, Ld, Ldd, _, _ = length_program(self.kind, float(P["length"][0]),
                                          float(P["length"][-1]), T, t)
        slopes = {"pitch": "spin_rate", "spin_rate": "spin_accel", "tension": "tension_rate",
                  "reel_length": "reel_speed", "reel_speed": "reel_accel"}
        out = {"length": L, "length_rate": Ld, "length_accel": Ldd}
        for name in self._program_names():
            if name in out:
                continue
            if name in slopes:
                out[name] = CubicHermiteSpline(self.t, P[name], P[slopes[name]])(t)
            else:
                out[name] = np.interp(t, self.t, P[name])
        return out

    def gravity_integral_at(self, t) -> np.ndarray:
        """Refused: the gravity integral belongs to the paper's length law."""
        raise ScenarioError(f"law.kind = {self.kind!r} is not allowed here: a length "
                            "program has no gravity integral (it belongs to the paper's "
                            "law, law.kind = 'paper')")


@dataclass(frozen=True)
class TensionDesign(ProgramDesign):
    """The design of a law whose output is the tension (``friction`` or ``tension``).

    The attributes of :class:`ProgramDesign`, with ``law`` the fitted
    :class:`~tetherdeploy.core.tension_law.TensionLaw` (its constants in SI units).
    """

    law: TensionLaw | None = None

    @property
    def law_constants(self) -> tuple:
        """``(T0 N, k1 N/m, k2 N s/m, L_F m, feed-forward 1 or 0, T_F s)``: what the
        ``payout`` and ``elastic_reel`` models fly."""
        w = self.law
        return (float(w.offset), float(w.stiffness), float(w.damping),
                float(w.final_length), 1.0 if w.feed_forward else 0.0,
                float(self.scenario.deployment.duration))

    def summary(self) -> dict[str, Any]:
        """Return the diagnostics, the feasibility, the kind and the law's constants."""
        out = super().summary()
        out["law_offset"] = float(self.law.offset)
        out["law_stiffness"] = float(self.law.stiffness)
        out["law_damping"] = float(self.law.damping)
        return out

    def evaluate(self, t) -> dict[str, np.ndarray]:
        """Return every program at times ``t`` in ``[0, T_F]`` (s): the cubic Hermite
        interpolant of the samples and their derivatives (linear where none is
        sampled)."""
        t = np.asarray(t, dtype=float)
        T = self.scenario.deployment.duration
        if np.any((t < 0) | (t > T)):
            raise ValueError(f"t must lie in [0, {T:g}] s (the deployment)")
        P = self.programs
        slopes = {"pitch": "spin_rate", "spin_rate": "spin_accel", "tension": "tension_rate",
                  "reel_length": "reel_speed", "reel_speed": "reel_accel",
                  "length": "length_rate", "length_rate": "length_accel"}
        out = {}
        for name in self._program_names():
            if name in slopes:
                out[name] = CubicHermiteSpline(self.t, P[name], P[slopes[name]])(t)
            else:
                out[name] = np.interp(t, self.t, P[name])
        return out


def _pitch(kind: str, scenario: Scenario, LF: float, t: np.ndarray) -> np.ndarray:
    """Integrate the in-plane pitch under the program; return ``(theta, theta')`` rows."""
    dep = scenario.deployment
    omega = scenario.orbit.rate
    L0, TF = dep.initial_length, dep.duration

    def rhs(time, y):
        L, Ld, _, _, _ = length_program(kind, L0, LF, TF, time)
        return (y[1], -2.0 * (omega + y[1]) * Ld / L
                - 1.5 * omega**2 * math.sin(2.0 * y[0]))

    sol = solve_ivp(rhs, (0.0, TF), [0.0, dep.initial_spin_rate], method="DOP853",
                    t_eval=t, rtol=PITCH_RTOL, atol=PITCH_RTOL)
    if sol.status != 0 or sol.y.shape[1] != t.size:
        raise ScenarioError(f"law.kind = {kind!r} is not allowed with this scenario: the "
                            f"pitch under its length program cannot be integrated "
                            f"({sol.message})")
    return sol.y


def _massless_only(kind: str, scenario: Scenario) -> None:
    """Refuse what the baselines are not designed for: an ellipse, a cable with mass."""
    rho, e = scenario.tether.linear_density, scenario.orbit.eccentricity
    if e > 0.0:  # the pitch and tension of the baselines are the circular orbit's
        raise ScenarioError(f"law.kind = {kind!r} is not allowed with orbit.eccentricity = "
                            f"{e!r}: the baseline laws are designed for a circular orbit "
                            "(expected law.kind = 'paper', or orbit.eccentricity = 0)")
    if rho > 0.0:
        raise ScenarioError(f"law.kind = {kind!r} is not allowed with "
                            f"tether.linear_density = {rho:g} kg/m: the length programs are "
                            "designed for a massless cable (expected law.kind = 'paper', or "
                            "tether.linear_density = 0)")


def _against_the_paper(kind: str, scenario: Scenario) -> tuple:
    """Return the paper's design of ``scenario`` (its samples and its ``L_F``: the fair end
    of a baseline), ``L_F`` (m), the orbital rate (rad/s), the reduced mass m* of the two
    equal end bodies (kg) and the axial stiffness EF (N)."""
    _massless_only(kind, scenario)
    paper = paper_design(paper_scenario(scenario))
    return (paper, float(paper.scalars["final_length"]), scenario.orbit.rate,
            0.5 * scenario.tether.end_mass, scenario.tether.axial_stiffness)


def _baseline(kind: str, scenario: Scenario) -> ProgramDesign:
    paper, LF, omega, ms, EF = _against_the_paper(kind, scenario)
    t, dep = paper.t, scenario.deployment
    L, L1, L2, L3, L4 = length_program(kind, dep.initial_length, LF, dep.duration, t)
    L[-1] = LF  # the program's end is the paper's L_F, not its rounding
    with np.errstate(all="ignore"):
        th, th1 = _pitch(kind, scenario, LF, t)
        s2, c2 = np.sin(2.0 * th), np.cos(2.0 * th)
        w = omega + th1
        th2 = -2.0 * w * L1 / L - 1.5 * omega**2 * s2
        th3 = (-2.0 * th2 * L1 / L - 2.0 * w * (L2 / L - (L1 / L) ** 2)
               - 3.0 * omega**2 * c2 * th1)
        # T = m* (L A - L''), A = w^2 + omega^2 (3 cos^2 theta - 1)
        A = w**2 + omega**2 * (1.5 * (1.0 + c2) - 1.0)
        A1 = 2.0 * w * th2 - 3.0 * omega**2 * s2 * th1
        A2 = 2.0 * th2**2 + 2.0 * w * th3 - 3.0 * omega**2 * (2.0 * c2 * th1**2 + s2 * th2)
        T = ms * (L * A - L2)
        T1 = ms * (L1 * A + L * A1 - L3)
        T2 = ms * (L2 * A + 2.0 * L1 * A1 + L * A2 - L4)
        programs = _reel_programs(th, th1, th2, L, L1, L2, T, T1, T2, omega, ms, EF)
    scalars = _checked_scalars(kind, scenario, t, programs, "length program")
    return ProgramDesign(scenario=scenario, t=t, programs=programs,
                         coefficients=np.full(8, np.nan), scalars=scalars,
                         violations=_violations(scenario, scalars), kind=kind)


def _tension_design(kind: str, scenario: Scenario) -> TensionDesign:
    paper, LF, omega, ms, EF = _against_the_paper(kind, scenario)
    t, dep = paper.t, scenario.deployment
    TF = dep.duration
    start = PlanarStart(omega=omega, reduced_mass=ms, initial_length=dep.initial_length,
                        initial_length_rate=float(paper.programs["length_rate"][0]),
                        initial_spin_rate=dep.initial_spin_rate, final_length=LF,
                        duration=TF)
    extra = []
    try:
        if kind == "tension":
            law = tension_gains(start, LENGTH_TOLERANCE)
        else:
            fit = brake_law(start, LENGTH_TOLERANCE)
            law = fit.law
            if not (abs(fit.length_miss) <= LENGTH_TOLERANCE
                    and abs(fit.rate_miss) * TF <= LENGTH_TOLERANCE):
                extra.append(f"no brake stops the cable at L_F = {LF:.6g} m at T_F = "
                             f"{TF:g} s: the best (T_c = {law.offset:.4g} N, c = "
                             f"{law.damping:.4g} N s/m) ends {fit.length_miss:+.3g} m off "
                             f"at {fit.rate_miss:+.3g} m/s (allowed {LENGTH_TOLERANCE:g} m, "
                             f"and {LENGTH_TOLERANCE / TF:.3g} m/s)")
        th, th1, L, L1 = fly_planar(start, law, t, rtol=PITCH_RTOL, atol=PITCH_RTOL)
    except ValueError as exc:
        raise ScenarioError(f"law.kind = {kind!r} is not allowed with this scenario: "
                            f"{exc}") from None
    with np.errstate(all="ignore"):
        s2, c2 = np.sin(2.0 * th), np.cos(2.0 * th)
        w = omega + th1
        A = w**2 + omega**2 * (1.5 * (1.0 + c2) - 1.0)  # the feed-forward's bracket
        T = law.tension(th, th1, L, L1, omega, ms)
        th2 = -2.0 * w * L1 / L - 1.5 * omega**2 * s2
        L2 = L * A - T / ms
        A1 = 2.0 * w * th2 - 3.0 * omega**2 * s2 * th1
        T1 = law.stiffness * L1 + law.damping * L2
        if law.feed_forward:
            T1 = T1 + ms * (L1 * A + L * A1)
        # the tension's second derivative (for the reel's acceleration) from T1's samples
        T2 = np.gradient(T1, t)
        programs = _reel_programs(th, th1, th2, L, L1, L2, T, T1, T2, omega, ms, EF)
    scalars = _checked_scalars(kind, scenario, t, programs, "law")
    return TensionDesign(scenario=scenario, t=t, programs=programs,
                         coefficients=np.full(8, np.nan), scalars=scalars,
                         violations=extra + _violations(scenario, scalars), kind=kind,
                         law=law)


def _reel_programs(th, th1, th2, L, L1, L2, T, T1, T2, omega: float, ms: float,
                   EF: float) -> dict:
    """The programs of a sampled pitch, length and tension (SI units).

    The reel pays out ``l = L u``, ``u = EF / (EF + T)``: the unstretched length this
    tension stretches to ``L`` (the length programs are elasticity-compensated).
    """
    u = EF / (EF + T)
    u1 = -EF * T1 / (EF + T) ** 2
    u2 = -EF * T2 / (EF + T) ** 2 + 2.0 * EF * T1**2 / (EF + T) ** 3
    reel = L * u
    return {
        "pitch": th, "spin_rate": th1, "spin_accel": th2,
        "length": L, "length_rate": L1, "length_accel": L2,
        "tension": T, "tension_rate": T1, "elongation": L - reel,
        "reel_length": reel, "reel_speed": L1 * u + L * u1,
        "reel_accel": L2 * u + 2.0 * L1 * u1 + L * u2,
        "gravity_torque": -1.5 * omega**2 * ms * L**2 * np.sin(2.0 * th),
        "angular_momentum": ms * L**2 * (omega + th1),
        "gravity_integral": np.full(L.size, np.nan),
    }


def _checked_scalars(kind: str, scenario: Scenario, t: np.ndarray, programs: dict,
                     what: str) -> dict:
    """The design's diagnostics; a tension outside the cable model or a number that is not
    finite refused, naming ``law.kind``."""
    tt = scenario.tether
    scalars = sampled_scalars(t, programs, tt.end_mass / 2.0, tt.axial_stiffness)
    problem = cable_model_problem(scenario, scalars)
    if problem is not None:
        raise CableModelError(f"law.kind = {kind!r}: {problem}", scalars)
    bad = [k for k in SUMMARY_UNITS if not math.isfinite(scalars[k])]
    if bad:
        raise ScenarioError(f"law.kind = {kind!r} is not allowed with this scenario: its "
                            f"{bad[0].replace('_', ' ')} is not finite; expected a scenario "
                            f"whose {what} has finite tension and reel speed")
    return scalars


def design_law(scenario: Scenario, *, samples: int | None = None) -> Design:
    """Design the reel program that ``scenario.law.kind`` chooses.

    Parameters
    ----------
    scenario : Scenario
    samples : int, optional
        Samples of the programs over ``[0, T_F]`` (the paper's law only; a baseline
        takes the paper's sample times).

    Returns
    -------
    Design
        The paper's :class:`~tetherdeploy.feedforward.Design` for ``"paper"``, else a
        :class:`ProgramDesign` with the same diagnostics and feasibility.

    Raises
    ------
    ScenarioError
        A baseline on a cable with mass, or outside the cable model
        (:class:`~tetherdeploy.feedforward.CableModelError`); as
        :func:`~tetherdeploy.feedforward.design` for the paper's law (whose ``L_F`` a
        baseline ends at).
    SingularLawError
        When the paper's law of the scenario is singular.
    """
    kind = scenario.law.kind
    if kind == "paper":
        return paper_design(scenario, samples=samples)
    if samples is not None:
        raise ScenarioError(f"samples = {samples!r} is not allowed with law.kind = "
                            f"{kind!r}: a length program takes the paper's sample times "
                            "(expected None)")
    if kind in TENSION_LAWS:
        return _tension_design(kind, scenario)
    return _baseline(kind, scenario)
