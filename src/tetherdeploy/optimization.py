"""Design optimisation: the best design within the limits, and two-objective fronts.

Global, then exact:

1. **Global.** A grid over the box of the varied parameters (:data:`GRID_POINTS` per
   dimension, a few thousand points for one to four parameters) is designed in one
   vectorised :func:`~tetherdeploy.feedforward.design_batch` call without programs.
   The basins are the connected sets of feasible grid points and of the points next
   to the feasibility edge (with ``targets``: of the points next to each target's
   level set); the best points of every basin, and the further local minima of the
   objective, are the starting points.
2. **Exact.** From each start SLSQP (SciPy) refines the design in the unit box of the
   parameters, on the continuous constraint margins (``margin_<constraint>`` of
   :func:`design_batch`, ``>= 0`` where the limit holds) with the targets as
   equality constraints. The objective and the margins come from single-point
   :func:`design_batch` calls (the bits of :func:`~tetherdeploy.feedforward.design`);
   their gradients from central differences, the ``2 n`` points of one gradient in
   one batch. The targets are then met to 1e-9 relative by Newton steps, as
   :func:`~tetherdeploy.solve_for` meets its target.

A singular or invalid design is infeasible: it never gives a number to the objective
(the refinement sees a penalty there and steps back). An optimum on a constraint edge
is reported with that constraint in ``binding`` (its margin is within
:data:`BINDING_TOL` of 0).

:func:`pareto` traces the non-dominated designs of two objectives by the
epsilon-constraint method: minimise the first with the second bounded, for a ladder
of bounds between the two ends of the front, each refinement warm-started from the
previous point (and from the best grid point when that is better).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.optimize import minimize

from tetherdeploy.core.deployment_law import MIN_SAMPLES, samples_each
from tetherdeploy.core.feasibility import CONSTRAINTS
from tetherdeploy.errors import ScenarioError, Status
from tetherdeploy.feedforward import (
    SUMMARY_LABELS,
    SUMMARY_UNITS,
    Design,
    design,
    design_batch,
    law_parameters,
)
from tetherdeploy.inverse_design import check_targets_reach, momentum_needs
from tetherdeploy.progress import ProgressCallback, ProgressStage, progress_callback
from tetherdeploy.scenario import Scenario, is_numeric, key_unit, parse_number

__all__ = [
    "BINDING_TOL",
    "GRID_POINTS",
    "MAX_PARAMETERS",
    "OptimizeResult",
    "best_designs",
    "binding_words",
    "optimize",
    "pareto",
]

#: At most this many varied parameters.
MAX_PARAMETERS = 4

#: Grid values per dimension of the global scan, by the number of varied parameters
#: (401, 51^2 = 2601, 14^3 = 2744, 7^4 = 2401 points).
GRID_POINTS = {1: 401, 2: 51, 3: 14, 4: 7}

#: A constraint whose margin at the optimum is at most this is binding there.
BINDING_TOL = 1e-6

#: Targets are met to this, relative to ``max(1, |value|)`` (as ``solve_for``).
TARGET_RTOL = 1e-9

#: Inequality constraints are refined with this much margin to spare, so that the
#: optimum on an edge is feasible (the edge moves by ~1e-9 of the span or less).
_MARGIN_SHIFT = 1e-9

#: SLSQP's tolerance and iteration limit for the points inside a front (warm-started
#: from the point before, extrapolated).
FRONT_FTOL, FRONT_MAXITER = 1e-10, 40

#: Central-difference step of the gradients, in the unit box.
_FD_STEP = 1e-6

#: Most refinements from the grid per optimisation.
_MAX_STARTS = 8

#: The ``[limits]`` key that bounds each constraint, with its unit.
LIMIT_KEYS = {
    "retrieval": ("limits.retrieval_tolerance", "m"),
    "min_tension": ("limits.min_tension", "N"),
    "max_tension": ("limits.max_tension", "N"),
    "reel_speed": ("limits.max_reel_speed", "m/s"),
    "max_strain": ("limits.max_strain", "1"),
    "spool": ("reel.capacity", "m"),
}

#: What excludes a design, in words, per constraint (for the empty-box message).
EXCLUSION_WORDS = {
    "retrieval": "the reel would have to retrieve cable (limits.retrieval_tolerance)",
    "min_tension": "the tension falls below limits.min_tension",
    "max_tension": "the tension exceeds limits.max_tension",
    "reel_speed": "the reel speed exceeds limits.max_reel_speed",
    "max_strain": "the cable strain T/EF exceeds limits.max_strain",
    "spool": "the reel pays out more cable than the spool holds (reel.capacity)",
    "singular": "the law is singular (the absolute spin omega + theta' reaches zero)",
    "invalid": "no valid design (the pitch program or the law cannot be computed)",
}

_INEQUALITIES = tuple(c for c in CONSTRAINTS if c != "singular")


def binding_words(constraint: str, scenario: Scenario) -> str:
    """Return what a binding constraint means at the optimum, in words, with its limit."""
    if constraint not in LIMIT_KEYS:
        return constraint
    key, unit = LIMIT_KEYS[constraint]
    limit = float(scenario.get(key))
    return {
        "retrieval": f"the cable to retrieve reaches {key} = {limit:g} {unit} (the law is"
                     " on the edge of reeling cable back in)",
        "min_tension": f"the minimum tension sits on {key} = {limit:g} {unit}",
        "max_tension": f"the peak tension sits on {key} = {limit:g} {unit}",
        "reel_speed": f"the peak reel speed sits on {key} = {limit:g} {unit}",
        "max_strain": f"the largest cable strain T/EF sits on {key} = {limit:g}",
        "spool": f"the cable paid out sits on {key} = {limit:g} {unit} (the spool is empty)",
    }[constraint]


# --- results ----------------------------------------------------------------------
@dataclass(frozen=True)
class OptimizeResult:
    """The optimum of :func:`optimize`.

    Attributes
    ----------
    objective : str
        The key optimised: a numeric ``design --json`` key or a varied parameter.
    sense : str
        ``"min"`` or ``"max"``.
    value : float
        The objective at the optimum, in its unit (of the closest-to-feasible point
        when nothing is feasible).
    parameters : dict of str to float
        The varied parameters at the optimum.
    feasible : bool
        A feasible optimum was found (every limit holds, every target is met).
    binding : list of str
        The constraints (of :data:`~tetherdeploy.core.feasibility.CONSTRAINTS`) whose
        margin is within :data:`BINDING_TOL` of 0 there: the optimum is on their edge.
    margins : dict of str to float
        The margin of every constraint there (dimensionless, ``>= 0`` where it holds;
        ``inf`` for a limit that is infinite).
    evaluations : int
        Designs computed (grid and refinement).
    design : Design or None
        The :class:`~tetherdeploy.feedforward.Design` of the optimum (None when no valid
        design was found).
    targets : dict of str to float
        The targeted design keys and the values reached.
    at_bounds : dict of str to str
        The varied parameters that sit on a bound of the box (``"lower"``/``"upper"``).
    reason : str
        Why nothing is feasible (empty when ``feasible``): the constraint that excludes
        most of the box first.
    """

    objective: str
    sense: str
    value: float
    parameters: dict
    feasible: bool
    binding: list
    margins: dict
    evaluations: int
    design: Design | None = field(default=None, repr=False, compare=False)
    targets: dict = field(default_factory=dict)
    at_bounds: dict = field(default_factory=dict)
    reason: str = ""

    def to_dict(self) -> dict:
        """Return the ``optimize --json`` dictionary."""
        out: dict[str, Any] = {
            "objective": self.objective,
            "sense": self.sense,
            "value": float(self.value),
            "parameters": {k: float(v) for k, v in self.parameters.items()},
            "feasible": bool(self.feasible),
            "binding": list(self.binding),
            "margins": {k: float(v) for k, v in self.margins.items()},
            "evaluations": int(self.evaluations),
        }
        if self.targets:
            out["targets"] = {k: float(v) for k, v in self.targets.items()}
        if self.at_bounds:
            out["at_bounds"] = dict(self.at_bounds)
        if not self.feasible:
            out["reason"] = self.reason
        return out


# --- input checks -----------------------------------------------------------------
def _check_vary(scenario: Scenario, vary) -> tuple[list[str], np.ndarray, np.ndarray]:
    if isinstance(vary, Mapping):
        items = list(vary.items())
    else:
        items = [(k, b) for k, b in vary]
    if not items:
        raise ScenarioError("vary: no parameter given: expected one to four "
                            "key=(lower, upper)")
    if len(items) > MAX_PARAMETERS:
        raise ScenarioError(
            f"vary: {len(items)} parameters ({', '.join(k for k, _ in items)}) are not "
            "allowed: expected one to four")
    keys, lo, hi = [], [], []
    for key, bounds in items:
        scenario.get(key)  # an unknown key fails here with the list of valid ones
        if not is_numeric(key):
            raise ScenarioError(f"vary {key} is not allowed: this key holds a word or a "
                                "distribution, not a number")
        if key in keys:
            raise ScenarioError(f"vary {key} is given twice: give each key once")
        try:
            a, b = bounds
        except (TypeError, ValueError):
            raise ScenarioError(f"vary {key} = {bounds!r} is not allowed: expected "
                                "bounds (lower, upper)") from None
        a = parse_number(f"vary {key} (lower bound)", a)
        b = parse_number(f"vary {key} (upper bound)", b)
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ScenarioError(
                f"vary {key} = {a:g}:{b:g} is not allowed: expected finite bounds with "
                f"lower < upper{_unit_note(key)}")
        for v in (a, b):
            try:
                scenario.with_overrides({key: v})
            except ScenarioError as exc:
                raise ScenarioError(f"vary {key} = {a:g}:{b:g}: the bound {v:g} is not "
                                    f"allowed: {exc}") from None
        keys.append(key)
        lo.append(a)
        hi.append(b)
    return keys, np.array(lo), np.array(hi)


def _unit_note(key: str) -> str:
    unit = key_unit(key)
    return "" if unit == "1" else f" ({unit})"


def _check_objective(name: str, keys: Sequence[str], what: str = "objective") -> str:
    name = str(name).strip()
    if name in SUMMARY_UNITS or name in keys:
        return name
    choices = f"choose a numeric design key ({', '.join(SUMMARY_UNITS)}) or a varied " \
              f"parameter ({', '.join(keys)})"
    if name in ("feasible", "violations", "pitch_coefficients", "binding", "status",
                "reason", "margin"):
        raise ScenarioError(f"{what} {name!r} is not allowed: it is not a number; {choices}")
    if "." in name:
        try:
            numeric = is_numeric(name)
        except ScenarioError:
            numeric = None
        if numeric is False:
            raise ScenarioError(f"{what} {name!r} is not allowed: this key holds a word, "
                                f"not a number; {choices}")
        if numeric:
            raise ScenarioError(f"{what} {name!r} is not allowed: it is not varied, so it "
                                f"is constant; {choices}")
    raise ScenarioError(f"{what} {name!r} is not allowed: unknown key; {choices}")


def _check_targets(targets) -> dict:
    out: dict[str, float] = {}
    for name, value in dict(targets or {}).items():
        name = str(name).strip()
        if name not in SUMMARY_UNITS:
            raise ScenarioError(f"target {name!r} is not allowed: choose a numeric design "
                                f"key ({', '.join(SUMMARY_UNITS)})")
        v = parse_number(f"target {name}", value)
        if not math.isfinite(v):
            raise ScenarioError(f"target {name} = {v!r} is not allowed: expected a finite "
                                f"number ({SUMMARY_UNITS[name]})")
        out[name] = v
    return out


def _check_sense(sense: str) -> int:
    s = str(sense).strip().lower()
    if s in ("min", "minimize", "minimise"):
        return 1
    if s in ("max", "maximize", "maximise"):
        return -1
    raise ScenarioError(f"sense = {sense!r} is not allowed: expected 'min' or 'max'")


# --- the problem: designs in the unit box -------------------------------------------
class _Problem:
    """The scenario, the box of the varied parameters and the designs evaluated in it."""

    def __init__(self, scenario: Scenario, keys: list[str], lo: np.ndarray, hi: np.ndarray,
                 targets: dict):
        self.scenario = scenario
        self.keys = keys
        self.lo, self.hi = lo, hi
        self.span = hi - lo
        self.n = len(keys)
        self.targets = targets
        self.evaluations = 0
        self.on_evaluate: Any = None  # called (no argument) as designs are evaluated
        self._cache: dict[bytes, dict] = {}
        self._stencils: dict[bytes, tuple] = {}
        self.active: tuple[str, ...] = _INEQUALITIES
        self.target_scale = {k: max(1.0, abs(v)) for k, v in targets.items()}

    def x_of(self, u: np.ndarray) -> np.ndarray:
        return self.lo + np.asarray(u, float) * self.span

    def evaluate(self, U, own_samples: bool = False) -> dict:
        """Design the points ``U`` (rows, unit box): arrays of status, margins, keys.

        ``own_samples``: each point at about the sample count it gets alone
        (:func:`_sample_groups`) rather than the batch's common one, set by the fastest
        spin and the longest duration of the batch (the grid: up to 7 times more).
        """
        U = np.atleast_2d(np.asarray(U, float))
        X = self.x_of(U)
        m = len(X)
        out: dict[str, Any] = {"x": X, "status": np.full(m, int(Status.INVALID))}
        for k in (*SUMMARY_UNITS, "margin", *("margin_" + c for c in _INEQUALITIES)):
            out[k] = np.full(m, np.nan)
        out["binding"] = np.full(m, len(CONSTRAINTS) - 1)
        scenarios, where = [], []
        for i, x in enumerate(X):
            try:
                scenarios.append(self.scenario.with_overrides(
                    {k: float(v) for k, v in zip(self.keys, x, strict=True)}))
            except ScenarioError:
                continue
            where.append(i)
        self.evaluations += m
        if self.on_evaluate is not None:
            self.on_evaluate()
        if not scenarios:
            return out
        parts = (_sample_groups(scenarios) if own_samples
                 else [(np.arange(len(scenarios)), None)])
        groups = []
        for sel, samples in parts:
            groups += _design_groups([where[k] for k in sel], [scenarios[k] for k in sel],
                                     samples)
        for idx, res in groups:
            idx = np.asarray(idx)
            out["status"][idx] = res["status"]
            out["binding"][idx] = res["binding"]
            for k in (*SUMMARY_UNITS, "margin", *("margin_" + c for c in _INEQUALITIES)):
                if k in res:
                    out[k][idx] = res[k]
        ok = np.isin(out["status"], (int(Status.OK), int(Status.INFEASIBLE)))
        for k in (*SUMMARY_UNITS, "margin", *("margin_" + c for c in _INEQUALITIES)):
            out[k] = np.where(ok, out[k], np.nan)
        out["ok"] = ok & np.isfinite(out["margin"])
        return out

    def point(self, u) -> dict:
        """Return :meth:`evaluate` of one point as floats (cached)."""
        u = np.asarray(u, float)
        key = u.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            res = self.evaluate(u[None])
            hit = {k: (v[0] if k != "x" else v[0].copy()) for k, v in res.items()}
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def stencil(self, u) -> tuple[dict, np.ndarray]:
        """Return :meth:`evaluate` of ``u`` and its central-difference neighbours.

        Row 0 is ``u`` (clipped to the unit box), rows ``1 + 2j`` and ``2 + 2j`` are
        ``u`` plus and minus :data:`_FD_STEP` along parameter ``j`` (one-sided at a
        bound): one batch for a value and its gradient. Cached.
        """
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        key = u.tobytes()
        hit = self._stencils.get(key)
        if hit is None:
            pts, steps = [u], []
            for j in range(self.n):
                up, dn = u.copy(), u.copy()
                up[j] = min(1.0, u[j] + _FD_STEP)
                dn[j] = max(0.0, u[j] - _FD_STEP)
                pts += [up, dn]
                steps.append(up[j] - dn[j])
            out = self.evaluate(np.array(pts))
            hit = (out, np.array(steps))
            if len(self._stencils) > 1024:
                self._stencils.clear()
            self._stencils[key] = hit
            if key not in self._cache:
                self._cache[key] = {k: (v[0] if k != "x" else v[0].copy())
                                    for k, v in out.items()}
        return hit

    def value(self, out: dict, key: str):
        """Return the raw value of ``key`` (a design key or a varied parameter)."""
        if key in self.keys:
            x = out["x"]
            return x[..., self.keys.index(key)]
        return out[key]

    def feasible(self, p: dict) -> bool:
        if not p["ok"] or not p["margin"] >= 0:
            return False
        return all(abs(p[k] - v) <= TARGET_RTOL * self.target_scale[k]
                   for k, v in self.targets.items())

    def margins_of(self, p: dict) -> dict:
        return {c: float(p["margin_" + c]) for c in _INEQUALITIES}

    def binding_of(self, p: dict) -> list:
        return [c for c in _INEQUALITIES
                if np.isfinite(p["margin_" + c]) and p["margin_" + c] <= BINDING_TOL]

    def at_bounds(self, u) -> dict:
        out = {}
        for k, v in zip(self.keys, np.asarray(u, float), strict=True):
            if v <= 1e-9:
                out[k] = "lower"
            elif v >= 1 - 1e-9:
                out[k] = "upper"
        return out


def _design_groups(where: list, scenarios: list, samples: int | None) -> list:
    """:func:`design_batch` of `scenarios` as ``(where, output)`` groups: one batch, or
    each alone when the batch fails (as a sweep: one bad point must not sink all)."""
    try:
        return [(where, design_batch(scenarios, samples=samples, programs=False))]
    except Exception as exc:  # noqa: BLE001 - retried point by point
        groups = []
        for i, s in zip(where, scenarios, strict=True):
            try:
                groups.append(([i], design_batch([s], samples=samples, programs=False)))
            except Exception:  # noqa: BLE001 - it stays invalid
                continue
        if not groups:  # every point fails: a fault, not a bad point
            raise exc
        return groups


#: Ratio of the sample counts of two neighbouring groups of :func:`_sample_groups`: a
#: point is computed with at most this much more than it needs alone.
_SAMPLE_STEP = 1.25


def _sample_groups(scenarios: list) -> list[tuple[np.ndarray, int | None]]:
    """Split `scenarios` by the sample count each needs alone (its own duration and
    spin, :func:`~tetherdeploy.core.deployment_law.samples_each`): ``(indices,
    samples)`` per group. The groups are the rungs of the ladder ``2001 * 1.25^k`` (a
    few, each one batch), each at the largest count its points need: a point gets at most
    1.25 times its own count, and those at the floor (2001) exactly what
    :func:`~tetherdeploy.feedforward.design` gives them.
    """
    try:
        need = samples_each(law_parameters(scenarios)).astype(float)
    except (ScenarioError, ValueError, ZeroDivisionError):
        return [(np.arange(len(scenarios)), None)]  # as one batch: design_batch says why
    step = np.ceil(np.log(np.maximum(need, MIN_SAMPLES) / MIN_SAMPLES) / np.log(_SAMPLE_STEP)
                   - 1e-12)
    out = []
    for k in np.unique(step):
        sel = np.flatnonzero(step == k)
        out.append((sel, int(np.max(need[sel]))))
    return out


def _soft(m: np.ndarray) -> np.ndarray:
    """Compress a margin below -1 logarithmically (C1 at -1; the root stays put)."""
    m = np.asarray(m, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(m >= -1.0, m, -1.0 - np.log(np.maximum(-m, 1.0)))


@dataclass
class _Objective:
    """A scaled objective: ``sign * (value - ref) / scale`` is minimised."""

    key: str
    sign: int
    ref: float = 0.0
    scale: float = 1.0


@dataclass
class _Bound:
    """An extra inequality ``value(key) * sign <= level`` (the fronts' epsilon bound)."""

    key: str
    sign: int
    level: float
    scale: float


class _Refiner:
    """SLSQP in the unit box on the scaled objective, margins and target residuals."""

    def __init__(self, prob: _Problem, obj: _Objective, bound: _Bound | None = None,
                 penalty: float = 10.0):
        self.prob, self.obj, self.bound = prob, obj, bound
        self.penalty = penalty

    def _vectors(self, out: dict, i=None):
        """Return (f, inequalities, equalities) of the evaluated points (arrays)."""
        prob, obj = self.prob, self.obj
        sel = (lambda a: a) if i is None else (lambda a: a[i])
        ok = sel(out["ok"])
        raw = sel(np.asarray(prob.value(out, obj.key), float))
        f = np.where(ok, obj.sign * (raw - obj.ref) / obj.scale, self.penalty)
        f = np.where(np.isfinite(f), f, self.penalty)
        g = [np.where(ok, _soft(sel(out["margin_" + c])) - _MARGIN_SHIFT, -1.0)
             for c in prob.active]
        if self.bound is not None:
            b = self.bound
            v = sel(np.asarray(prob.value(out, b.key), float)) * b.sign
            g.append(np.where(ok, (b.level - v) / b.scale, -1.0))
        g = [np.where(np.isfinite(a), a, -1.0) for a in g]
        e = [np.where(ok, (sel(out[k]) - v) / prob.target_scale[k], 1.0)
             for k, v in prob.targets.items()]
        e = [np.where(np.isfinite(a), a, 1.0) for a in e]
        return f, g, e

    def _at(self, u):
        out, _ = self.prob.stencil(u)
        f, g, e = self._vectors(out)
        return float(f[0]), np.array([a[0] for a in g]), np.array([a[0] for a in e])

    def _grad(self, u):
        out, steps = self.prob.stencil(u)
        f, g, e = self._vectors(out)
        n = self.prob.n

        def diff(a):
            return np.array([(a[1 + 2 * j] - a[2 + 2 * j]) / steps[j] for j in range(n)])

        return (diff(f), np.array([diff(a) for a in g]).reshape(len(g), n),
                np.array([diff(a) for a in e]).reshape(len(e), n))

    def run(self, u0, maxiter: int = 100, box=None, ftol: float = 1e-14) -> np.ndarray:
        """Return the refined point from ``u0``, within ``box`` (default the unit box)."""
        n = self.prob.n
        bounds = [(0.0, 1.0)] * n if box is None else list(zip(*box, strict=True))
        cons = []
        n_ineq = len(self.prob.active) + (self.bound is not None)
        if n_ineq:
            cons.append({"type": "ineq", "fun": lambda u: self._at(u)[1],
                         "jac": lambda u: self._grad(u)[1]})
        if self.prob.targets:
            cons.append({"type": "eq", "fun": lambda u: self._at(u)[2],
                         "jac": lambda u: self._grad(u)[2]})
        try:
            res = minimize(lambda u: self._at(u)[0], np.asarray(u0, float),
                           jac=lambda u: self._grad(u)[0], method="SLSQP",
                           bounds=bounds, constraints=cons,
                           options={"ftol": ftol, "maxiter": maxiter})
            u = np.clip(res.x, 0.0, 1.0)
        except (ValueError, np.linalg.LinAlgError):
            u = np.asarray(u0, float)
        if not np.all(np.isfinite(u)):
            u = np.asarray(u0, float)
        return self.polish(u)

    def polish(self, u, iterations: int = 30) -> np.ndarray:
        """Meet the targets to :data:`TARGET_RTOL` and step onto the feasible side.

        Newton steps (least norm) on the target residuals and on the inequalities that
        are violated or within :data:`BINDING_TOL` of their edge (held at their
        edge plus the shift): SLSQP stops within ~1e-9 of an edge, on either side.
        """
        u = np.asarray(u, float)
        _, g, e = self._at(u)
        near = np.flatnonzero(g < BINDING_TOL)

        def residual(g, e):
            return np.concatenate([e, np.minimum(g[near], 0.0)])

        def done(g, e):
            return np.all(np.abs(e) <= 0.2 * TARGET_RTOL) and np.all(g[near] >= 0.0)

        for _ in range(iterations):
            if done(g, e) or not (len(e) or near.size):
                break
            if np.max(np.abs(residual(g, e))) > 1e-3:  # not close: SLSQP did not converge
                break
            _, dg, de = self._grad(u)
            J = np.vstack([de.reshape(len(e), self.prob.n), dg[near]])
            r = np.concatenate([e, g[near]])
            step = -np.linalg.lstsq(J, r, rcond=None)[0]
            if not np.all(np.isfinite(step)):
                break
            norm0 = np.max(np.abs(residual(g, e)))
            for _ in range(20):  # halve until the residual falls
                trial = np.clip(u + step, 0.0, 1.0)
                _, gt, et = self._at(trial)
                if done(gt, et) or np.max(np.abs(residual(gt, et))) < norm0:
                    break
                step = step / 2
            else:
                break
            u, g, e = trial, gt, et
        return u


# --- the global scan --------------------------------------------------------------
def _grid(n: int, points: int | None = None) -> tuple[np.ndarray, tuple[int, ...]]:
    k = int(points or GRID_POINTS[n])
    axes = [np.linspace(0.0, 1.0, k)] * n
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1), (k,) * n


