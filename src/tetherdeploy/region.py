"""Permissible-region maps: where a design is feasible over two parameters, and why.

A region map is a sweep without the sampled programs: at every point of a grid over
two scenario keys it holds the overall feasibility margin (>= 0 feasible), the
normalised margin of each constraint (retrieval, minimum and maximum tension, reel
speed, cable strain, singular law; dimensionless,
:data:`~tetherdeploy.core.feasibility.NORMALISATION`), its slack in its own unit
(``slack_<constraint>``: limit minus value in m, N, m/s or 1 for the strain,
:data:`~tetherdeploy.core.feasibility.SLACK_UNITS`) and the name of the binding one.
A singular point has no margin and no slack (NaN) and ``singular`` binds.
:func:`margins` is the same computation on any grid; the one-parameter
:func:`~tetherdeploy.permissible_ranges` scans with it.

This module computes only; :mod:`tetherdeploy.plotting.region` draws its datasets.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from tetherdeploy.core.feasibility import SLACK_UNITS, slacks
from tetherdeploy.errors import ScenarioError, Status
from tetherdeploy.scenario import Scenario

#: What each constraint means, for legends and reports.
CONSTRAINT_WORDS = {
    "retrieval": "reel must retrieve cable",
    "min_tension": "cable goes slack (minimum tension)",
    "max_tension": "tension above its limit",
    "reel_speed": "reel speed above its limit",
    "max_strain": "cable strain above its limit",
    "spool": "more cable paid out than the spool holds",
    "singular": "singular law (absolute spin stops)",
}

#: The ``[limits]`` keys the slacks are measured against.
_LIMIT_KEYS = ("retrieval_tolerance", "min_tension", "max_tension", "max_reel_speed",
               "max_strain")


def with_slacks(ds, scenario: Scenario):
    """Return ``ds`` with ``slack_<constraint>`` (limit minus value, with ``units``).

    The slacks :func:`~tetherdeploy.feedforward.design_batch` gives, computed from the
    dataset's design scalars and the scenario's ``[limits]`` (a swept limit is taken
    from its coordinate); NaN where the point is not a design (singular, invalid,
    failed). A dataset that already holds them is returned as it is.
    """
    import xarray as xr

    names = [f"slack_{c}" for c in SLACK_UNITS]
    if all(n in ds for n in names):
        return ds
    ref = ds["margin"]
    d = {k: xr.broadcast(ds[k], ref)[0].values
         for k in ("retrieval_length", "min_tension", "max_tension", "max_reel_speed",
                   "max_strain", "payout")}
    limits = {}
    for k in _LIMIT_KEYS:
        key = f"limits.{k}"
        v = ds[key] if key in ds.coords else xr.full_like(ref, getattr(scenario.limits, k),
                                                          dtype=float)
        limits[k] = xr.broadcast(v, ref)[0].values
    cap = (ds["reel.capacity"] if "reel.capacity" in ds.coords
           else xr.full_like(ref, scenario.reel.capacity, dtype=float))
    limits["capacity"] = xr.broadcast(cap, ref)[0].values
    status = xr.broadcast(ds["status"], ref)[0].values
    designed = (status == Status.OK) | (status == Status.INFEASIBLE)
    for c, v in slacks(d, limits, ~designed).items():
        ds[f"slack_{c}"] = (ref.dims, v, {
            "units": SLACK_UNITS[c],
            "long_name": f"slack of {c}: limit minus value (>= 0 holds)"})
    return ds


def margins(scenario: Scenario, grid: Mapping[str, Any], *, executor=None,
            samples: int | None = None) -> Any:
    """Return the feasibility margins over a grid (a sweep without programs).

    Parameters
    ----------
    scenario : Scenario
    grid : mapping of str to spec or values
        As for :func:`tetherdeploy.sweeps.sweep`.
    executor : Executor, optional
        Default serial.
    samples : int, optional
        Samples of each program (default: the largest :func:`design` would use at any
        point of the grid).

    Returns
    -------
    xarray.Dataset
        ``margin``, ``margin_<constraint>`` (normalised, dimensionless, >= 0 where it
        holds, NaN where singular), ``slack_<constraint>`` (limit minus value in the
        constraint's unit, see :func:`with_slacks`), ``binding`` (constraint name),
        ``feasible``, ``status``, ``reason`` and the ``design --json`` scalars over the
        grid's dimensions.
    """
    from tetherdeploy.sweeps import sweep

    return with_slacks(sweep(scenario, grid, executor=executor, programs=False,
                             progress=False, time_samples=None, samples=samples), scenario)


def region_map(
    scenario: Scenario,
    x: tuple[str, Any],
    y: tuple[str, Any],
    *,
    executor=None,
    out=None,
    restart: bool = False,
    progress: Any = None,
) -> Any:
    """Map the permissible region of ``scenario`` over two parameters.

    Parameters
    ----------
    scenario : Scenario
        The other parameters.
    x, y : (str, spec or values)
        The horizontal and vertical parameter, e.g. ``("deployment.turns", "45:90:46")``,
        with a grid as for :func:`tetherdeploy.sweeps.sweep`, in the key's unit.
    executor : Executor, optional
        Where the batches run; default serial.
    out : str or path, optional
        netCDF file; the computation is resumable as for a sweep.
    restart : bool
        Discard partial results of another study at ``out``.
    progress : callable or bool, optional
        As for :func:`tetherdeploy.sweeps.sweep` (stage ``"region"``); default none.

    Returns
    -------
    xarray.Dataset
        Dimensions ``(y key, x key)``; variables as for :func:`margins`; attributes
        ``x`` and ``y`` name the keys and ``feasible_fraction`` the share of feasible
        points.
    """
    from tetherdeploy.sweeps import sweep

    (xk, xs), (yk, ys) = x, y
    if xk == yk:
        raise ScenarioError(f"a region map needs two different parameters: x and y are "
                            f"both {xk}")
    ds = sweep(scenario, {yk: ys, xk: xs}, executor=executor, out=out, restart=restart,
               programs=False, progress=progress, desc="region", time_samples=None)
    ds = with_slacks(ds, scenario)
    ds.attrs.update({"title": "tetherdeploy permissible region", "x": xk, "y": yk,
                     "feasible_fraction": float(np.mean(ds["feasible"].values))})
    if out is not None:
        from tetherdeploy.sweeps import write_netcdf

        write_netcdf(ds, out)  # again, now with the map's attributes (a few kB)
    return ds
