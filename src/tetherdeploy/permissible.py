"""Permissible ranges: the intervals of one parameter over which a design is feasible."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tetherdeploy.core.feasibility import CONSTRAINTS, root_margin
from tetherdeploy.errors import ScenarioError, Status
from tetherdeploy.feedforward import design_batch_groups
from tetherdeploy.scenario import Scenario, key_unit, parse_number


@dataclass(frozen=True)
class RangeResult:
    """Feasible intervals of one scenario parameter.

    Attributes
    ----------
    parameter : str
        The ``section.key`` scanned.
    intervals : list of (float, float)
        Closed feasible intervals, in the parameter's unit; edges found by root finding
        on the feasibility margin to ``xtol`` (1e-6 of the span by default).
    edges : list of (float, str)
        Every interior edge with the constraint that binds there (``"refused"`` where
        the other side is no design: the cable model or the pitch program refuses it).
    values, margin : ndarray
        The scan grid and the overall normalised margin on it (>= 0 feasible, NaN where
        the law is singular).
    binding : list of str
        Binding constraint at each grid value.
    """

    parameter: str
    intervals: list
    edges: list
    values: np.ndarray
    margin: np.ndarray
    binding: list

    def to_dict(self) -> dict:
        """Return the ``range --json`` dictionary."""
        return {
            "parameter": self.parameter,
            "intervals": [[float(a), float(b)] for a, b in self.intervals],
            "edges": [{"value": float(v), "constraint": c} for v, c in self.edges],
        }

    def nearest_edge(self, value: float) -> tuple[float, str, float] | None:
        """Return the permissible edge nearest to ``value``: ``(edge, constraint, distance)``.

        For a feasible ``value`` the nearest edge of its interval (where the design
        stops being feasible); for an infeasible one the nearest edge of any interval
        (where it becomes feasible). Only edges found inside the scan count (a scan
        bound is no edge); None when there is none. ``distance = |edge - value|``, in
        the parameter's unit.
        """
        if not self.edges:
            return None
        edge, constraint = min(self.edges, key=lambda e: abs(e[0] - value))
        return float(edge), constraint, float(abs(edge - value))


def margin_at(scenario: Scenario, key: str, values) -> tuple[np.ndarray, list]:
    """Return the overall normalised margin and the binding constraint at ``values``.

    The margin is NaN where the law is singular (``binding`` is ``"singular"``). One
    :func:`~tetherdeploy.feedforward.design_batch` call without programs over every
    value, with one sample count for all of them (enough for the fastest-spinning
    one), exactly as a sweep of ``key`` over ``values`` computes them. A combination
    that makes no valid scenario, or that the batch cannot design, has a NaN margin
    and no binding constraint (``""``).

    Raises
    ------
    ScenarioError
        A value of ``key`` is not allowed on its own (the message names it).
    """
    values = np.atleast_1d(np.asarray(values, dtype=float))
    n = values.size
    margin = np.full(n, np.nan)
    binding = [""] * n
    scenarios, where = [], []
    for i, v in enumerate(values):
        try:
            scenarios.append(scenario.with_overrides({key: float(v)}))
        except ScenarioError as exc:
            raise ScenarioError(f"range of {key}: value {v:g}: {exc}") from None
        where.append(i)
    if not scenarios:
        return margin, binding
    groups, _ = design_batch_groups(scenarios, where, programs=False)  # a failure: NaN
    for idx, out in groups:
        for j, i in enumerate(idx):
            margin[i] = out["margin"][j]
            if out["status"][j] != Status.INVALID:  # a refused point binds nothing
                binding[i] = CONSTRAINTS[int(out["binding"][j])]
    return margin, binding


def permissible_ranges(
    scenario: Scenario,
    key: str,
    lower,
    upper,
    *,
    grid: int = 201,
    xtol: float | None = None,
) -> RangeResult:
    """Find the intervals of ``key`` in ``[lower, upper]`` where the design is feasible.

    A grid of ``grid`` values brackets the changes of feasibility (one
    :func:`~tetherdeploy.feedforward.design_batch` call over the whole grid, see
    :func:`margin_at`); each edge is then located by Brent's method on the continuous
    feasibility margin, one single-design call per evaluation.

    Parameters
    ----------
    scenario : Scenario
        The other parameters.
    key : str
        Any numeric scenario key, e.g. ``"deployment.turns"``.
    lower, upper : float
        Bounds of the scan, in the unit of ``key``.
    grid : int
        Values in the bracketing scan (>= 3).
    xtol : float, optional
        Absolute tolerance of the edges (default ``1e-6 * (upper - lower)``).

    Returns
    -------
    RangeResult
    """
    from tetherdeploy.feedforward import refuse_baseline

    refuse_baseline(scenario)  # a study of the paper's law: law.kind = "paper"
    lo = parse_number(f"range of {key} (lower)", lower)
    hi = parse_number(f"range of {key} (upper)", upper)
    scenario.get(key)  # unknown keys fail here with the list of valid ones
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ScenarioError(
            f"range of {key}: lower = {lo!r}, upper = {hi!r} is not allowed: expected"
            f" finite bounds with upper > lower ({key_unit(key)})"
        )
    if int(grid) < 3:
        raise ScenarioError(f"grid = {grid!r} is not allowed: expected an integer >= 3")
    for v in (lo, hi):
        scenario.with_overrides({key: v})  # both ends must be valid scenarios
    xtol = 1e-6 * (hi - lo) if xtol is None else xtol
    values = np.linspace(lo, hi, int(grid))
    margin, binding = margin_at(scenario, key, values)
    ok = margin >= 0

    def f(x: float) -> float:
        m, b = margin_at(scenario, key, [x])  # no design (singular, refused): below 0
        return float(root_margin(m, [b[0] == "singular" or bool(np.isnan(m[0]))])[0])

    intervals, edges = [], []
    start = lo if ok[0] else None
    for i in range(len(values) - 1):
        if ok[i] == ok[i + 1]:
            continue
        edge = brentq(f, values[i], values[i + 1], xtol=xtol)
        edges.append((edge, (binding[i] if not ok[i] else binding[i + 1]) or "refused"))
        if ok[i + 1]:
            start = edge
        else:
            intervals.append((start, edge))
            start = None
    if start is not None:
        intervals.append((start, hi))
    return RangeResult(key, intervals, edges, values, margin, binding)
