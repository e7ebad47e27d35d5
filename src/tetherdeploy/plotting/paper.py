"""Figs. 2-13 of the paper, drawn from the data :mod:`tetherdeploy.paper_figures` computes.

- Figs. 2-8: a program over time and turns, from the turns sweep (an xarray Dataset
  with ``time`` and ``deployment.turns``): as the paper draws it
  (:func:`plot_turns_surface`) and as a colour map with the permissible band
  (:func:`plot_turns_map`).
- Figs. 9-10: ``L(t)`` and ``L'(t)`` over ``r0``, from the ``r0`` sweep
  (:func:`plot_r0_programs`, :func:`plot_r0_surface`).
- Fig. 11: the gravitational torque and its envelope (:func:`plot_gravity_torque`).
- Figs. 12-13: a simulated run (:func:`plot_spin_ripple_figure`,
  :func:`plot_path_figure`, on :mod:`tetherdeploy.plotting.dynamics`).

Nothing here designs, sweeps or simulates.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tetherdeploy.plotting._style import caption, new_axes, set_symlog_ticks
from tetherdeploy.plotting.dynamics import plot_spin_ripple, plot_trajectory_3d

__all__ = [
    "PROGRAM_LABELS",
    "plot_gravity_torque",
    "plot_path_figure",
    "plot_r0_programs",
    "plot_r0_surface",
    "plot_spin_ripple_figure",
    "plot_turns_map",
    "plot_turns_surface",
    "program_label",
    "title",
]

#: Axis labels (with units) of the programs of the paper's figures.
PROGRAM_LABELS = {
    "length": "length L [m]",
    "length_rate": "length rate L' [m/s]",
    "pitch": "pitch θ [rad]",
    "spin_rate": "spin rate θ' [rad/s]",
    "spin_accel": "spin acceleration θ'' [rad/s²]",
    "tension": "tension T [N]",
    "elongation": "elongation ΔL [m]",
    "gravity_torque": "torque M [N m]",
}

#: Programs that change sign, drawn on a symmetric log scale with their zero contour.
SIGNED = ("length_rate", "spin_accel")


def program_label(program: str) -> str:
    """Return the axis label of a program, with its unit."""
    if program in PROGRAM_LABELS:
        return PROGRAM_LABELS[program]
    from tetherdeploy.core.deployment_law import PROGRAM_UNITS

    return f"{program} [{PROGRAM_UNITS[program]}]"


def _scenario_of(ds):
    """The scenario a sweep dataset records in its ``scenario`` attribute."""
    from tetherdeploy.scenario import Scenario, tomllib

    return Scenario.from_dict(tomllib.loads(ds.attrs["scenario"]))


def title(fig, number: int | None, what: str, scenario) -> None:
    """Set the figure's title: ``Fig. N: what`` and the scenario line."""
    head = f"Fig. {number}: {what}" if number else what
    fig.suptitle(f"{head}\nscenario: {caption(scenario)}", fontsize=9)


def _name(label: str) -> str:
    return label.split(" [")[0]


