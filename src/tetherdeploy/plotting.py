"""Figures of designs and simulations. Matplotlib stays out of ``core``.

Every function takes ``ax=None`` (or ``fig=None``) and returns the figure; the Agg
backend is used when no display is available.
"""

from __future__ import annotations

import matplotlib

if matplotlib.get_backend().lower() not in {"agg", "pdf", "svg", "ps", "cairo"}:
    import os

    if not os.environ.get("DISPLAY"):
        matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402


def _caption(scenario) -> str:
    d = scenario.deployment
    return (
        f"L0 = {d.initial_length:g} m, w0 = {d.initial_spin_rate:g} rad/s, "
        f"wF = {d.final_spin_rate:g} rad/s, n = {d.turns:g}, T_F = {d.duration:g} s, "
        f"m = {scenario.tether.end_mass:g} kg, EF = {scenario.tether.axial_stiffness:g} N"
    )


def plot_law(design, fig=None):
    """Plot L, L', theta' and T against time in four panels; return the figure.

    Parameters
    ----------
    design : Design
    fig : matplotlib.figure.Figure, optional
    """
    fig = fig or plt.figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    t = design.t
    panels = [
        ("length", "length L [m]"),
        ("length_rate", "length rate L' [m/s]"),
        ("spin_rate", "spin rate theta' [rad/s]"),
        ("tension", "tension T [N]"),
    ]
    for ax, (name, label) in zip(axes.flat, panels, strict=True):
        ax.plot(t, design.programs[name], lw=1.2)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].plot(t, design.programs["reel_length"], lw=0.8, ls="--",
                    label="reel command l (unstretched)")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time t [s]")
    state = "feasible" if design.feasible else "INFEASIBLE"
    fig.suptitle(f"Feedforward deployment law ({state})\n{_caption(design.scenario)}",
                 fontsize=10)
    return fig
