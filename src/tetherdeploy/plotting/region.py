"""Permissible-region figures, drawn from the data of :mod:`tetherdeploy.region`.

:func:`plot_region` draws a :func:`~tetherdeploy.region.region_map` dataset (feasible
mask, binding constraint, overall margin); :func:`plot_margins_1d` draws the margins of
every constraint from a one-key :func:`~tetherdeploy.region.margins` dataset.
"""

from __future__ import annotations

import numpy as np

from tetherdeploy.core.feasibility import CONSTRAINTS
from tetherdeploy.plotting._style import key_label, new_axes, set_symlog_ticks
from tetherdeploy.region import CONSTRAINT_WORDS

__all__ = ["CONSTRAINT_COLOURS", "plot_margins_1d", "plot_region"]

#: Colour of each binding constraint in region figures.
CONSTRAINT_COLOURS = {
    "retrieval": "#d62728",
    "min_tension": "#1f77b4",
    "max_tension": "#ff7f0e",
    "reel_speed": "#9467bd",
    "singular": "#7f7f7f",
}

#: Linear half-width of the symmetric-log margin scales (margins are dimensionless).
MARGIN_LINTHRESH = 1e-2


def _extent(x: np.ndarray, y: np.ndarray) -> list[float]:
    def edges(v):
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        h0, h1 = (v[1] - v[0]) / 2, (v[-1] - v[-2]) / 2
        return v[0] - h0, v[-1] + h1

    return [*edges(x), *edges(y)]


def plot_region(ds, fig=None, *, mark: tuple[float, float] | None = None, caption: str = ""):
    """Draw a region map: binding constraint (left) and overall margin (right).

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`~tetherdeploy.region.region_map`: ``feasible``, ``binding``,
        ``margin`` over ``(y, x)``, the ``x`` and ``y`` attributes naming the keys.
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
    fig = fig or plt.figure(figsize=(11, 4.8), layout="constrained")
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
    lim = max(lim, 10 * MARGIN_LINTHRESH)
    # Symmetric, so that white is the limit itself (margin 0).
    norm = mcolors.SymLogNorm(linthresh=MARGIN_LINTHRESH, vmin=-lim, vmax=lim, base=10)
    mesh = ax_m.pcolormesh(xv, yv, finite, cmap="RdBu", norm=norm, shading="nearest")
    bar = fig.colorbar(mesh, ax=ax_m, label="overall margin (>= 0 feasible)")
    set_symlog_ticks(bar.ax.yaxis, lim, MARGIN_LINTHRESH, per_side=3)
    ax_m.set_title("feasibility margin", fontsize=10)
    for ax in (ax_b, ax_m):
        if np.any(feasible) and not np.all(feasible) and len(xv) > 1 and len(yv) > 1:
            ax.contour(xv, yv, feasible.astype(float), levels=[0.5], colors="k",
                       linewidths=1.5)
        if mark is not None:
            ax.plot(*mark, marker="*", color="gold", mec="k", ms=14, ls="none",
                    label="this design")
        ax.set_xlabel(key_label(xk))
    ax_b.set_ylabel(key_label(yk))
    share = 100.0 * float(np.mean(feasible))
    title = f"Permissible region over {xk} and {yk}: {share:.0f} % of the grid feasible"
    fig.suptitle(title + (f"\n{caption}" if caption else ""), fontsize=10)
    return fig


def plot_margins_1d(ds, key: str, ax=None, *, mark: float | None = None, caption: str = ""):
    """Draw each constraint's margin along one parameter, feasible spans shaded.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`~tetherdeploy.region.margins` over the single key ``key``
        (``margin_<constraint>``, ``binding``, ``feasible``).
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
    fig, ax, _ = new_axes(ax, size=(7, 4))
    x = ds[key].values
    top = 0.0
    for c in CONSTRAINTS[:-1]:
        m = ds[f"margin_{c}"].values
        if np.any(np.isfinite(m)):
            ax.plot(x, m, color=CONSTRAINT_COLOURS[c], label=c, lw=1.4)
            top = max(top, float(np.nanmax(np.abs(m))))
    sing = ds["binding"].values.astype(str) == "singular"
    feasible = ds["feasible"].values.astype(bool)
    ax.fill_between(x, 0, 1, where=feasible, transform=ax.get_xaxis_transform(),
                    color="tab:green", alpha=0.12, label="feasible")
    if np.any(sing):
        ax.fill_between(x, 0, 1, where=sing, transform=ax.get_xaxis_transform(),
                        color="0.5", alpha=0.25, label="singular")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_yscale("symlog", linthresh=MARGIN_LINTHRESH)
    set_symlog_ticks(ax.yaxis, max(top, 10 * MARGIN_LINTHRESH), MARGIN_LINTHRESH)
    if mark is not None:
        ax.axvline(mark, color="k", ls="--", lw=1, label="this design")
    ax.set_xlabel(key_label(key))
    ax.set_ylabel("margin (>= 0 holds)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"Constraint margins along {key}" + (f"\n{caption}" if caption else ""),
                 fontsize=9)
    return fig
