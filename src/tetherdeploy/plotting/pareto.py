"""Trade-off fronts, drawn from the dataset of :func:`tetherdeploy.pareto`.

:func:`plot_pareto` draws the non-dominated designs of two objectives, each point
coloured by the constraint that binds there (``binding_first``: a ``[limits]``
constraint, a bound of the box, or none: only the trade-off itself), and beside it
where the front lies in the box of the varied parameters.
"""

from __future__ import annotations

import numpy as np

from tetherdeploy.plotting._style import KEY_NAMES, key_label
from tetherdeploy.plotting.region import CONSTRAINT_COLOURS

__all__ = ["BINDING_LABELS", "plot_pareto"]

#: Legend text of what binds along a front.
BINDING_LABELS = {
    "retrieval": "retrieval edge (reel about to pull cable back)",
    "min_tension": "minimum tension limit",
    "max_tension": "maximum tension limit",
    "reel_speed": "reel speed limit",
    "max_strain": "strain limit",
    "spool": "spool capacity",
    "none": "no limit binds (the trade-off only)",
}

_BOUND_COLOURS = ("#17becf", "#bcbd22", "#e377c2", "#7f7f7f", "#393b79", "#637939")


def _axis_label(ds, key: str, sense: str) -> str:
    """Return ``name (maximised) [unit]``: the unit always last, in brackets."""
    if key in ds and "long_name" in ds[key].attrs:
        name, unit = ds[key].attrs["long_name"], ds[key].attrs.get("units", "")
    else:
        name, _, unit = key_label(key).partition(" [")
        unit = unit.removesuffix("]")
    name += " (maximised)" if sense == "max" else ""
    return f"{name} [{unit}]" if unit and unit != "1" else name


def _category_colours(cats: list[str]) -> dict:
    out, b = {}, 0
    for c in cats:
        if c in CONSTRAINT_COLOURS:
            out[c] = CONSTRAINT_COLOURS[c]
        elif c == "none":
            out[c] = "#2ca02c"
        else:
            out[c] = _BOUND_COLOURS[b % len(_BOUND_COLOURS)]
            b += 1
    return out


def _category_label(c: str) -> str:
    if c in BINDING_LABELS:
        return BINDING_LABELS[c]
    if c.startswith("bound: "):
        key, _, side = c[len("bound: "):].rpartition(" ")
        return f"{KEY_NAMES.get(key, key)} at its {side} bound"
    return c


def plot_pareto(ds, fig=None):
    """Draw a front: objective B against objective A, coloured by the binding constraint.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`tetherdeploy.pareto` (or read back from its netCDF file).
    fig : matplotlib Figure, optional
        Drawn into (two axes are added); a new figure when None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from tetherdeploy.plotting import plt

    if fig is None:
        fig = plt.figure(figsize=(11, 4.8), layout="constrained")
    ax, side = fig.subplots(1, 2, width_ratios=[1.6, 1])
    ka, kb = ds.attrs["objectives"].split(",")
    sa, sb = ds.attrs.get("senses", "min,min").split(",")
    a, b = ds[ka].values, ds[kb].values
    cats = [str(c) for c in ds["binding_first"].values]
    order = list(dict.fromkeys(cats))
    colours = _category_colours(order)
    ax.plot(a, b, color="0.6", lw=1, zorder=1)
    for c in order:
        m = np.array([x == c for x in cats])
        ax.scatter(a[m], b[m], s=16, color=colours[c], label=_category_label(c), zorder=2)
    ax.set_xlabel(_axis_label(ds, ka, sa))
    ax.set_ylabel(_axis_label(ds, kb, sb))
    ax.set_title(f"Trade-off front: {ds.sizes['point']} non-dominated feasible designs")
    ax.grid(alpha=0.3)
    ax.legend(title="binding there", fontsize=8, title_fontsize=8, loc="best")
    # Where the front runs in the box: each varied parameter along the front.
    keys = [k for k in ds.attrs.get("varied", "").split(",") if k]
    bounds = {}
    for item in ds.attrs.get("bounds", "").split(";"):
        k, _, span = item.partition("=")
        if span:
            lo, _, hi = span.partition(":")
            bounds[k] = (float(lo), float(hi))
    for j, k in enumerate(keys):
        v = ds[k].values
        lo, hi = bounds.get(k, (np.nanmin(v), np.nanmax(v)))
        frac = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
        side.plot(b, frac, lw=1.5, color=f"C{j}",
                  label=f"{key_label(k)}: {lo:g} to {hi:g}")
    side.set_ylim(-0.05, 1.05)
    side.set_xlabel(_axis_label(ds, kb, sb))
    side.set_ylabel("position in the box (0 lower, 1 upper bound)")
    side.set_title("the varied parameters along the front")
    side.grid(alpha=0.3)
    if keys:
        side.legend(fontsize=8, loc="best")
    return fig