def plot_turns_surface(ds, program: str, ax=None, *, label: str | None = None,
                       number: int | None = None):
    """Draw one program as a 3-D surface over time and turns, as the paper does.

    Parameters
    ----------
    ds : xarray.Dataset
        The turns sweep (``time``, ``deployment.turns``, the program).
    program : str
    ax : mpl_toolkits.mplot3d.Axes3D, optional
    label : str, optional
        Axis label with unit (default :func:`program_label`).
    number : int, optional
        The paper's figure number, for the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax, _ = new_axes(ax, size=(8, 6), projection="3d")
    t, n, z = ds["time"].values, ds["deployment.turns"].values, ds[program].values
    label = label or program_label(program)
    tt, nn = np.meshgrid(t, n)
    ax.plot_surface(tt, nn, z, cmap="viridis", rcount=len(n), ccount=min(len(t), 120),
                    linewidth=0.1, edgecolor="k", alpha=0.95)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("turns n_rot")
    ax.set_zlabel(label)
    ax.view_init(elev=28, azim=-125)
    title(fig, number, f"{_name(label)} over time and turns (surface)", _scenario_of(ds))
    return fig


def plot_turns_map(ds, program: str, ax=None, *, band: Sequence[tuple[float, float]] = (),
                   paper_band: tuple[float, float] | None = None, label: str | None = None,
                   number: int | None = None):
    """Draw one program as a colour map over time and turns, the permissible band marked.

    Parameters
    ----------
    ds : xarray.Dataset
        The turns sweep.
    program : str
    ax : matplotlib.axes.Axes, optional
    band : sequence of (float, float)
        Feasible intervals of ``n`` (this project's), drawn as solid lines.
    paper_band : (float, float), optional
        The band the paper names, drawn dotted.
    label : str, optional
    number : int, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax, _ = new_axes(ax)
    t, n, z = ds["time"].values, ds["deployment.turns"].values, ds[program].values
    label = label or program_label(program)
    cmap, norm = "viridis", None
    signed = program in SIGNED
    if signed:
        import matplotlib.colors as mcolors

        # A sign change means retrieval (L' < 0) or spin-up (theta'' > 0); the retrieval
        # at many turns is small, so a symmetric log scale keeps it visible.
        lim = float(np.nanmax(np.abs(z)))
        linthresh = 1e-3 * lim
        cmap, norm = "RdBu_r", mcolors.SymLogNorm(linthresh, vmin=-lim, vmax=lim)
    mesh = ax.pcolormesh(t, n, z, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    bar = fig.colorbar(mesh, ax=ax, label=label)
    if signed:
        set_symlog_ticks(bar.ax.yaxis, lim, linthresh)
        # Both ends are zero by design: contour the interior only.
        inner = slice(1, -1)
        cs = ax.contour(t[inner], n, z[:, inner], levels=[0.0], colors="k", linewidths=0.8)
        ax.clabel(cs, fmt={0.0: "0"}, fontsize=7)
    for i, (lo, hi) in enumerate(band):
        for v in (lo, hi):
            ax.axhline(v, color="w", lw=2.2)
            ax.axhline(v, color="k", lw=1.0,
                       label="permissible band (this project)" if i == 0 and v == lo else None)
            ax.annotate(f"n = {v:.2f}", (1.0, v), xycoords=("axes fraction", "data"),
                        xytext=(-4, 2), textcoords="offset points", ha="right",
                        va="bottom", fontsize=7, color="k",
                        bbox={"fc": "w", "ec": "none", "alpha": 0.7, "pad": 0.5})
    if paper_band is not None:
        for v in paper_band:
            ax.axhline(v, color="m", lw=1.2, ls=":",
                       label=(f"band the paper names ({paper_band[0]:g}, {paper_band[1]:g})"
                              if v == paper_band[0] else None))
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("turns n_rot")
    if band or paper_band is not None:
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    title(fig, number, f"{_name(label)} over time and turns (map)", _scenario_of(ds))
    return fig


def plot_r0_programs(ds, program: str, ax=None, *, number: int | None = None):
    """Draw ``L(t)`` or ``L'(t)`` for every ``r0`` of the ``r0`` sweep, one line each."""
    from tetherdeploy.plotting import plt

    fig, ax, _ = new_axes(ax)
    t = ds["time"].values
    r0 = ds["r0"].values
    colours = plt.get_cmap("plasma")(np.linspace(0.0, 0.85, len(r0)))
    for i, r in enumerate(r0):
        ax.plot(t, ds[program].values[i], color=colours[i], lw=1.2, label=f"r0 = {r:.1f} m")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(program_label(program))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    title(fig, number, f"{_name(program_label(program))} over r0 = L0/2", _scenario_of(ds))
    return fig


def plot_r0_surface(ds, program: str, ax=None, *, number: int | None = None):
    """Draw ``L(t)`` or ``L'(t)`` over time and ``r0`` as a 3-D surface."""
    fig, ax, _ = new_axes(ax, size=(8, 6), projection="3d")
    t, r0 = ds["time"].values, ds["r0"].values
    tt, rr = np.meshgrid(t, r0)
    ax.plot_surface(tt, rr, ds[program].values, cmap="plasma", rcount=len(r0),
                    ccount=min(len(t), 120), linewidth=0.1, edgecolor="k")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("r0 = L0/2 [m]")
    ax.set_zlabel(program_label(program))
    ax.view_init(elev=25, azim=-125)
    title(fig, number, f"{_name(program_label(program))} over time and r0", _scenario_of(ds))
    return fig


def plot_gravity_torque(torque, ax=None, *, number: int | None = 11):
    """Draw the gravitational torque on the tether during deployment (Fig. 11).

    Parameters
    ----------
    torque : GravityTorque
        Its ``t`` (s), ``torque`` and ``envelope`` (N m) and ``scenario``
        (:func:`tetherdeploy.paper_figures.gravity_torque`).
    ax : matplotlib.axes.Axes, optional
    number : int, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax, _ = new_axes(ax, size=(9, 4.5))
    ax.plot(torque.t, torque.torque, lw=0.5, color="tab:blue", label="M(t)")
    ax.plot(torque.t, torque.envelope, color="k", lw=1.0, ls="--",
            label="envelope 1.5 ω² m* L²")
    ax.plot(torque.t, -torque.envelope, color="k", lw=1.0, ls="--")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("gravitational torque M [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    title(fig, number, "gravitational torque during deployment", torque.scenario)
    return fig


def plot_spin_ripple_figure(traj, summary=None, *, number: int | None = 12):
    """Fig. 12: the spin rate after deployment of a simulated run (a new figure)."""
    fig = plot_spin_ripple(traj, summary=summary)
    title(fig, number, "spin rate after deployment", traj.scenario)
    return fig


def plot_path_figure(traj, *, number: int | None = 13, what: str = ""):
    """Fig. 13: the path of the upper body of a simulated run (a new figure)."""
    fig = plot_trajectory_3d(traj)
    title(fig, number, what or "trajectory of the upper body", traj.scenario)
    return fig
