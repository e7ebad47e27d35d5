"""Figures of simulated deployments: the paper's Fig. 12 and Fig. 13.

Each function takes a :class:`~tetherdeploy.simulation.Trajectory` and ``ax=None`` and
returns the figure; the Agg backend is used when no display is available (as in
:mod:`tetherdeploy.plotting`).
"""

from __future__ import annotations

import math

import numpy as np

from tetherdeploy.plotting import _caption, plt

__all__ = ["plot_spin_ripple", "plot_trajectory_3d"]


def plot_spin_ripple(traj, ax=None):
    """Plot the spin rate after deployment about its mean, as in the paper's Fig. 12.

    The gravitational torque ``-3 omega^2 m* L^2 sin theta cos theta`` makes the spin
    rate ripple at twice the spin frequency; the title gives the measured ripple
    (half peak-to-peak), its frequency, and the tension ripple that goes with it.

    Parameters
    ----------
    traj : Trajectory
        A run with a free phase (``t_end > T_F``).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    .. [1] The paper, Fig. 12 and the text after it (tension ripple about 0.0002 N).
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    else:
        fig = ax.figure
    free = traj.free_phase
    t = traj.time[free]
    s = traj.summary()
    if t.size:
        mean = s["spin_rate_mean"]
        ax.plot(t, traj.spin_rate[free] - mean, lw=1.0, color="C0")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"spin rate - {mean:.9g} rad/s  [rad/s]")
    else:
        ax.text(0.5, 0.5, "no free phase: run with t_end > deployment.duration",
                ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("time [s]")
    w = traj.scenario.deployment.final_spin_rate
    ax.set_title(
        f"Spin rate after deployment ({traj.model} model): ripple +-{s['spin_rate_ripple']:.3g}"
        f" rad/s at {s['spin_ripple_frequency']:.4g} rad/s (2 wF = {2 * w:g} rad/s);\n"
        f"tension ripple +-{s['tension_ripple']:.2g} N",
        fontsize=9,
    )
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    fig.text(0.01, 0.005, _caption(traj.scenario), fontsize=7, color="0.4")
    return fig


def plot_trajectory_3d(traj, ax=None, *, free_phase: bool = False):
    """Plot the path of the upper end body in the orbital frame, as in the paper's Fig. 13.

    The body that is up (along the local vertical x) at push-off, relative to the
    tether's centre of mass: the spiral it winds while the reel pays out; the lower
    body's path is the same turned by pi. Axes x local vertical, y along the velocity,
    z orbit normal, m.

    Parameters
    ----------
    traj : Trajectory
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        A 3-D axes (``projection="3d"``).
    free_phase : bool
        Also draw the free phase after the deployment.

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    .. [1] The paper, Fig. 13 (deployment to 16 m at 1 rad/s).
    """
    if ax is None:
        fig = plt.figure(figsize=(7, 6), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.figure
    sel = np.ones_like(traj.time, dtype=bool) if free_phase else traj.deployment
    m = traj.scenario.tether.end_mass
    share = m / (2.0 * m)  # lower body's mass over the total: the upper body's lever
    x, y, z = (share * traj.variables[k][sel] for k in ("x", "y", "z"))
    ax.plot(x, y, z, lw=0.6, color="C0")
    ax.scatter([x[0]], [y[0]], [z[0]], color="C2", s=15, label="push-off")
    ax.scatter([x[-1]], [y[-1]], [z[-1]], color="C3", s=15, label="end")
    ax.set_xlabel("x, local vertical [m]")
    ax.set_ylabel("y, along track [m]")
    ax.set_zlabel("z, orbit normal [m]")
    reach = float(np.nanmax(np.abs(np.concatenate([x, y])))) if x.size else 1.0
    depth = float(np.nanmax(np.abs(z))) if z.size else 0.0
    ax.set_zlim(-max(depth, 0.05 * reach), max(depth, 0.05 * reach))
    L_end = float(traj.length[sel][-1]) if x.size else math.nan
    ax.set_title(
        f"Upper body relative to the centre of mass ({traj.model} model); "
        f"final length {L_end:.4f} m",
        fontsize=9,
    )
    ax.legend(loc="upper left", fontsize=8)
    fig.text(0.01, 0.005, _caption(traj.scenario), fontsize=7, color="0.4")
    return fig
