"""The bead model's cable shape at a few instants, in the frame spinning with the line.

The frame of each instant: origin at the deployer body, the first axis along the line
to the far body, the second in the orbit plane (ahead in the spin), the third out of
it. The deflections from the line (m) are drawn against the distance along it (m), in
the plane and out of it, one curve per instant; the nodes are the markers.
"""

from __future__ import annotations

import numpy as np

from tetherdeploy.plotting._style import caption

__all__ = ["cable_shapes", "plot_cable_shape"]


def cable_shapes(traj, times) -> list[tuple[float, np.ndarray]]:
    """Return ``(t, nodes)`` at the samples nearest ``times`` (s); ``nodes`` of shape
    ``(n, 3)``: along the line, in-plane and out-of-plane deflection, m."""
    names = list(traj.states)
    n_max = len(names) // 6
    X = np.stack([traj.states[k] for k in names[:3 * n_max]], axis=1)
    active = np.asarray(traj.variables["active_nodes"]).astype(int)
    out = []
    for when in times:
        k = int(np.argmin(np.abs(traj.time - when)))
        n = active[k]
        slots = [0] + [n_max - n + j for j in range(1, n)]
        pos = X[k].reshape(n_max, 3)[slots]
        rel = pos - pos[0]
        e1 = rel[-1] / np.linalg.norm(rel[-1])
        normal = np.array([0.0, 0.0, 1.0])
        e3 = normal - e1 * (normal @ e1)
        e3 /= np.linalg.norm(e3)
        e2 = np.cross(e3, e1)
        out.append((float(traj.time[k]), np.stack([rel @ e1, rel @ e2, rel @ e3], axis=1)))
    return out


def plot_cable_shape(traj, times=None, fig=None):
    """Plot the cable's shape at ``times`` (s; default five instants over the run).

    Returns the figure (two axes: in-plane and out-of-plane deflection, mm, against
    the distance along the line, m).
    """
    from tetherdeploy.plotting import plt

    if times is None:
        T_F = traj.scenario.deployment.duration
        times = [0.0, 0.25 * T_F, 0.5 * T_F, 0.9 * T_F, float(traj.time[-1])]
    if fig is None:
        fig = plt.figure(figsize=(8, 6), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for t, nodes in cable_shapes(traj, times):
        line, = ax1.plot(nodes[:, 0], 1e3 * nodes[:, 1], marker="o", ms=3,
                         label=f"t = {t:.1f} s ({len(nodes)} nodes)")
        ax2.plot(nodes[:, 0], 1e3 * nodes[:, 2], marker="o", ms=3, color=line.get_color())
    ax1.set_ylabel("in-plane deflection [mm]")
    ax2.set_ylabel("out-of-plane deflection [mm]")
    ax2.set_xlabel("distance along the line from the deployer [m]")
    ax1.legend(fontsize=8)
    s = traj.scenario
    ax1.set_title(f"Bead cable in the spinning frame: {int(s.tether.segments)} segments, "
                  f"{s.tether.linear_density:g} kg/m\n{caption(s)}", fontsize=9)
    for ax in (ax1, ax2):
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.grid(alpha=0.3)
    return fig
