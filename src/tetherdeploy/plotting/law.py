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

#: How a limit line is drawn; each limit has its colour (:data:`LIMIT_COLOURS`).
LIMIT_STYLE = {"ls": ":", "lw": 1.5}

#: Colour of each limit's line and label.
LIMIT_COLOURS = {"max_tension": "#d62728", "min_tension": "#9467bd",
                 "max_strain": "#8c564b", "max_reel_speed": "#d62728"}

#: A limit farther from the data than this many times the data's span is named in the
#: panel but left off the axis (it would squash the curve to a line).
_OFF_SCALE = 1.5


def law_limits(scenario) -> dict[str, list[tuple[float, str, str]]]:
    """Return the ``[limits]`` of ``scenario`` as horizontal lines, per panel program.

    ``{"tension": [(value N, label, key), ...], "length_rate": [(value m/s, label,
    key)]}``, ``key`` naming the limit (its colour in :data:`LIMIT_COLOURS`):
    ``limits.max_tension``, ``limits.min_tension``, the strain limit as the tension
    ``max_strain * EF`` it allows (N), and ``limits.max_reel_speed`` (m/s, on the reel
    speed). A limit of ``inf`` (none) is left out.
    """
    lim = scenario.limits
    ef = scenario.tether.axial_stiffness
    out: dict[str, list[tuple[float, str, str]]] = {"tension": [], "length_rate": []}
    if math.isfinite(lim.max_tension):
        out["tension"].append((lim.max_tension, f"limits.max_tension = {lim.max_tension:g} N",
                               "max_tension"))
    if math.isfinite(lim.min_tension):
        out["tension"].append((lim.min_tension, f"limits.min_tension = {lim.min_tension:g} N",
                               "min_tension"))
    if math.isfinite(lim.max_strain) and math.isfinite(ef):
        t_strain = lim.max_strain * ef
        out["tension"].append((t_strain, f"strain limit {100 * lim.max_strain:g} % "
                                         f"(T = {t_strain:.6g} N)", "max_strain"))
    if math.isfinite(lim.max_reel_speed):
        out["length_rate"].append((lim.max_reel_speed,
                                   f"limits.max_reel_speed = {lim.max_reel_speed:g} m/s",
                                   "max_reel_speed"))
    return out


def _free_side(t: np.ndarray, data: np.ndarray, value: float) -> str:
    """Return "left" or "right": the end of the panel where the curve keeps farther from
    ``value`` (where a label on the line stays off the curve)."""
    k = max(1, len(t) // 4)
    left = float(np.nanmin(np.abs(data[:k] - value)))
    right = float(np.nanmin(np.abs(data[-k:] - value)))
    return "left" if left > right else "right"


def _draw_limits(ax, lines: list[tuple[float, str, str]], t: np.ndarray,
                 data: np.ndarray, compare: np.ndarray | None = None,
                 side: str | None = None) -> None:
    """Draw each limit as a horizontal line labelled on the line, at the end of the
    panel where the curve is farther from it; a limit far off the data is named in the
    panel's title ("above the axis") and not drawn, so that the curve keeps its scale.
    ``side`` ("left" or "right") puts every label at that end (away from a legend)."""
    both = data if compare is None else np.concatenate([data, compare])
    lo, hi = float(np.nanmin(both)), float(np.nanmax(both))
    span = max(hi - lo, abs(hi), 1e-12)
    bottom, top = lo - 0.05 * span, hi + 0.05 * span
    off = []
    for value, label, key in lines:
        colour = LIMIT_COLOURS.get(key, "C3")
        if lo - _OFF_SCALE * span <= value <= hi + _OFF_SCALE * span:
            ax.axhline(value, color=colour, label=label, **LIMIT_STYLE)
            bottom, top = min(bottom, value - 0.08 * span), max(top, value + 0.08 * span)
            end = side or _free_side(t, data, value)
            above = value >= 0.5 * (lo + hi)
            ax.annotate(label, (0.0 if end == "left" else 1.0, value),
                        xycoords=("axes fraction", "data"),
                        xytext=(4 if end == "left" else -4, -3 if above else 3),
                        textcoords="offset points", ha=end,
                        va="top" if above else "bottom", fontsize=7, color=colour,
                        bbox={"fc": "w", "ec": "none", "alpha": 0.8, "pad": 0.5})
        else:
            off.append((value, label, colour))
    ax.set_ylim(bottom, top)
    if off:  # over the panel, never on the curve
        words = [f"{label}, {'above' if value > hi else 'below'} the axis"
                 for value, label, _ in off]
        ax.set_title("; ".join(words), fontsize=7, color=off[0][2], loc="right")


def plot_law(design, fig=None):
    """Plot L, L', theta' and T against time in four panels, with the limits; return it.

    The length panel also shows the reel command, the unstretched length ``l`` the reel
    pays out, and the length-rate panel its speed ``l'``. The ``[limits]`` of the
    scenario are drawn as dotted horizontal lines, each labelled on the line
    (:func:`law_limits`): the tension limits and the tension the strain limit allows on
    the tension panel, the reel speed limit on the rate panel; a limit far off the curve
    is named over the panel ("above the axis") instead of squashing it.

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
    speed = programs.get("reel_speed")
    if speed is not None:
        axes[0, 1].plot(t, speed, lw=1.0, ls="--", color="C1", label="l', reel speed")
    limits = law_limits(design.scenario)
    _draw_limits(axes[0, 1], limits["length_rate"], t,
                 speed if speed is not None else programs["length_rate"],
                 programs["length_rate"], side="right")  # the legend is at the left
    _draw_limits(axes[1, 1], limits["tension"], t, programs["tension"])
    axes[0, 0].legend(loc="upper left", fontsize=8)
    curves = [h for h in axes[0, 1].get_lines() if not h.get_label().startswith(
        ("limits.", "_"))]
    axes[0, 1].legend(handles=curves, loc="upper left", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time t [s]")
    state = "feasible" if design.feasible else "INFEASIBLE"
    kind = design.scenario.law.kind
    name = ("Feedforward deployment law" if kind == "paper"
            else f"Length program law.kind = {kind!r} (not the paper's law)")
    fig.suptitle(f"{name} ({state}); dotted: the limits\n"
                 f"{caption(design.scenario)}", fontsize=10)
    return fig