def _crossing(r: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Return the grid points next to the zero level of ``r`` (along any axis)."""
    r = np.where(ok, r, np.nan)
    out = (r == 0.0)
    for ax in range(r.ndim):
        a = np.moveaxis(r, ax, 0)
        change = (np.sign(a[1:]) * np.sign(a[:-1])) < 0
        here = np.zeros(a.shape, bool)
        here[1:] |= change
        here[:-1] |= change
        out |= np.moveaxis(here, 0, ax)
    return out & ok


def _starts(prob: _Problem, out: dict, shape, score: np.ndarray,
            limit: int = _MAX_STARTS) -> list[int]:
    """Return the flat grid indices to refine from, best first (see the module)."""
    n = len(shape)
    full = np.ones((3,) * n, bool)
    ok = out["ok"].reshape(shape)
    feas = ok & (out["margin"].reshape(shape) >= 0)
    admissible = feas | (ok & ndimage.binary_dilation(feas, structure=full))
    for k, v in prob.targets.items():
        admissible &= _crossing(out[k].reshape(shape) - v, ok)
    f = np.where(ok, score.reshape(shape), np.inf)
    if not admissible.any():
        # Nothing feasible on the grid: start from the points closest to feasible.
        closeness = np.where(ok, out["margin"].reshape(shape), -np.inf)
        for k, v in prob.targets.items():
            closeness = closeness - np.abs(out[k].reshape(shape) - v) / prob.target_scale[k]
        order = np.argsort(-closeness.ravel(), kind="stable")
        return [(int(i), -np.inf, 0.0) for i in order[:3]
                if np.isfinite(closeness.ravel()[i])]
    labels, count = ndimage.label(admissible, structure=full)
    fa = np.where(admissible, f, np.inf)
    local = admissible & (fa <= ndimage.minimum_filter(fa, footprint=full, mode="nearest"))
    flat_f, flat_lab = fa.ravel(), labels.ravel()
    best_of = {}
    for i in np.argsort(flat_f, kind="stable"):
        if not np.isfinite(flat_f[i]):
            break
        best_of.setdefault(int(flat_lab[i]), int(i))
    chosen = sorted(best_of.values(), key=lambda i: flat_f[i])[:limit]
    coords = np.array(np.unravel_index(np.arange(flat_f.size), shape)).T
    for i in np.argsort(np.where(local.ravel(), flat_f, np.inf), kind="stable"):
        if len(chosen) >= limit or not np.isfinite(flat_f[i]) or not local.ravel()[i]:
            break
        if all(np.max(np.abs(coords[i] - coords[j])) > 2 for j in chosen):
            chosen.append(int(i))
    # The largest change of the objective from each start to a neighbour.
    fo = np.where(ok, f, np.nan)
    out_list = []
    for i in sorted(chosen, key=lambda i: flat_f[i]):
        c = coords[i]
        sl = tuple(slice(max(0, a - 1), a + 2) for a in c)
        nb = fo[sl]
        nb = nb[np.isfinite(nb)]
        delta = float(np.max(np.abs(nb - flat_f[i]))) if nb.size else np.inf
        out_list.append((int(i), float(flat_f[i]), delta))
    return out_list


def _exclusion(out: dict) -> str:
    """Return which constraints exclude the grid points, most first, in words."""
    total = len(out["status"])
    counts = {}
    ok = out["ok"]
    for c in _INEQUALITIES:
        m = out["margin_" + c]
        counts[c] = int(np.sum(ok & (m < 0)))
    counts["singular"] = int(np.sum(out["status"] == int(Status.SINGULAR)))
    counts["invalid"] = int(np.sum(~ok & (out["status"] != int(Status.SINGULAR))))
    ranked = [(c, k) for c, k in sorted(counts.items(), key=lambda t: -t[1]) if k]
    if not ranked:
        return "no point of the box is feasible"
    parts = [f"{c} excludes {100.0 * k / total:.0f}% of the grid ({EXCLUSION_WORDS[c]})"
             for c, k in ranked]
    return "no point of the box is feasible: " + "; ".join(parts)


@dataclass
class _Scan:
    prob: _Problem
    out: dict
    shape: tuple
    U: np.ndarray


def _scan(scenario, vary, targets, grid: int | None = None, progress=None,
          stage: str = "optimize: grid") -> _Scan:
    keys, lo, hi = _check_vary(scenario, vary)
    prob = _Problem(scenario, keys, lo, hi, _check_targets(targets))
    U, shape = _grid(prob.n, grid)
    bar = ProgressStage(progress, stage, len(U), "design")  # one call: 0, then all
    out = prob.evaluate(U, own_samples=True)
    bar.report(len(U))
    # Constraints that are infinite wherever a design exists take no part.
    prob.active = tuple(
        c for c in _INEQUALITIES
        if np.any(np.isfinite(out["margin_" + c][out["ok"]])))
    return _Scan(prob, out, shape, U)


def _objective_scale(scan: _Scan, key: str, sign: int) -> _Objective:
    prob, out = scan.prob, scan.out
    raw = np.asarray(prob.value(out, key), float)
    ok = out["ok"] & np.isfinite(raw)
    feas = ok & (out["margin"] >= 0)
    pool = raw[feas] if feas.any() else raw[ok]
    if pool.size == 0:
        return _Objective(key, sign)
    ref = float(np.min(sign * pool) * sign)
    scale = float(np.ptp(pool))
    if not scale > 1e-12 * max(abs(ref), 1e-300):
        scale = max(abs(ref), 1e-300)
    return _Objective(key, sign, ref, scale)


def _best(scan: _Scan, obj: _Objective, starts: list, bound: _Bound | None = None,
          extra: Sequence[np.ndarray] = (), progress=None,
          ) -> tuple[np.ndarray | None, dict | None]:
    """Refine from every start; return the best feasible point (or the closest one).

    ``starts`` are ``(index, f, delta)`` of :func:`_starts`, best first. Each is first
    refined within two grid cells of itself (its basin), then, if it ends on that
    local box, over the whole box. A start is skipped when even ``f - delta`` (its
    grid value less the largest change of the objective to a neighbour) is worse than
    the best optimum found: no design of its cells can beat that. `progress` gets
    the starts done (stage ``"optimize: refine"``) and the designs evaluated.
    """
    prob = scan.prob
    ref = _Refiner(prob, obj, bound)
    best_u, best_p, best_f = None, None, np.inf
    near_u, near_p, near_m = None, None, -np.inf
    cell = 2.0 / (scan.shape[0] - 1)
    todo = [(u, -np.inf, 0.0, False) for u in extra]
    todo += [(scan.U[i], f, d, True) for i, f, d in starts]
    bar = ProgressStage(progress, "optimize: refine", len(todo), "start",
                        note=f"{prob.evaluations} designs evaluated")
    hook = prob.on_evaluate
    if bar.callback is not None:
        prob.on_evaluate = lambda: bar.report(note=f"{prob.evaluations} designs evaluated")
    for started, (u0, f0, delta, local) in enumerate(todo):
        bar.report(started)
        if f0 - delta > best_f + 1e-12 * obj.scale:
            continue
        if local:
            lo, hi = np.maximum(u0 - cell, 0.0), np.minimum(u0 + cell, 1.0)
            u = ref.run(u0, box=(lo, hi))
            edge = ((u <= lo + 1e-9) & (lo > 0)) | ((u >= hi - 1e-9) & (hi < 1))
            if edge.any() or not prob.feasible(prob.point(u)):
                u = ref.run(u)
        else:
            u = ref.run(u0)
        p = prob.point(u)
        ok = prob.feasible(p)
        if ok and bound is not None:
            ok = bound.sign * float(prob.value(p, bound.key)) <= \
                bound.level + 1e-12 * bound.scale
        if ok:
            f = obj.sign * float(prob.value(p, obj.key))
            if f < best_f:
                best_u, best_p, best_f = u, p, f
        elif best_u is None and p["ok"]:
            m = float(p["margin"]) - sum(abs(p[k] - v) / prob.target_scale[k]
                                         for k, v in prob.targets.items())
            if m > near_m:
                near_u, near_p, near_m = u, p, m
    bar.report(len(todo))
    prob.on_evaluate = hook
    if best_u is not None:
        return best_u, best_p
    return near_u, near_p


# --- optimize ---------------------------------------------------------------------
def optimize(scenario: Scenario, objective: str, vary, sense: str = "min",
             targets: Mapping[str, float] | None = None, *,
             grid: int | None = None,
             progress: ProgressCallback | bool | None = None) -> OptimizeResult:
    """Find the best feasible design over a box of one to four parameters.

    Parameters
    ----------
    scenario : Scenario
        The parameters that are not varied, and the ``[limits]``.
    objective : str
        A numeric ``design --json`` key (``max_reel_speed``, ``max_tension``,
        ``reel_work``, ...) or one of the varied parameters (``deployment.duration``).
    vary : mapping of str to (float, float)
        The varied numeric scenario keys with their bounds, one to four.
    sense : {"min", "max"}
    targets : mapping of str to float, optional
        Equality constraints on design keys (``{"final_length": 16.0}``), met to
        1e-9 relative.
    grid : int, optional
        Grid values per dimension of the global scan (default :data:`GRID_POINTS`).
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate`: the designs of
        the grid (stage ``"optimize: grid"``), then the refinements done of those
        started (``"optimize: refine"``, with the designs evaluated); True: the command
        line's :class:`~tetherdeploy.progress.ProgressReporter`. Default none.

    Returns
    -------
    OptimizeResult
        With ``feasible=False`` and ``reason`` when no point of the box is feasible.

    Raises
    ------
    ScenarioError
        Bad input: an unknown key, bounds not increasing or not finite, an objective
        that is not a number, more than four parameters (one line naming it).
    TargetOutOfReachError
        A target that no design of the box reaches, found first by line searches
        (:func:`~tetherdeploy.inverse_design.target_reach`, a few dozen designs, before
        the grid): the message names the interval reached, why its ends end, and what
        a final length needs by angular momentum (exit code 1 on the command line).
    """
    from tetherdeploy.feedforward import refuse_baseline

    refuse_baseline(scenario)  # a study of the paper's law: law.kind = "paper"
    sign = _check_sense(sense)
    keys, lo, hi = _check_vary(scenario, vary)
    objective = _check_objective(objective, keys)
    _reach_first(scenario, keys, lo, hi, _check_targets(targets))
    progress = progress_callback(progress)  # one reporter for all stages
    scan = _scan(scenario, vary, targets, grid, progress)
    obj = _objective_scale(scan, objective, sign)
    unreachable = _unreachable(scan)
    if unreachable:
        return OptimizeResult(objective, "min" if sign > 0 else "max", math.nan, {}, False,
                              [], {}, scan.prob.evaluations, None, {}, {}, unreachable)
    score = sign * np.asarray(scan.prob.value(scan.out, objective), float)
    starts = _starts(scan.prob, scan.out, scan.shape, score)
    u, p = _best(scan, obj, starts, progress=progress)
    return _result(scan, objective, sign, u, p)


def _reach_first(scenario: Scenario, keys, lo, hi, targets: dict) -> None:
    """Refuse a target out of reach of the box before the grid (a few dozen designs)."""
    if targets:
        check_targets_reach(scenario, {k: (float(a), float(b)) for k, a, b in
                                       zip(keys, lo, hi, strict=True)}, targets)


def _unreachable(scan: _Scan) -> str:
    """Return why a target is out of reach of the box (no grid point on either side)."""
    out = scan.out
    ok = out["ok"]
    for k, v in scan.prob.targets.items():
        r = out[k][ok] - v
        r = r[np.isfinite(r)]
        if r.size and (np.all(r > 0) or np.all(r < 0)):
            text = (f"no point of the box reaches {k} = {v:g} {SUMMARY_UNITS[k]}: it ranges "
                    f"from {v + r.min():.6g} to {v + r.max():.6g} {SUMMARY_UNITS[k]} over "
                    "the grid")
            if k == "final_length":  # what it needs, from the grid point nearest to it
                i = np.flatnonzero(ok)[np.nanargmin(np.abs(out[k][ok] - v))]
                at = dict(zip(scan.prob.keys, map(float, out["x"][i]), strict=True))
                physics = momentum_needs(scan.prob.scenario.with_overrides(at), v,
                                         scan.prob.keys, float(out[k][i]))
                text += f"; {physics}" if physics else ""
            return text
    return ""


def _result(scan: _Scan, objective: str, sign: int, u, p) -> OptimizeResult:
    prob = scan.prob
    sense = "min" if sign > 0 else "max"
    if u is None or p is None or not p["ok"]:
        return OptimizeResult(objective, sense, math.nan, {}, False, [], {},
                              prob.evaluations, None, {}, {}, _exclusion(scan.out))
    feasible = prob.feasible(p)
    x = prob.x_of(u)
    params = {k: float(v) for k, v in zip(prob.keys, x, strict=True)}
    chosen = prob.scenario.with_overrides(params)
    try:
        d = design(chosen)
    except ScenarioError:
        d = None
    value = float(prob.value({**p, "x": p["x"]}, objective))
    reason = ""
    if not feasible:
        reason = _exclusion(scan.out)
        if prob.targets and scan.out["ok"].any() and (scan.out["margin"] >= 0).any():
            reason = ("no feasible point of the box meets the targets " +
                      ", ".join(f"{k} = {v:g} {SUMMARY_UNITS[k]}"
                                for k, v in prob.targets.items()))
    return OptimizeResult(
        objective=objective, sense=sense, value=value, parameters=params,
        feasible=feasible, binding=prob.binding_of(p) if feasible else [],
        margins=prob.margins_of(p), evaluations=prob.evaluations, design=d,
        targets={k: float(p[k]) for k in prob.targets}, at_bounds=prob.at_bounds(u),
        reason=reason)


# --- pareto -----------------------------------------------------------------------
def _parse_objective(text: str) -> tuple[str, int]:
    text = str(text).strip()
    if text.startswith("-"):
        return text[1:].strip(), -1
    if text.startswith("+"):
        return text[1:].strip(), 1
    return text, 1


def pareto(scenario: Scenario, objectives: Sequence[str], vary, targets=None, *,
           points: int = 200, grid: int | None = None,
           progress: ProgressCallback | bool | None = None):
    """Return the non-dominated feasible designs of two objectives over a box.

    Parameters
    ----------
    scenario : Scenario
    objectives : (str, str)
        Two objectives as :func:`optimize` takes them, each minimised; a leading ``-``
        maximises it (``"-reel_work"``).
    vary : mapping of str to (float, float)
        As :func:`optimize`.
    targets : mapping of str to float, optional
        As :func:`optimize`.
    points : int
        Levels of the second objective between the two ends of the front (>= 2).
    grid : int, optional
        Grid values per dimension of the global scan.
    progress : callable or bool, optional
        Called with a :class:`~tetherdeploy.progress.ProgressUpdate`: the designs of
        the grid (stage ``"pareto: grid"``), then the points of the front done of
        `points` (``"pareto: front"``, its two ends first, with the designs
        evaluated); True: the command line's
        :class:`~tetherdeploy.progress.ProgressReporter`. Default none.

    Returns
    -------
    xarray.Dataset
        Along a ``point`` dimension, ordered by the second objective: the varied
        parameters, every ``design --json`` scalar, the margins ``margin_<c>``,
        ``binding`` (the binding constraints, comma-separated, ``""`` where none) and
        ``binding_first`` (the first of them, ``"none"`` where none); its attributes
        name the objectives, their senses and the scenario. Empty (no point) when no
        point of the box is feasible; ``attrs["reason"]`` says why.

    Raises
    ------
    TargetOutOfReachError
        A target out of reach of the box, before any other work (as :func:`optimize`).
    """
    from tetherdeploy.feedforward import refuse_baseline

    refuse_baseline(scenario)  # a study of the paper's law: law.kind = "paper"
    import xarray as xr

    if isinstance(objectives, str):
        objectives = [s for s in objectives.split(",")]
    objectives = list(objectives)
    if len(objectives) != 2:
        raise ScenarioError(f"objectives {','.join(map(str, objectives))!r} are not "
                            "allowed: expected two, e.g. deployment.duration,max_reel_speed")
    keys, lo, hi = _check_vary(scenario, vary)
    (ka, sa), (kb, sb) = (_parse_objective(o) for o in objectives)
    ka = _check_objective(ka, keys, "objective")
    kb = _check_objective(kb, keys, "objective")
    if ka == kb:
        raise ScenarioError(f"objectives {ka!r} and {kb!r} are not allowed: expected two "
                            "different keys")
    if int(points) < 2:
        raise ScenarioError(f"points = {points!r} is not allowed: expected an integer >= 2")
    _reach_first(scenario, keys, lo, hi, _check_targets(targets))
    progress = progress_callback(progress)  # one reporter for all stages
    scan = _scan(scenario, vary, targets, grid, progress, "pareto: grid")
    prob, out = scan.prob, scan.out
    bar = ProgressStage(progress, "pareto: front", int(points), "point",
                        note=f"{prob.evaluations} designs evaluated")
    if bar.callback is not None:
        prob.on_evaluate = lambda: bar.report(note=f"{prob.evaluations} designs evaluated")
    objA, objB = _objective_scale(scan, ka, sa), _objective_scale(scan, kb, sb)
    fa = sa * np.asarray(prob.value(out, ka), float)
    fb = sb * np.asarray(prob.value(out, kb), float)
    rows: list[tuple[np.ndarray, dict]] = []
    reason = ""
    # The two ends of the front: each objective at its best, then the other at its best
    # with the first held there (lexicographic, for objectives flat in some parameter).
    ends = []
    for first, second, f_first in ((objB, objA, fb), (objA, objB, fa)):
        u, p = _best(scan, first, _starts(prob, out, scan.shape, f_first))
        if u is None or not prob.feasible(p):
            break
        level = first.sign * float(prob.value(p, first.key))
        hold = _Bound(first.key, first.sign, level + 1e-9 * first.scale, first.scale)
        u2, p2 = _best(scan, second, [], hold, extra=[u])
        if u2 is not None and prob.feasible(p2):
            u, p = u2, p2
        ends.append((u, p))
        bar.advance()
    if len(ends) < 2:
        reason = _exclusion(out)
    else:
        (u_lo, p_lo), (u_hi, p_hi) = ends
        b_lo = objB.sign * float(prob.value(p_lo, kb))
        b_hi = objB.sign * float(prob.value(p_hi, kb))
        rows.append((u_lo, p_lo))
        feas_grid = out["ok"] & (out["margin"] >= 0)
        if b_hi > b_lo:
            ref = _Refiner(prob, objA)
            u_prev, u_prev2 = u_lo, None
            for level in np.linspace(b_lo, b_hi, int(points))[1:-1]:
                bound = _Bound(kb, objB.sign, float(level), objB.scale)
                ref.bound = bound
                guess = u_prev if u_prev2 is None else np.clip(2 * u_prev - u_prev2, 0, 1)
                u = ref.run(guess, maxiter=FRONT_MAXITER, ftol=FRONT_FTOL)
                p = prob.point(u)
                good = prob.feasible(p) and objB.sign * prob.value(p, kb) <= \
                    level + 1e-12 * objB.scale
                # A grid point under the bound that beats the warm start: refine it too.
                under = feas_grid & (fb <= level)
                if under.any():
                    i = int(np.flatnonzero(under)[np.argmin(fa[under])])
                    a_here = objA.sign * prob.value(p, ka) if good else np.inf
                    if fa[i] < a_here - 1e-9 * objA.scale:
                        u2 = ref.run(scan.U[i], maxiter=FRONT_MAXITER, ftol=FRONT_FTOL)
                        p2 = prob.point(u2)
                        if prob.feasible(p2) and objB.sign * prob.value(p2, kb) <= \
                                level + 1e-12 * objB.scale and \
                                objA.sign * prob.value(p2, ka) < a_here:
                            u, p, good = u2, p2, True
                if good:
                    rows.append((u, p))
                    u_prev, u_prev2 = u, u_prev
                bar.advance()
            rows.append((u_hi, p_hi))
    bar.report(int(points))
    prob.on_evaluate = None
    # Keep the non-dominated points, ordered by the second objective.
    if rows:
        A = np.array([objA.sign * float(prob.value(p, ka)) for _, p in rows])
        B = np.array([objB.sign * float(prob.value(p, kb)) for _, p in rows])
        tolA, tolB = 1e-9 * objA.scale, 1e-9 * objB.scale
        keep = []
        for i in range(len(rows)):
            dominated = np.any((A <= A[i] + tolA) & (B <= B[i] + tolB)
                               & ((A < A[i] - tolA) | (B < B[i] - tolB)))
            if not dominated:
                keep.append(i)
        keep = sorted(keep, key=lambda i: (B[i], A[i]))
        uniq = []
        for i in keep:  # drop repeats of one design
            if uniq and abs(A[i] - A[uniq[-1]]) <= tolA and abs(B[i] - B[uniq[-1]]) <= tolB:
                continue
            uniq.append(i)
        rows = [rows[i] for i in uniq]
    data: dict[str, Any] = {}
    X = np.array([prob.x_of(u) for u, _ in rows]).reshape(len(rows), prob.n)
    for j, k in enumerate(prob.keys):
        data[k] = ("point", X[:, j], {"units": key_unit(k)})
    for k, unit in SUMMARY_UNITS.items():
        data[k] = ("point", np.array([float(p[k]) for _, p in rows]),
                   {"units": unit, "long_name": SUMMARY_LABELS[k]})
    for c in _INEQUALITIES:
        data["margin_" + c] = ("point", np.array([float(p["margin_" + c]) for _, p in rows]),
                               {"units": "1"})
    data["margin"] = ("point", np.array([float(p["margin"]) for _, p in rows]), {"units": "1"})
    binding = [prob.binding_of(p) for _, p in rows]
    bounds = [prob.at_bounds(u) for u, _ in rows]
    data["binding"] = ("point", np.array([",".join(b) for b in binding], dtype=str))
    data["binding_first"] = ("point", np.array(
        [b[0] if b else (f"bound: {next(iter(a))} {a[next(iter(a))]}" if a else "none")
         for b, a in zip(binding, bounds, strict=True)], dtype=str))
    data["at_bounds"] = ("point", np.array(
        [",".join(f"{k} {v}" for k, v in a.items()) for a in bounds], dtype=str))
    ds = xr.Dataset(data, coords={"point": ("point", np.arange(len(rows)))})
    ds.attrs.update({
        "objectives": f"{ka},{kb}",
        "senses": f"{'min' if sa > 0 else 'max'},{'min' if sb > 0 else 'max'}",
        "varied": ",".join(prob.keys),
        "bounds": ";".join(f"{k}={a:g}:{b:g}" for k, a, b in
                           zip(prob.keys, prob.lo, prob.hi, strict=True)),
        "targets": ",".join(f"{k}={v!r}" for k, v in prob.targets.items()),
        "evaluations": int(prob.evaluations),
        "reason": reason,
        "scenario": scenario.to_toml(),
    })
    return ds


# --- the report's best designs --------------------------------------------------------
def best_designs(scenario: Scenario) -> list[dict]:
    """Return the report's "Best designs within these limits".

    Two optimisations of ``scenario`` within its ``[limits]``, with the turns free:

    1. the shortest duration (``deployment.duration`` from 0.2 to 2 times the
       scenario's, ``deployment.turns`` from 0.2 to 2.5 times the scenario's);
    2. the slowest peak reel speed at the scenario's duration (turns from 0.5 to 2
       times the scenario's).

    Returns
    -------
    list of dict
        Per optimisation: ``title`` (words), ``objective``, ``sense``, ``value``,
        ``unit``, ``parameters`` (key -> value), ``units`` (key -> unit),
        ``binding`` (constraint names), ``binding_text`` (in words; the bounds of the
        box the optimum sits on too), ``feasible``, ``reason`` (why not, when not) and
        ``result`` (the :class:`OptimizeResult`).
    """
    d = scenario.deployment
    n, T = float(d.turns), float(d.duration)
    runs = [
        ("shortest duration within the limits (turns free)", "deployment.duration",
         {"deployment.duration": (0.2 * T, 2.0 * T),
          "deployment.turns": (max(0.2 * n, 1e-3), 2.5 * n)}),
        (f"slowest peak reel speed at T_F = {T:g} s (turns free)", "max_reel_speed",
         {"deployment.turns": (0.5 * n, 2.0 * n)}),
    ]
    out = []
    for title, objective, vary in runs:
        r = optimize(scenario, objective, vary, "min")
        words = [binding_words(c, scenario) for c in r.binding]
        words += [f"{k} sits on the {side} bound of the search, "
                  f"{vary[k][0 if side == 'lower' else 1]:g}{_unit_note(k)}"
                  for k, side in r.at_bounds.items()]
        unit = SUMMARY_UNITS.get(objective) or key_unit(objective)
        out.append({
            "title": title, "objective": objective, "sense": r.sense, "value": r.value,
            "unit": unit, "parameters": dict(r.parameters),
            "units": {k: key_unit(k) for k in r.parameters},
            "binding": list(r.binding),
            "binding_text": "; ".join(words) if words else "no limit binds (an interior "
                                                             "optimum)",
            "feasible": r.feasible, "reason": r.reason, "result": r,
        })
    return out
