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

__all__ = ["CONSTRAINT_COLOURS", "FEASIBLE_COLOUR", "FEASIBLE_WORDS", "NO_MARGIN_STYLE",
           "no_margin_masks", "plot_margins_1d", "plot_region"]

#: Colour of each binding constraint in region figures.
CONSTRAINT_COLOURS = {
    "retrieval": "#d62728",
    "min_tension": "#1f77b4",
    "max_tension": "#ff7f0e",
    "reel_speed": "#9467bd",
    "max_strain": "#8c564b",
    "spool": "#e377c2",
    "singular": "#7f7f7f",
}

#: Colour of the feasible cells of a region map, and their legend words.
FEASIBLE_COLOUR = "#2ca02c"
FEASIBLE_WORDS = "feasible: every limit holds"

#: Linear half-width of the symmetric-log margin scales (margins are dimensionless).
MARGIN_LINTHRESH = 1e-2


#: How a point with no margin is drawn in every map: a singular law, and a point
#: that is no design at all (refused as invalid, or failed).
NO_MARGIN_STYLE = {
    "singular": {"facecolor": "0.72", "hatch": "///", "edgecolor": "0.35",
                 "label": "singular law: no margin"},
    "no_design": {"facecolor": "0.92", "hatch": "xx", "edgecolor": "0.55",
                  "label": "no design (refused or failed): no margin"},
}


def _extent(x: np.ndarray, y: np.ndarray) -> list[float]:
    def edges(v):
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        h0, h1 = (v[1] - v[0]) / 2, (v[-1] - v[-2]) / 2
        return v[0] - h0, v[-1] + h1

    return [*edges(x), *edges(y)]


def _cell_edges(v: np.ndarray) -> np.ndarray:
    """Return the edges of the cells centred on the grid values ``v``."""
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def no_margin_masks(ds) -> dict:
    """Return the boolean masks of the points with no margin, keyed as NO_MARGIN_STYLE.

    ``singular``: the law is singular (status singular, or ``binding == "singular"``);
    ``no_design``: any other point without a margin (status invalid or failed).
    """
    from tetherdeploy.errors import Status

    binding = ds["binding"].values.astype(str)
    if "status" in ds:
        status = ds["status"].values
        sing = (status == Status.SINGULAR) | (binding == "singular")
        other = ~sing & (status != Status.OK) & (status != Status.INFEASIBLE)
    else:
        sing = binding == "singular"
        other = ~sing & ~np.isfinite(ds["margin"].values)
    return {"singular": sing, "no_design": other}


def _hatch_cells(ax, xv, yv, mask, style) -> bool:
    """Hatch the cells of ``mask`` (shape (len(yv), len(xv))); return whether any."""
    if not np.any(mask):
        return False
    z = np.ma.masked_where(~mask, np.ones(mask.shape))
    kw = {k: v for k, v in style.items() if k != "label"}
    from matplotlib.colors import ListedColormap

    ax.pcolor(_cell_edges(xv), _cell_edges(yv), z, cmap=ListedColormap([kw["facecolor"]]),
              hatch=kw["hatch"], edgecolor=kw["edgecolor"], linewidth=0.0)
    return True


def _no_margin_handles(present: list[str]):
    from matplotlib.patches import Patch

    return [Patch(facecolor=NO_MARGIN_STYLE[k]["facecolor"], hatch=NO_MARGIN_STYLE[k]["hatch"],
                  edgecolor=NO_MARGIN_STYLE[k]["edgecolor"], label=NO_MARGIN_STYLE[k]["label"])
            for k in present]


def _label_spot(xv, yv, mask, mark) -> tuple[float, float] | None:
    """Return where to write "feasible": the feasible cell deepest inside the band
    (farthest, in grid steps, from any cell outside it), away from the design's star."""
    if not np.any(mask):
        return None
    iy, ix = np.nonzero(mask)
    oy, ox = np.nonzero(~mask)
    # in grid steps, from the nearest cell outside the band or the map's edge
    depth = np.minimum.reduce([iy + 1, ix + 1, len(yv) - iy, len(xv) - ix]).astype(float)
    if oy.size:
        depth = np.minimum(depth, np.min(np.hypot(iy[:, None] - oy[None, :],
                                                  ix[:, None] - ox[None, :]), axis=1))
    if mark is not None and len(xv) > 1 and len(yv) > 1:
        # distance from the star in grid steps: keep two steps clear of it
        sx = (mark[0] - xv[0]) / (xv[1] - xv[0])
        sy = (mark[1] - yv[0]) / (yv[1] - yv[0])
        clear = np.hypot(ix - sx, iy - sy) >= 2.5
        if np.any(clear):
            depth = np.where(clear, depth, -1.0)
    k = int(np.argmax(depth))
    return float(xv[ix[k]]), float(yv[iy[k]])


