"""Inverse design: the value of one parameter that gives a target diagnostic."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tetherdeploy.errors import ScenarioError, SolveError, TetherDeployError
from tetherdeploy.feedforward import SUMMARY_UNITS, CableModelError, design
from tetherdeploy.scenario import Scenario, key_unit, parse_number


@dataclass(frozen=True)
class SolveResult:
    """Outcome of :func:`solve_for`.

    Attributes
    ----------
    parameter : str
        The ``section.key`` solved for.
    value : float
        Its value, in its unit.
    target : str
        The diagnostic matched (a key of ``design --json``).
    achieved : float
        The diagnostic at ``value``, in its unit.
    scenario : Scenario
        The scenario with ``value`` in place.
    """

    parameter: str
    value: float
    target: str
    achieved: float
    scenario: Scenario

    def to_dict(self) -> dict:
        """Return the ``solve --json`` dictionary."""
        return {"parameter": self.parameter, "value": self.value, self.target: self.achieved}


def solve_for(
    scenario: Scenario,
    key: str,
    target: str = "final_length",
    value: float = 16.0,
    *,
    tol: float = 1e-9,
    bounds: tuple[float, float] | None = None,
) -> SolveResult:
    """Find the value of ``key`` for which ``design(...).summary()[target] == value``.

    The bracket grows geometrically from the scenario's current value (or is
    ``bounds``); Brent's method then solves to ``tol`` in the target's unit.

    Parameters
    ----------
    scenario : Scenario
    key : str
        Parameter to vary, e.g. ``"deployment.initial_length"``,
        ``"deployment.final_spin_rate"`` or ``"deployment.initial_spin_rate"``.
    target : str
        A numeric key of :meth:`Design.summary` (default ``"final_length"``).
    value : float
        Wanted value of ``target`` in its unit.
    tol : float
        Allowed error on ``target`` (default 1e-9 m for a length).
    bounds : (float, float), optional
        Search interval for ``key``.

    Raises
    ------
    SolveError
        When no value in the searched interval reaches the target.
    """
    if target not in SUMMARY_UNITS:
        raise ScenarioError(
            f"target = {target!r} is not allowed: choose one of {', '.join(SUMMARY_UNITS)}"
        )
    want = parse_number(f"target {target} value", value)
    x0 = scenario.get(key)

    seen: list[tuple[float, float]] = []  # (x, target) of every valid design tried

    def f(x: float) -> float:
        try:
            got = design(scenario.with_overrides({key: x})).scalars[target]
        except CableModelError as exc:  # outside the cable model: search on, refuse the answer
            got = exc.scalars[target]
        except TetherDeployError:
            return np.nan
        seen.append((float(x), float(got)))
        return got - want

    f0 = f(x0)
    if np.isnan(f0):
        raise SolveError(f"{key} = {x0!r}: the starting scenario has no valid design")
    if bounds is not None:
        a, b = map(float, bounds)
        fa, fb = f(a), f(b)
        if not fa * fb <= 0:  # no sign change at the ends (or one invalid): look inside
            xs = np.linspace(a, b, 17)
            fs = [fa, *(f(x) for x in xs[1:-1]), fb]
            for i in range(len(xs) - 1):
                if fs[i] * fs[i + 1] <= 0:  # False when either is NaN
                    a, b, fa, fb = xs[i], xs[i + 1], fs[i], fs[i + 1]
                    break
    else:
        a = b = x0
        fa = fb = f0
        open_a = open_b = True
        step = max(abs(x0), 1.0) * 0.05
        for _ in range(60):
            if fa * fb <= 0:
                break
            na, nb = a - step, b + step
            # A side that met an invalid design (singular, refused, non-finite) stops
            # growing there: the designs beyond are no better, and trying them only costs.
            fna = f(na) if open_a else np.nan
            fnb = f(nb) if open_b else np.nan
            if not np.isnan(fna):
                a, fa = na, fna
            else:
                open_a = False
            if not np.isnan(fnb):
                b, fb = nb, fnb
            else:
                open_b = False
            if not (open_a or open_b):
                break
            step *= 1.6
    if np.isnan(fa) or np.isnan(fb) or fa * fb > 0:
        reached = [y for x, y in seen if a <= x <= b] or [y for _, y in seen]
        unit = SUMMARY_UNITS[target]
        raise SolveError(
            f"no value of {key} in [{a:.6g}, {b:.6g}] gives {target} = {want:g} {unit}:"
            f" over that interval it reaches only {min(reached):.6g} to {max(reached):.6g}"
            f" {unit} ({len(reached)} designs tried; beyond it the designs are invalid or"
            f" the search stopped); expected a target in that interval or other bounds"
        )
    x = brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    try:
        best = design(scenario.with_overrides({key: x}))
    except CableModelError as exc:
        raise CableModelError(
            f"{key} = {x:.6g} {key_unit(key)} gives {target} = {want:g} "
            f"{SUMMARY_UNITS[target]}, but {exc}", exc.scalars) from None
    achieved = best.scalars[target]
    if abs(achieved - want) > tol * max(1.0, abs(want)):
        raise SolveError(
            f"{key}: reached {target} = {achieved!r}, not within {tol:g} of {want:g}"
        )
    return SolveResult(key, float(x), target, float(achieved), best.scenario)
