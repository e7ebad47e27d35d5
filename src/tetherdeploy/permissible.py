"""Permissible ranges: the intervals of one parameter over which a design is feasible."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tetherdeploy.errors import ScenarioError
from tetherdeploy.region import margins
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
        Every interior edge with the constraint that binds there.
    values, margin : ndarray
        The scan grid and the overall margin on it (>= 0 feasible).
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


def margin_at(scenario: Scenario, key: str, values) -> tuple[np.ndarray, list]:
    """Return the overall feasibility margin and the binding constraint at ``values``."""
    ds = margins(scenario, {key: np.atleast_1d(np.asarray(values, dtype=float))})
    return ds["margin"].values, [str(b) for b in ds["binding"].values]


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

    A grid of ``grid`` values brackets the changes of feasibility; each edge is then
    located by Brent's method on the continuous feasibility margin.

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
    lo = parse_number(f"{key} (--from)", lower)
    hi = parse_number(f"{key} (--to)", upper)
    scenario.get(key)  # unknown keys fail here with the list of valid ones
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ScenarioError(
            f"range of {key}: --from {lo!r} --to {hi!r} is not allowed: expected finite"
            f" bounds with --to > --from ({key_unit(key)})"
        )
    if int(grid) < 3:
        raise ScenarioError(f"--grid {grid!r} is not allowed: expected an integer >= 3")
    for v in (lo, hi):
        scenario.with_overrides({key: v})  # both ends must be valid scenarios
    xtol = 1e-6 * (hi - lo) if xtol is None else xtol
    values = np.linspace(lo, hi, int(grid))
    margin, binding = margin_at(scenario, key, values)
    ok = margin >= 0

    def f(x: float) -> float:
        return float(margin_at(scenario, key, [x])[0][0])

    intervals, edges = [], []
    start = lo if ok[0] else None
    for i in range(len(values) - 1):
        if ok[i] == ok[i + 1]:
            continue
        edge = brentq(f, values[i], values[i + 1], xtol=xtol)
        edges.append((edge, binding[i] if not ok[i] else binding[i + 1]))
        if ok[i + 1]:
            start = edge
        else:
            intervals.append((start, edge))
            start = None
    if start is not None:
        intervals.append((start, hi))
    return RangeResult(key, intervals, edges, values, margin, binding)
