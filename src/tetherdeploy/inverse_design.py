"""Inverse design: the value of one parameter that gives a target diagnostic.

:func:`solve_for` solves for one parameter; :func:`target_reach` finds the interval a
target reaches over a box of parameters (what ``optimize`` and ``pareto`` check
first), with why each end of it ends; :func:`momentum_needs` says, by angular
momentum, what a final length would need.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from tetherdeploy.errors import (
    ScenarioError,
    SingularLawError,
    SolveError,
    Status,
    TargetOutOfReachError,
    TetherDeployError,
)
from tetherdeploy.feedforward import (
    SUMMARY_UNITS,
    CableModelError,
    design,
    design_batch_groups,
)
from tetherdeploy.scenario import Scenario, key_unit, parse_number

#: The keys that set the final length by angular momentum, in the order named.
MOMENTUM_KEYS = ("deployment.initial_spin_rate", "deployment.initial_length",
                 "deployment.final_spin_rate")

#: What the law's singularity means, in words.
SPIN_REVERSES = "the spin reverses (the absolute spin omega + theta' reaches zero)"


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


def _check_bounds(key: str, bounds) -> tuple[float, float]:
    """Return ``bounds`` as floats: finite, increasing, both allowed values of ``key``."""
    try:
        lower, upper = bounds
    except (TypeError, ValueError):
        raise ScenarioError(f"bounds = {str(bounds)[:60]!r} is not allowed: expected "
                            "(lower, upper)") from None
    try:
        lo = parse_number("lower", lower)
        hi = parse_number("upper", upper)
    except ScenarioError as exc:
        raise ScenarioError(f"{exc} (a bound of {key})") from None
    unit = key_unit(key)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ScenarioError(f"lower = {lo:g}, upper = {hi:g} is not allowed for {key}: "
                            f"expected finite bounds with lower < upper ({unit})")
    return lo, hi


def _check_bound_values(scenario: Scenario, key: str, lo: float, hi: float) -> None:
    """Refuse a bound that is no allowed value of ``key`` (the message names it)."""
    for name, v in (("lower", lo), ("upper", hi)):
        try:
            scenario.with_overrides({key: v})
        except ScenarioError as exc:
            text = str(exc)
            text = text.split(" is not allowed: ", 1)[-1] if " is not allowed: " in text \
                else text
            raise ScenarioError(f"{name} = {v:g} is not allowed for {key}: {text[:200]}"
                                ) from None


def _unit_note(key: str) -> str:
    unit = key_unit(key)
    return "" if unit in ("1", "") else f" {unit}"


def _beyond(exc_or_reason, status: int | None = None) -> str:
    """Return what makes a design invalid, in a few words (for "why a bracket ends")."""
    if isinstance(exc_or_reason, SingularLawError) or status == int(Status.SINGULAR):
        return SPIN_REVERSES
    text = " ".join(str(exc_or_reason).split())
    if " is not allowed: " in text:
        text = text.split(" is not allowed: ", 1)[1]
    text = text.split("; expected", 1)[0]
    return ("the design is refused: " + text)[:200]


def momentum_needs(scenario: Scenario, value: float, keys=(), reached: float | None = None
                   ) -> str:
    """Return, in words, what a final length of ``value`` m needs by angular momentum.

    A massless cable keeps the relative angular momentum ``K = m* L^2 (nu' + theta')``
    constant, so ``L_F = L0 sqrt((nu'(0) + w0)/(nu'(T_F) + wF))`` (``nu'`` the orbital
    frame's rate, rad/s: ``omega`` on a circle, the true anomaly's rate at push-off and
    at ``T_F`` in an ellipse; the gravity gradient and a cable's mass change it
    little). Each key of
    :data:`MOMENTUM_KEYS` among ``keys`` (all three when none is) gets the value it
    would need alone, the others held as ``scenario`` has them.

    Parameters
    ----------
    scenario : Scenario
        The design to start from (usually the closest one found).
    value : float
        The final length wanted, m.
    keys : sequence of str
        The parameters that may change (the varied ones).
    reached : float, optional
        The design's own final length at ``scenario``, m; the needs then scale it by
        the same law (its gravity and cable-mass factors held). Default: the massless
        closed form.

    Returns
    -------
    str
        The sentence; empty when no positive final length can be reached this way.
    """
    v = float(value)
    d = scenario.deployment
    om0, omF = frame_rates(scenario)
    L0, w0, wF = d.initial_length, d.initial_spin_rate, d.final_spin_rate
    a0, aF = om0 + w0, omF + wF
    if not (math.isfinite(v) and v > 0 and a0 * aF > 0):
        return ""
    L = float(reached) if reached is not None and reached > 0 else L0 * math.sqrt(a0 / aF)
    r = v / L
    needs = {
        "deployment.initial_spin_rate": a0 * r * r - om0,
        "deployment.initial_length": L0 * r,
        "deployment.final_spin_rate": aF / (r * r) - omF,
    }
    named = [k for k in keys if k in needs] or list(MOMENTUM_KEYS)
    parts = " or ".join(f"{k} near {needs[k]:.4g} {key_unit(k)}" for k in named)
    start = ", ".join(f"{k} = {scenario.get(k):.4g} {key_unit(k)}" for k in MOMENTUM_KEYS)
    alone = ", each alone" if len(named) > 1 else ""
    if scenario.orbit.eccentricity == 0.0:
        law = ("m* L^2 (omega + theta') constant, so L_F = L0 sqrt((omega + w0)/"
               "(omega + wF))")
    else:  # the frame turns at nu'(t): its rates at both ends
        law = (f"m* L^2 (nu' + theta') constant, so L_F = L0 sqrt((nu'(0) + w0)/"
               f"(nu'(T_F) + wF)) with the orbit's nu'(0) = {om0:.6g} rad/s and nu'(T_F) = "
               f"{omF:.6g} rad/s")
    return (f"by angular momentum (a massless cable keeps {law}) final_length = {v:g} m "
            f"needs {parts} (from {start}, where L_F = {L:.6g} m{alone})")


def frame_rates(scenario: Scenario) -> tuple[float, float]:
    """Return the orbital frame's rate ``nu'`` at push-off and at ``T_F``, rad/s.

    On a circle both are the orbital rate ``omega``
    (:attr:`~tetherdeploy.scenario.Orbit.rate`), exactly; in an ellipse the true
    anomaly's rate on the Kepler orbit
    (:func:`~tetherdeploy.core.orbit_motion.orbit_state`).
    """
    o = scenario.orbit
    if o.eccentricity == 0.0:
        return o.rate, o.rate
    from tetherdeploy.core.orbit_motion import orbit_state

    rate = orbit_state([0.0, scenario.deployment.duration], semi_major_axis=o.radius,
                       eccentricity=o.eccentricity, mu=o.mu,
                       true_anomaly=o.true_anomaly).nu_dot
    return float(rate[0]), float(rate[1])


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
        Search interval for ``key``, in its unit: finite, lower < upper, both allowed
        values of ``key`` (``solve --from/--to``). The scenario's own value need not
        lie inside, nor design.

    Raises
    ------
    ScenarioError
        Bad input: an unknown target, a value that is no number, bounds that are not
        finite and increasing or not allowed values of ``key``.
    TargetOutOfReachError
        A :class:`SolveError` (exit code 1 on the command line): no value in the
        searched interval reaches the target. The message gives
        the interval reached, why each end of the search ends (the spin reverses
        beyond it, a refused design, the bounds) and, for ``final_length``, what the
        target needs by angular momentum (:func:`momentum_needs`).
    """
    from tetherdeploy.feedforward import refuse_baseline

    refuse_baseline(scenario)  # a study of the paper's law: law.kind = "paper"
    if target not in SUMMARY_UNITS:
        raise ScenarioError(
            f"target = {target!r} is not allowed: choose one of {', '.join(SUMMARY_UNITS)}"
        )
    want = parse_number(f"target {target} value", value)
    x0 = scenario.get(key)
    unit, xunit = SUMMARY_UNITS[target], key_unit(key)
    if bounds is not None:
        lo, hi = _check_bounds(key, bounds)
        _check_bound_values(scenario, key, lo, hi)

    seen: list[tuple[float, float]] = []  # (x, target) of every valid design tried
    refused: dict[float, Exception] = {}  # x -> why no design there

    def f(x: float) -> float:
        try:
            got = design(scenario.with_overrides({key: x})).scalars[target]
        except CableModelError as exc:  # outside the cable model: search on, refuse the answer
            got = exc.scalars[target]
        except TetherDeployError as exc:
            refused[float(x)] = exc
            return np.nan
        seen.append((float(x), float(got)))
        return got - want

    def stop(side: str, at: float) -> str:
        return f"beyond the {side} end, at {at:.6g} {xunit}, {_beyond(refused[at])}"

    ends: list[str] = []
    if bounds is not None:
        a, b = lo, hi
        fa, fb = f(a), f(b)
        ends = [f"the bounds {a:g} and {b:g} {xunit} end the interval"]
        if not fa * fb <= 0:  # no sign change at the ends (or one invalid): look inside
            xs = np.linspace(a, b, 17)
            fs = [fa, *(f(x) for x in xs[1:-1]), fb]
            for i in range(len(xs) - 1):
                if fs[i] * fs[i + 1] <= 0:  # False when either is NaN
                    a, b, fa, fb = xs[i], xs[i + 1], fs[i], fs[i + 1]
                    break
    else:
        f0 = f(x0)
        if np.isnan(f0):
            raise SolveError(f"{key} = {x0!r}: the starting scenario has no valid design"
                             f" ({_beyond(refused[float(x0)])}); expected a scenario that"
                             " designs, or bounds")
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
            elif open_a:
                open_a = False
                ends.append(stop("lower", float(na)) if float(na) in refused else
                            f"the lower end stops at {a:.6g} {xunit}")
            if not np.isnan(fnb):
                b, fb = nb, fnb
            elif open_b:
                open_b = False
                ends.append(stop("upper", float(nb)) if float(nb) in refused else
                            f"the upper end stops at {b:.6g} {xunit}")
            if not (open_a or open_b):
                break
            step *= 1.6
        else:
            ends.append("the search stopped after 60 steps")
    if np.isnan(fa) or np.isnan(fb) or fa * fb > 0:
        inside = [(x, y) for x, y in seen if a <= x <= b] or seen
        reached = [y for _, y in inside]
        physics = ""
        if target == "final_length" and inside:
            xc, yc = min(inside, key=lambda t: abs(t[1] - want))
            physics = momentum_needs(scenario.with_overrides({key: xc}), want, [key], yc)
        raise TargetOutOfReachError(
            f"no value of {key} in [{a:.6g}, {b:.6g}] gives {target} = {want:g} {unit}:"
            f" over that interval it reaches only {min(reached):.6g} to {max(reached):.6g}"
            f" {unit} ({len(reached)} designs tried"
            + (f"; {'; '.join(ends)}" if ends else "") + ")"
            + (f"; {physics}" if physics else "")
            + "; expected a target in that interval or other bounds"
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


# --- the interval a target reaches over a box -----------------------------------------
#: Values per line of the coordinate search of :func:`target_reach` (the box's ends
#: included), and the bisection steps that locate an edge of the valid designs.
LINE_POINTS, EDGE_STEPS = 9, 10

#: A target is refused at once only when it lies beyond the interval found by more
#: than this fraction of the interval's width: nearer, the line searches (which may
#: stop short of an end along a curved edge) leave the answer to the optimiser's grid.
REFUSE_MARGIN = 0.05

#: Most sweeps over the coordinates per end of the interval.
_SWEEPS = 4


@dataclass(frozen=True)
class TargetReach:
    """The interval a design key reaches over a box of parameters (:func:`target_reach`).

    Attributes
    ----------
    target : str
        The design key (``design --json``).
    low, high : float
        The least and greatest value found, in the target's unit (NaN for an end not
        searched, or when no design of the box is valid).
    low_at, high_at : dict of str to float
        The varied parameters where each end is reached.
    low_end, high_end : str
        Why each end ends there, in words: a box edge, the spin that reverses (or
        another refusal) just beyond, or an interior extreme.
    low_gap, high_gap : float
        How much the target may still change within the last bisection step of an
        end (its resolution, in the target's unit).
    designs : int
        Designs computed.
    """

    target: str
    low: float
    high: float
    low_at: dict = field(default_factory=dict)
    high_at: dict = field(default_factory=dict)
    low_end: str = ""
    high_end: str = ""
    low_gap: float = 0.0
    high_gap: float = 0.0
    designs: int = 0

    def reaches(self, value: float, margin: float = 0.0) -> bool:
        """Return whether ``value`` lies within the interval (to its resolution).

        ``margin`` widens each end by that fraction of the interval's width (an end
        not searched, NaN, reaches everything).
        """
        v = float(value)
        tol = 1e-9 * max(1.0, abs(v))
        width = self.high - self.low if math.isfinite(self.high - self.low) else 0.0
        return not (v > self.high + self.high_gap + margin * width + tol
                    or v < self.low - self.low_gap - margin * width - tol)


class _Probe:
    """Design key ``target`` at points of the box, cached (one batch per call)."""

    def __init__(self, scenario: Scenario, target: str, keys: list[str]):
        self.scenario, self.target, self.keys = scenario, target, keys
        self.cache: dict[tuple, tuple[float, int, str]] = {}
        self.designs = 0

    def __call__(self, X) -> list[tuple[float, int, str]]:
        rows = [tuple(float(v) for v in x) for x in X]
        todo = list(dict.fromkeys(r for r in rows if r not in self.cache))
        scenarios, where = [], []
        for r in todo:
            try:
                scenarios.append(self.scenario.with_overrides(dict(zip(self.keys, r,
                                                                       strict=True))))
                where.append(r)
            except ScenarioError as exc:
                self.cache[r] = (math.nan, int(Status.INVALID), str(exc))
        if scenarios:
            self.designs += len(scenarios)
            groups, failures = design_batch_groups(scenarios, where, programs=False)
            for r, exc in failures:  # it stays invalid
                self.cache[r] = (math.nan, int(Status.INVALID), str(exc))
            for rs, out in groups:
                for i, r in enumerate(rs):
                    st = int(out["status"][i])
                    t = float(out[self.target][i])
                    if st not in (int(Status.OK), int(Status.INFEASIBLE)) \
                            or not math.isfinite(t):
                        t = math.nan
                    self.cache[r] = (t, st, str(out["reason"][i]))
        return [self.cache[r] for r in rows]


def _extreme(probe: _Probe, lo: np.ndarray, hi: np.ndarray, x0: np.ndarray, sign: int):
    """Return (value, x, why, gap) of the greatest ``sign * target`` by line searches.

    Coordinate by coordinate, :data:`LINE_POINTS` values along the whole box (one
    batch); the best valid one, pushed by bisection up to an edge of the valid designs
    when the target grows toward it. Sweeps until no coordinate moves.
    """
    keys = probe.keys
    x = np.array(x0, float)
    t, _, _ = probe([x])[0]
    best = sign * t if math.isfinite(t) else -math.inf
    why: dict[int, str] = {}
    change: dict[int, float] = {}  # how much the target changes along each line
    gap = 0.0
    for _sweep in range(_SWEEPS):
        moved = False
        for j, key in enumerate(keys):
            span = hi[j] - lo[j]
            xs = np.unique(np.append(np.linspace(lo[j], hi[j], LINE_POINTS), x[j]))
            pts = np.repeat(x[None], len(xs), axis=0)
            pts[:, j] = xs
            res = probe(pts)
            f = np.array([sign * r[0] for r in res])
            ok = np.isfinite(f)
            if not ok.any():
                continue
            i = int(np.nanargmax(np.where(ok, f, np.nan)))
            v_best, f_best, edge_why = xs[i], f[i], None
            seen_f = list(f[ok])
            for nb in (i - 1, i + 1):
                if not 0 <= nb < len(xs) or ok[nb]:
                    continue
                other = 2 * i - nb
                if 0 <= other < len(xs) and ok[other] and f[other] > f[i]:
                    continue  # the target grows away from this edge
                good, bad, edge = xs[i], xs[nb], res[nb][1:]
                v_max, f_max, f_good = xs[i], f[i], f[i]
                # The target's slope toward the edge, for what the last step leaves open.
                prev = (xs[other], f[other]) if 0 <= other < len(xs) and ok[other] else None
                for _ in range(EDGE_STEPS):
                    mid = 0.5 * (good + bad)
                    p = x.copy()
                    p[j] = mid
                    tm, st, reason = probe([p])[0]
                    if math.isfinite(tm):
                        seen_f.append(sign * tm)
                        prev = (good, f_good)
                        good, f_good = mid, sign * tm
                        if f_good > f_max:
                            v_max, f_max = mid, f_good
                    else:
                        bad, edge = mid, (st, reason)
                line_gap = 0.0
                if prev is not None and prev[0] != good:
                    line_gap = abs((f_good - prev[1]) / (good - prev[0])) * abs(bad - good)
                v_best, f_best = v_max, f_max
                gap = max(gap, line_gap)
                edge_why = (f"{key} = {good:.6g}{_unit_note(key)}, beyond which "
                            f"{_beyond(edge[1], edge[0])}")
                break
            if f_best > best + 1e-12 * max(1.0, abs(best)) or not math.isfinite(best):
                x[j], best, moved = v_best, f_best, True
            change[j] = float(np.ptp(seen_f))
            if x[j] <= lo[j] + 1e-12 * span or x[j] >= hi[j] - 1e-12 * span:
                why[j] = f"the box edge {key} = {x[j]:g}{_unit_note(key)}"
            elif edge_why is not None and x[j] == v_best:
                why[j] = edge_why
            else:
                why[j] = f"{key} = {x[j]:.6g}{_unit_note(key)}, an interior extreme"
        if not moved:
            break
    # Only the keys the target depends on (not, say, the gravity gradient's trace).
    most = max(change.values(), default=0.0)
    words = [why[j] for j in why if most > 0 and change.get(j, 0.0) >= 1e-3 * most]
    return (sign * best if math.isfinite(best) else math.nan, x,
            "; ".join(words) if words else "the target does not change over the box", gap)


def target_reach(scenario: Scenario, target: str, vary: Mapping, value: float | None = None
                 ) -> TargetReach:
    """Find the interval that ``target`` reaches over the box ``vary``, and why it ends.

    Line searches from the scenario's point (its values clipped into the box), one
    coordinate at a time, as :func:`solve_for` searches one parameter: every valid
    design counts (feasible or not), a singular or refused one ends a line (located to
    ``1 / (8 * 2^10)`` of the box by bisection). A few dozen designs instead of the
    thousands of a grid; the interval is what the designs found reach (a design key
    with several separate maxima along one line may reach further).

    Parameters
    ----------
    scenario : Scenario
    target : str
        A numeric ``design --json`` key.
    vary : mapping of str to (float, float)
        The varied keys and their bounds (as :func:`~tetherdeploy.optimize` takes them).
    value : float, optional
        A wanted value: only the end toward it is searched (the other is NaN) when the
        scenario's point designs and that end reaches the value; otherwise both are.

    Returns
    -------
    TargetReach
    """
    if target not in SUMMARY_UNITS:
        raise ScenarioError(f"target = {target!r} is not allowed: choose one of "
                            f"{', '.join(SUMMARY_UNITS)}")
    keys = list(vary)
    lo = np.array([parse_number(f"vary {k} (lower bound)", vary[k][0]) for k in keys])
    hi = np.array([parse_number(f"vary {k} (upper bound)", vary[k][1]) for k in keys])
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise ScenarioError("vary: expected finite bounds with lower < upper")
    probe = _Probe(scenario, target, keys)
    x0 = np.clip([float(scenario.get(k)) for k in keys], lo, hi)
    t0, _, _ = probe([x0])[0]
    order = [1, -1]
    if value is not None and math.isfinite(t0) and float(value) < t0:
        order = [-1, 1]
    found: dict[int, tuple] = {}
    for sign in order:
        found[sign] = _extreme(probe, lo, hi, x0, sign)
        v, _, _, g = found[sign]
        if value is not None and math.isfinite(t0) and math.isfinite(v) and \
                sign * (v - float(value)) >= -g - 1e-9 * max(1.0, abs(float(value))):
            break  # the wanted value lies between the start and this end: reachable
    nan = (math.nan, x0, "", 0.0)
    (hv, hx, hw, hg), (lv, lx, lw, lg) = found.get(1, nan), found.get(-1, nan)
    return TargetReach(
        target, low=lv, high=hv,
        low_at=dict(zip(keys, map(float, lx), strict=True)) if -1 in found else {},
        high_at=dict(zip(keys, map(float, hx), strict=True)) if 1 in found else {},
        low_end=lw, high_end=hw, low_gap=lg, high_gap=hg, designs=probe.designs)


def out_of_reach_message(scenario: Scenario, reach: TargetReach, value: float,
                         where: str = "the box") -> str:
    """Return the one-line answer to a target that ``reach`` does not reach.

    It names the interval reached, why each end ends, and for ``final_length`` what
    the target needs by angular momentum (:func:`momentum_needs`), from the end
    nearest to it.
    """
    unit = SUMMARY_UNITS[reach.target]
    v = float(value)
    if not (math.isfinite(reach.low) or math.isfinite(reach.high)):
        return (f"no design of {where} is valid, so none reaches {reach.target} = {v:g} "
                f"{unit} ({reach.designs} designs tried)")
    high = v > reach.high
    at = reach.high_at if high else reach.low_at
    reached = reach.high if high else reach.low
    text = (f"no design of {where} reaches {reach.target} = {v:g} {unit}: it reaches only "
            f"{reach.low:.6g} to {reach.high:.6g} {unit} ({reach.designs} designs tried; "
            f"the upper end at {reach.high_end}; the lower end at {reach.low_end})")
    if reach.target == "final_length":
        physics = momentum_needs(scenario.with_overrides(at), v, list(at), reached)
        if physics:
            text += "; " + physics
    return text


def check_targets_reach(scenario: Scenario, vary: Mapping, targets: Mapping,
                        where: str = "the box") -> list[TargetReach]:
    """Raise :class:`~tetherdeploy.errors.TargetOutOfReachError` for a target out of reach.

    Each target's interval over the box (:func:`target_reach`), before any other work;
    refused when the target lies beyond it by more than :data:`REFUSE_MARGIN` of its
    width (a target nearer to it is left to the caller's own search).

    Returns
    -------
    list of TargetReach
        One per target, when every target is within reach.
    """
    out = []
    for name, v in targets.items():
        r = target_reach(scenario, name, vary, v)
        if not r.reaches(v, REFUSE_MARGIN):  # both ends are searched then
            raise TargetOutOfReachError(out_of_reach_message(scenario, r, v, where), r)
        out.append(r)
    return out
