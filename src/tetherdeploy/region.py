"""Permissible-region maps: where a design is feasible over two parameters, and why.

A region map is a sweep without the sampled programs: at every point of a grid over
two scenario keys it holds the overall feasibility margin (>= 0 feasible), the
margin of each constraint (retrieval, minimum and maximum tension, reel speed,
singular law) and the name of the binding one. :func:`margins` is the same
computation on any grid; the one-parameter :func:`~tetherdeploy.permissible_ranges`
scans with it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from tetherdeploy.core.feasibility import CONSTRAINTS
from tetherdeploy.errors import ScenarioError
from tetherdeploy.scenario import Scenario, key_unit

#: Colour of each binding constraint in region figures.
CONSTRAINT_COLOURS = {
    "retrieval": "#d62728",
    "min_tension": "#1f77b4",
    "max_tension": "#ff7f0e",
    "reel_speed": "#9467bd",
    "singular": "#7f7f7f",
}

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
        raise ScenarioError(f"a region map needs two different parameters, got {xk} twice")
    ds = sweep(scenario, {yk: ys, xk: xs}, executor=executor, out=out, restart=restart,
               programs=False, progress=progress, desc="region", time_samples=None)
    ds.attrs.update({"title": "tetherdeploy permissible region", "x": xk, "y": yk,
                     "feasible_fraction": float(np.mean(ds["feasible"].values))})
    if out is not None:
        from tetherdeploy.sweeps import write_netcdf

        write_netcdf(ds, out)  # again, now with the map's attributes (a few kB)
    return ds


def _label(key: str) -> str:
    names = {
        "deployment.turns": "turns n",
        "deployment.duration": "duration T_F",
        "deployment.initial_length": "initial length L0",
        "deployment.initial_spin_rate": "initial spin rate w0",
        "deployment.final_spin_rate": "final spin rate wF",
    }
    unit = key_unit(key)
    return f"{names.get(key, key)} [{unit}]" if unit != "1" else names.get(key, key)


def plot_region(ds, fig=None, *, mark: tuple[float, float] | None = None, caption: str = ""):
    """Draw a region map: binding constraint (left) and overall margin (right).

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`region_map` (``x`` and ``y`` attributes name the axes).
    fig : matplotlib.figure.Figure, optional
    mark : (float, float), optional
        A design to mark, ``(x, y)`` in the keys' units.
    caption : str
        Scenario line under the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.colors as mcolors
    from matplotlib.patches import Patch

    from tetherdeploy.plotting import plt

    xk, yk = ds.attrs["x"], ds.attrs["y"]
    xv, yv = ds[xk].values, ds[yk].values
    fig = fig or plt.figure(figsize=(11, 4.6), layout="constrained")
    ax_b, ax_m = fig.subplots(1, 2, sharey=True)
    feasible = ds["feasible"].values.astype(bool)
    binding = ds["binding"].values.astype(str)
    # Binding constraint: its colour, lighter where it still holds.
    rgba = np.zeros(binding.shape + (4,))
    for name, colour in CONSTRAINT_COLOURS.items():
        rgba[binding == name] = mcolors.to_rgba(colour)
    rgba[feasible, 3] = 0.35
    rgba[binding == "", :] = (1, 1, 1, 1)
    ax_b.imshow(rgba, origin="lower", aspect="auto", interpolation="nearest",
                extent=_extent(xv, yv))
    present = [c for c in CONSTRAINTS if np.any(binding == c)]
    handles = [Patch(color=CONSTRAINT_COLOURS[c], label=CONSTRAINT_WORDS[c]) for c in present]
    ax_b.legend(handles=handles, fontsize=7, loc="upper center", ncol=2,
                bbox_to_anchor=(0.5, -0.14), title="binding constraint (pale: it holds)",
                title_fontsize=7, frameon=False)
    ax_b.set_title("binding constraint", fontsize=10)
    margin = ds["margin"].values
    finite = np.where(np.isfinite(margin), margin, np.nan)
    lim = float(np.nanmax(np.abs(finite))) if np.any(np.isfinite(finite)) else 1.0
    # Symmetric, so that white is the limit itself (margin 0).
    norm = mcolors.SymLogNorm(linthresh=1e-2, vmin=-lim, vmax=lim, base=10)
    mesh = ax_m.pcolormesh(xv, yv, finite, cmap="RdBu", norm=norm, shading="nearest")
    fig.colorbar(mesh, ax=ax_m, label="overall margin (>= 0 feasible)")
    ax_m.set_title("feasibility margin", fontsize=10)
    for ax in (ax_b, ax_m):
        if np.any(feasible) and not np.all(feasible) and len(xv) > 1 and len(yv) > 1:
            ax.contour(xv, yv, feasible.astype(float), levels=[0.5], colors="k",
                       linewidths=1.5)
        if mark is not None:
            ax.plot(*mark, marker="*", color="gold", mec="k", ms=14, ls="none",
                    label="this design")
        ax.set_xlabel(_label(xk))
    ax_b.set_ylabel(_label(yk))
    share = 100.0 * float(np.mean(feasible))
    title = f"Permissible region over {xk} and {yk}: {share:.0f} % of the grid feasible"
    fig.suptitle(title + (f"\n{caption}" if caption else ""), fontsize=10)
    return fig


def _extent(x: np.ndarray, y: np.ndarray) -> list[float]:
    def edges(v):
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        h0, h1 = (v[1] - v[0]) / 2, (v[-1] - v[-2]) / 2
        return v[0] - h0, v[-1] + h1

    return [*edges(x), *edges(y)]


def plot_margins_1d(ds, key: str, ax=None, *, mark: float | None = None, caption: str = ""):
    """Draw each constraint's margin along one parameter, feasible spans shaded.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`margins` over the single key ``key``.
    key : str
    ax : matplotlib.axes.Axes, optional
    mark : float, optional
        The design's value of ``key``.
    caption : str
        Scenario line under the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from tetherdeploy.plotting import plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    else:
        fig = ax.figure
    x = ds[key].values
    for c in CONSTRAINTS[:-1]:
        m = ds[f"margin_{c}"].values
        if np.any(np.isfinite(m)):
            ax.plot(x, m, color=CONSTRAINT_COLOURS[c], label=c, lw=1.4)
    sing = ds["binding"].values.astype(str) == "singular"
    feasible = ds["feasible"].values.astype(bool)
    ax.fill_between(x, 0, 1, where=feasible, transform=ax.get_xaxis_transform(),
                    color="tab:green", alpha=0.12, label="feasible")
    if np.any(sing):
        ax.fill_between(x, 0, 1, where=sing, transform=ax.get_xaxis_transform(),
                        color="0.5", alpha=0.25, label="singular")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_yscale("symlog", linthresh=1e-2)
    if mark is not None:
        ax.axvline(mark, color="k", ls="--", lw=1, label="this design")
    ax.set_xlabel(_label(key))
    ax.set_ylabel("margin (>= 0 holds)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"Constraint margins along {key}" + (f"\n{caption}" if caption else ""),
                 fontsize=9)
    return fig
