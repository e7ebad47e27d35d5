"""The figure of ``tetherdeploy compare``: each law's length, spin rate and tension."""

from __future__ import annotations

import textwrap

from tetherdeploy.plotting._style import caption

__all__ = ["plot_law_comparison"]


def plot_law_comparison(comparison, fig=None):
    """Plot the length, spin rate and tension of each law flown, against time.

    Parameters
    ----------
    comparison : LawComparison
        From :func:`tetherdeploy.comparison.compare_laws` (its ``trajectories`` and
        ``laws``: the legend gives each law's angle from the vertical at ``T_F``).
    fig : matplotlib.figure.Figure, optional
        Draw here (three stacked axes are added); default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from tetherdeploy.plotting import plt

    if fig is None:
        fig = plt.figure(figsize=(8, 8.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    s = comparison.scenario
    T_F = s.deployment.duration
    for i, (law, tr) in enumerate(comparison.trajectories.items()):
        pitch = comparison.laws[law]["pitch_at_end"]
        style = {"lw": 1.6 if law == "paper" else 1.0, "color": f"C{i}",
                 "label": f"{law} (ends {pitch:+.3g} rad from the vertical)"}
        axes[0].plot(tr.time, tr.length, **style)
        axes[1].plot(tr.time, tr.spin_rate, **style)
        axes[2].plot(tr.time, tr.tension, **style)
    for ax, label in zip(axes, ("length L [m]", "spin rate θ' [rad/s]", "tension T [N]"),
                         strict=True):
        ax.set_ylabel(label)
        ax.axvline(T_F, color="0.6", lw=0.6, ls="--")
        ax.grid(alpha=0.3)
    if all(float(tr.spin_rate.min()) > 0 for tr in comparison.trajectories.values()):
        axes[1].set_yscale("log")  # w0 to wF spans decades
    axes[0].legend(fontsize=8, loc="lower right")
    axes[2].set_xlabel("time t [s] (dashed: the end of the deployment, T_F)")
    # Wrapped: the words of the models flown are longer than the figure is wide.
    title = textwrap.fill(f"The paper's law against simpler reel programs "
                          f"({comparison.flown_by()})", 110)
    fig.suptitle(f"{title}\n{caption(s)}", fontsize=9)
    return fig
