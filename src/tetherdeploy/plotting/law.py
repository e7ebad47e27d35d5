"""``law.png`` of ``tetherdeploy run``: the feedforward law against time, its limits drawn."""

from __future__ import annotations

import math

import numpy as np

from tetherdeploy.plotting._style import caption

__all__ = ["LAW_PANELS", "LIMIT_STYLE", "law_limits", "plot_law"]

#: The four panels: (program, axis label with unit).
LAW_PANELS = (
    ("length", "length L, l [m]"),
    ("length_rate", "length rate L', reel speed l' [m/s]"),
    ("spin_rate", "spin rate θ' [rad/s]"),
    ("tension", "tension T [N]"),
)

#: How a limit line is drawn.
LIMIT_STYLE = {"color": "C3", "ls": ":", "lw": 1.4}

#: A limit farther from the data than this many times the data's span is named in the
#: legend but left off the axis (it would squash the curve to a line).
_OFF_SCALE = 1.0


def law_limits(scenario) -> dict[str, list[tuple[float, str]]]:
    """Return the ``[limits]`` of ``scenario`` as horizontal lines, per panel program.

    ``{"tension": [(value N, label), ...], "length_rate": [(value m/s, label)]}``:
    ``limits.max_tension``, ``limits.min_tension``, the strain limit as the tension
    ``max_strain * EF`` it allows (N), and ``limits.max_reel_speed`` (m/s, on the reel
    speed). A limit of ``inf`` (none) is left out.
    """
    lim = scenario.limits
    ef = scenario.tether.axial_stiffness
    out: dict[str, list[tuple[float, str]]] = {"tension": [], "length_rate": []}
    if math.isfinite(lim.max_tension):
        out["tension"].append((lim.max_tension, f"limits.max_tension = {lim.max_tension:g} N"))
    if math.isfinite(lim.min_tension):
        out["tension"].append((lim.min_tension, f"limits.min_tension = {lim.min_tension:g} N"))
    if math.isfinite(lim.max_strain) and math.isfinite(ef):
        t_strain = lim.max_strain * ef
        out["tension"].append((t_strain, f"strain limit {100 * lim.max_strain:g} % "
                                         f"(T = {t_strain:.6g} N)"))
    if math.isfinite(lim.max_reel_speed):
        out["length_rate"].append((lim.max_reel_speed,
                                   f"limits.max_reel_speed = {lim.max_reel_speed:g} m/s"))
    return out


def _draw_limits(ax, lines: list[tuple[float, str]], data: np.ndarray) -> None:
    """Draw each limit as a labelled horizontal line; one far off the data is named in
    the legend only (with "off the axis"), so that the curve keeps its scale."""
    lo, hi = float(np.nanmin(data)), float(np.nanmax(data))
    span = max(hi - lo, abs(hi), 1e-12)
    bottom, top = lo - 0.05 * span, hi + 0.05 * span
    for value, label in lines:
        near = lo - _OFF_SCALE * span <= value <= hi + _OFF_SCALE * span
        if near:
            ax.axhline(value, label=label, **LIMIT_STYLE)
            bottom, top = min(bottom, value - 0.05 * span), max(top, value + 0.05 * span)
        else:
            where = "above" if value > hi else "below"
            ax.plot([], [], label=f"{label}, {where} the axis", **LIMIT_STYLE)
    ax.set_ylim(bottom, top)


def plot_law(design, fig=None):
    """Plot L, L', theta' and T against time in four panels, with the limits; return it.

    The length panel also shows the reel command, the unstretched length ``l`` the reel
    pays out, and the length-rate panel its speed ``l'``. The ``[limits]`` of the
    scenario are drawn as dotted horizontal lines, labelled (:func:`law_limits`): the
    tension limits and the tension the strain limit allows on the tension panel, the
    reel speed limit on the rate panel; a limit far off the curve is named in the
    legend ("above the axis") instead of squashing it.

    Parameters
    ----------
    design : Design
        Its ``t``, ``programs`` (``length``, ``reel_length``, ``length_rate``,
        ``reel_speed``, ``spin_rate``, ``tension``), ``feasible`` and ``scenario`` are
        drawn as they are.
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from tetherdeploy.plotting import plt

    fig = fig or plt.figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    t, programs = design.t, design.programs
    names = {"length": "L, designed length (stretched)", "length_rate": "L', length rate"}
    for ax, (name, label) in zip(axes.flat, LAW_PANELS, strict=True):
        ax.plot(t, programs[name], lw=1.2, color="C0", label=names.get(name))
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].plot(t, programs["reel_length"], lw=1.0, ls="--", color="C1",
                    label="l, reel command (unstretched)")
    rate = programs["length_rate"]
    if "reel_speed" in programs:
        axes[0, 1].plot(t, programs["reel_speed"], lw=1.0, ls="--", color="C1",
                        label="l', reel speed")
        rate = np.concatenate([rate, programs["reel_speed"]])
    limits = law_limits(design.scenario)
    _draw_limits(axes[0, 1], limits["length_rate"], rate)
    _draw_limits(axes[1, 1], limits["tension"], programs["tension"])
    axes[0, 0].legend(loc="upper left", fontsize=8)
    axes[0, 1].legend(loc="best", fontsize=8)
    if limits["tension"]:
        axes[1, 1].legend(loc="best", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time t [s]")
    state = "feasible" if design.feasible else "INFEASIBLE"
    fig.suptitle(f"Feedforward deployment law ({state}); dotted: the limits\n"
                 f"{caption(design.scenario)}", fontsize=10)
    return fig