def plot_region(ds, fig=None, *, mark: tuple[float, float] | None = None, caption: str = ""):
    """Draw a region map: the feasible band (left) and the overall margin (right).

    The left panel colours the feasible cells as feasible (and writes "feasible" in the
    band), and each infeasible cell in the colour of the limit broken there.

    Points with no margin (a singular law; a refused or failed point) are hatched grey
    in both panels, with a legend entry, never coloured as a margin.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`~tetherdeploy.region.region_map`: ``feasible``, ``binding``,
        ``margin`` (and ``status``) over ``(y, x)``, the ``x`` and ``y`` attributes
        naming the keys.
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
    fig = fig or plt.figure(figsize=(11, 5.2), layout="constrained")
    ax_b, ax_m = fig.subplots(1, 2, sharey=True)
    feasible = ds["feasible"].values.astype(bool)
    binding = ds["binding"].values.astype(str)
    masks = no_margin_masks(ds)
    none = masks["singular"] | masks["no_design"]
    # Feasible cells: one colour, labelled feasible. Infeasible cells: the colour of the
    # constraint that binds there (the limit broken), in the words of that limit.
    rgba = np.ones(binding.shape + (4,))
    for name, colour in CONSTRAINT_COLOURS.items():
        if name != "singular":
            rgba[(binding == name) & ~none & ~feasible] = mcolors.to_rgba(colour, 0.8)
    rgba[feasible & ~none] = mcolors.to_rgba(FEASIBLE_COLOUR, 0.45)
    rgba[none | ((binding == "") & ~feasible)] = (1, 1, 1, 1)
    ax_b.imshow(rgba, origin="lower", aspect="auto", interpolation="nearest",
                extent=_extent(xv, yv))
    present = [c for c in CONSTRAINTS[:-1] if np.any((binding == c) & ~none & ~feasible)]
    drawn = []
    for ax in (ax_b, ax_m):
        drawn = [k for k, mk in masks.items()
                 if _hatch_cells(ax, xv, yv, mk, NO_MARGIN_STYLE[k])]
    handles = []
    if np.any(feasible & ~none):
        handles.append(Patch(color=FEASIBLE_COLOUR, alpha=0.45, label=FEASIBLE_WORDS))
    handles += [Patch(color=CONSTRAINT_COLOURS[c], alpha=0.8, label=CONSTRAINT_WORDS[c])
                for c in present]
    handles += _no_margin_handles(drawn)
    ax_b.legend(handles=handles, fontsize=7, loc="upper center", ncol=2,
                bbox_to_anchor=(0.5, -0.14), title="feasible, or the limit broken there",
                title_fontsize=7, frameon=False)
    spot = _label_spot(xv, yv, feasible & ~none, mark)
    if spot is not None:
        ax_b.annotate("feasible", spot, ha="center", va="center", fontsize=9,
                      fontweight="bold", color="#0b5d1e",
                      bbox={"fc": "w", "ec": "#0b5d1e", "alpha": 0.8, "pad": 2.0})
    ax_b.set_title("feasible band and the limit broken outside it", fontsize=10)
    margin = ds["margin"].values
    finite = np.where(np.isfinite(margin) & ~none, margin, np.nan)
    lim = float(np.nanmax(np.abs(finite))) if np.any(np.isfinite(finite)) else 1.0
    lim = max(lim, 10 * MARGIN_LINTHRESH)
    # Symmetric, so that white is the limit itself (margin 0).
    norm = mcolors.SymLogNorm(linthresh=MARGIN_LINTHRESH, vmin=-lim, vmax=lim, base=10)
    mesh = ax_m.pcolormesh(xv, yv, finite, cmap="RdBu", norm=norm, shading="nearest")
    bar = fig.colorbar(mesh, ax=ax_m,
                       label="overall normalised margin (dimensionless, >= 0 feasible)")
    set_symlog_ticks(bar.ax.yaxis, lim, MARGIN_LINTHRESH, per_side=3)
    ax_m.set_title("feasibility margin (smallest normalised margin)", fontsize=10)
    if drawn:
        ax_m.legend(handles=_no_margin_handles(drawn), fontsize=7, loc="upper center",
                    bbox_to_anchor=(0.5, -0.14), frameon=False)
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


def _runs(mask) -> list[tuple[int, int]]:
    """Return the ``(first, last)`` indices of each run of True in ``mask``."""
    out, start = [], None
    for i, v in enumerate(np.asarray(mask, bool)):
        if v and start is None:
            start = i
        elif not v and start is not None:
            out.append((start, i - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def plot_margins_1d(ds, key: str, ax=None, *, mark: float | None = None, caption: str = ""):
    """Draw each constraint's normalised margin along one parameter, feasible spans shaded.

    The legend stands outside the axes, to their right, off the curves.

    Singular points (and points that are no design) have no margin: their spans are
    hatched grey, with a legend entry.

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
    fig, ax, _ = new_axes(ax, size=(9, 4))
    x = ds[key].values
    top = 0.0
    for c in CONSTRAINTS[:-1]:
        m = ds[f"margin_{c}"].values
        if np.any(np.isfinite(m)):
            ax.plot(x, m, color=CONSTRAINT_COLOURS[c], label=c, lw=1.4)
            top = max(top, float(np.nanmax(np.abs(m))))
    feasible = ds["feasible"].values.astype(bool)
    ax.fill_between(x, 0, 1, where=feasible, transform=ax.get_xaxis_transform(),
                    color="tab:green", alpha=0.12, label="feasible")
    edges = _cell_edges(x)
    for k, mk in no_margin_masks(ds).items():
        st = NO_MARGIN_STYLE[k]
        for i, j in _runs(mk):  # whole cells, so that a lone point shows too
            ax.axvspan(edges[i], edges[j + 1], facecolor=st["facecolor"], hatch=st["hatch"],
                       edgecolor=st["edgecolor"], lw=0.0, alpha=0.6,
                       label=st["label"] if i == _runs(mk)[0][0] else None)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_yscale("symlog", linthresh=MARGIN_LINTHRESH)
    set_symlog_ticks(ax.yaxis, max(top, 10 * MARGIN_LINTHRESH), MARGIN_LINTHRESH)
    if mark is not None:
        ax.axvline(mark, color="k", ls="--", lw=1, label="this design")
    ax.set_xlabel(key_label(key))
    ax.set_ylabel("normalised margin (dimensionless, >= 0 holds)")
    # Outside the axes, right of them: never on the curves.
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title(f"Constraint margins along {key}" + (f"\n{caption}" if caption else ""),
                 fontsize=9)
    return fig
