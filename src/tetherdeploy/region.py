"""Permissible-region maps: where a design is feasible over two parameters, and why.

A region map is a sweep without the sampled programs: at every point of a grid over
two scenario keys it holds the overall feasibility margin (>= 0 feasible), the
margin of each constraint (retrieval, minimum and maximum tension, reel speed,
singular law) and the name of the binding one. :func:`margins` is the same
computation on any grid; the one-parameter :func:`~tetherdeploy.permissible_ranges`
scans with it.

This module computes only; :mod:`tetherdeploy.plotting.region` draws its datasets.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import Scenario

#: What each constraint means, for legends and reports.
CONSTRAINT_WORDS = {
    "retrieval": "reel must retrieve cable",
    "min_tension": "cable goes slack (minimum tension)",
    "max_tension": "tension above its limit",
    "reel_speed": "reel speed above its limit",
    "singular": "singular law (absolute spin stops)",
}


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
        ``margin``, ``margin_<constraint>`` (dimensionless, >= 0 where it holds),
        ``binding`` (constraint name), ``feasible``, ``status``, ``reason`` and the
        ``design --json`` scalars over the grid's dimensions.
    """
    from tetherdeploy.sweeps import sweep

    return sweep(scenario, grid, executor=executor, programs=False, progress=False,
                 time_samples=None, samples=samples)


def region_map(
    scenario: Scenario,
    x: tuple[str, Any],
    y: tuple[str, Any],
    *,
    executor=None,
    out=None,
    restart: bool = False,
    progress: bool = True,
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
    progress : bool
        Progress bar for runs over a second.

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
    ds.attrs.update({"title": "tetherdeploy permissible region", "x": xk, "y": yk,
                     "feasible_fraction": float(np.mean(ds["feasible"].values))})
    if out is not None:
        from tetherdeploy.sweeps import write_netcdf

        write_netcdf(ds, out)  # again, now with the map's attributes (a few kB)
    return ds
