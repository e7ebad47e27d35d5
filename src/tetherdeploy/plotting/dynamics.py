"""Figures of a simulated deployment: the paper's Fig. 12 and Fig. 13.

Each function takes a :class:`~tetherdeploy.simulation.Trajectory` (its sampled arrays:
``time``, ``variables``, the phase masks, ``scenario``, ``model``) and optionally its
``summary()`` already computed, and ``ax=None``; it returns the figure.
"""

from __future__ import annotations

import math

import numpy as np

from tetherdeploy.plotting._style import caption, new_axes

__all__ = ["equal_spans", "plot_spin_ripple", "plot_trajectory_3d", "set_equal_aspect_3d"]


def plot_spin_ripple(traj, ax=None, *, summary=None):
    """Plot the spin rate after deployment about its mean, as in the paper's Fig. 12.

    The gravitational torque ``-3 omega^2 m* L^2 sin theta cos theta`` makes the spin
    rate ripple at twice the spin frequency; the title gives the measured ripple
    (half peak-to-peak), its frequency, and the tension ripple that goes with it.

    Parameters
    ----------
    traj : Trajectory
        A run with a free phase (``t_end > T_F``).
    ax : matplotlib.axes.Axes, optional
        Draw here; without it a new figure gets the scenario as its title.
    summary : dict, optional
        ``traj.summary()``, when already computed (``spin_rate_mean``,
        ``spin_rate_ripple``, ``spin_ripple_frequency``, ``tension_ripple``).

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    .. [1] The paper, Fig. 12 and the text after it (tension ripple about 0.0002 N).
    """
    fig, ax, created = new_axes(ax, size=(8, 4.2))
    s = summary if summary is not None else traj.summary()
    free = traj.free_phase
    t = traj.time[free]
    mean = s["spin_rate_mean"]
    if t.size:
        ax.plot(t, traj.spin_rate[free] - mean, lw=1.0, color="C0")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    else:
        ax.text(0.5, 0.5, "no free phase: run with t_end > deployment.duration",
                ha="center", va="center", transform=ax.transAxes)
    ax.set_ylabel("spin rate θ' − its mean [rad/s]")
    ax.set_xlabel("time t [s]")
    w = traj.scenario.deployment.final_spin_rate
    ax.set_title(
        f"Spin rate after deployment ({traj.model} model): mean {mean:.9g} rad/s, "
        f"ripple ±{s['spin_rate_ripple']:.3g} rad/s\nat {s['spin_ripple_frequency']:.4g}"
        f" rad/s (2 wF = {2 * w:g} rad/s); tension ripple ±{s['tension_ripple']:.2g} N",
        fontsize=9,
    )
    if created:
        fig.suptitle(f"scenario: {caption(traj.scenario)}", fontsize=8)
    return fig


def _upper_body(traj, sel):
    """The upper body relative to the centre of mass, m (three arrays)."""
    v = traj.variables
    if all(f"upper_{a}" in v and f"centre_{a}" in v for a in "xyz"):
        return tuple(v[f"upper_{a}"][sel] - v[f"centre_{a}"][sel] for a in "xyz")
    return tuple(0.5 * v[a][sel] for a in "xyz")  # equal end masses


def equal_spans(x, y, z, *, floor: float = 0.15) -> tuple:
    """Return the axis limits ``((x0, x1), (y0, y1), (z0, z1))`` of a 3-D path, m.

    Each span covers its data (5 % padding), centred on it; a span thinner than
    ``floor`` times the largest one (an almost planar path) is widened to that, so the
    box keeps a visible depth (room for its tick labels). With a box aspect equal to the spans
    (:func:`set_equal_aspect_3d`) one metre is as long on every axis.
    """
    data = [np.asarray(a, dtype=float) for a in (x, y, z)]
    lo = [float(np.nanmin(a)) if np.any(np.isfinite(a)) else -0.5 for a in data]
    hi = [float(np.nanmax(a)) if np.any(np.isfinite(a)) else 0.5 for a in data]
    spans = [1.1 * (b - a) for a, b in zip(lo, hi, strict=True)]
    top = max(max(spans), 1e-9)
    spans = [max(sp, floor * top) for sp in spans]
    return tuple(((a + b) / 2 - sp / 2, (a + b) / 2 + sp / 2)
                 for a, b, sp in zip(lo, hi, spans, strict=True))


def set_equal_aspect_3d(ax, x, y, z) -> None:
    """Give a 3-D axes equal scales: limits from :func:`equal_spans`, box aspect equal
    to those spans (one metre as long along x, y and z)."""
    from matplotlib.ticker import MaxNLocator

    (x0, x1), (y0, y1), (z0, z1) = equal_spans(x, y, z)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_zlim(z0, z1)
    spans = (x1 - x0, y1 - y0, z1 - z0)
    ax.set_box_aspect(spans, zoom=0.85)  # room for the axis labels at the edges
    for axis, span in zip((ax.xaxis, ax.yaxis, ax.zaxis), spans, strict=True):
        if span < 0.5 * max(spans):  # a thin side: few ticks, so that they stay apart
            axis.set_major_locator(MaxNLocator(nbins=max(2, round(8 * span / max(spans)))))


def plot_trajectory_3d(traj, ax=None, *, free_phase: bool = False):
    """Plot the path of the upper end body in the orbital frame, as in the paper's Fig. 13.

    The body that is up (along the local vertical x) at push-off, relative to the
    tether's centre of mass: the spiral it winds while the reel pays out; the lower
    body's path is the same turned by pi. Axes x local vertical, y along the velocity,
    z orbit normal, m, drawn to equal scale (:func:`set_equal_aspect_3d`; an almost
    planar path keeps a depth of 15 % of its width).

    Parameters
    ----------
    traj : Trajectory
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        A 3-D axes (``projection="3d"``); without it a new figure gets the scenario as
        its title.
    free_phase : bool
        Also draw the free phase after the deployment.

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    .. [1] The paper, Fig. 13 (deployment to 16 m at 1 rad/s).
    """
    fig, ax, created = new_axes(ax, size=(7, 6), projection="3d")
    sel = np.ones_like(traj.time, dtype=bool) if free_phase else traj.deployment
    x, y, z = _upper_body(traj, sel)
    ax.plot(x, y, z, lw=0.6, color="C0")
    if x.size:
        ax.scatter([x[0]], [y[0]], [z[0]], color="C2", s=15, label="push-off")
        ax.scatter([x[-1]], [y[-1]], [z[-1]], color="C3", s=15, label="end")
    ax.set_xlabel("x, local vertical [m]")
    ax.set_ylabel("y, along track [m]")
    ax.set_zlabel("z, orbit normal [m]")
    set_equal_aspect_3d(ax, x, y, z)
    L_end = float(traj.length[sel][-1]) if x.size else math.nan
    ax.set_title(
        f"Upper body relative to the centre of mass ({traj.model} model); "
        f"final length {L_end:.4f} m",
        fontsize=9,
    )
    if x.size:
        ax.legend(loc="upper left", fontsize=8)
    if created:
        fig.suptitle(f"scenario: {caption(traj.scenario)}", fontsize=8)
    return fig
