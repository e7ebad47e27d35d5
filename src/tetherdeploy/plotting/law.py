"""``law.png`` of ``tetherdeploy run``: the feedforward law against time."""

from __future__ import annotations

from tetherdeploy.plotting._style import caption

__all__ = ["LAW_PANELS", "plot_law"]

#: The four panels: (program, axis label with unit).
LAW_PANELS = (
    ("length", "length L, l [m]"),
    ("length_rate", "length rate L' [m/s]"),
    ("spin_rate", "spin rate θ' [rad/s]"),
    ("tension", "tension T [N]"),
)


def plot_law(design, fig=None):
    """Plot L, L', theta' and T against time in four panels; return the figure.

    The length panel also shows the reel command, the unstretched length ``l`` the reel
    pays out; both curves are in its legend.

    Parameters
    ----------
    design : Design
        Its ``t``, ``programs`` (``length``, ``reel_length``, ``length_rate``,
        ``spin_rate``, ``tension``), ``feasible`` and ``scenario`` are drawn as they are.
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from tetherdeploy.plotting import plt

    fig = fig or plt.figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    t, programs = design.t, design.programs
    for ax, (name, label) in zip(axes.flat, LAW_PANELS, strict=True):
        ax.plot(t, programs[name], lw=1.2, color="C0",
                label="L, designed length (stretched)" if name == "length" else None)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].plot(t, programs["reel_length"], lw=1.0, ls="--", color="C1",
                    label="l, reel command (unstretched)")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time t [s]")
    state = "feasible" if design.feasible else "INFEASIBLE"
    fig.suptitle(f"Feedforward deployment law ({state})\n{caption(design.scenario)}",
                 fontsize=10)
    return fig
