"""Figures, drawn from data: the one place where tetherdeploy uses Matplotlib.

Runs and studies return data (a :class:`~tetherdeploy.feedforward.Design`, a
:class:`~tetherdeploy.simulation.Trajectory`, a region or sweep dataset, a
:class:`~tetherdeploy.montecarlo.MonteCarloResult`); the modules of this package draw
that data and compute no physics:

========================  ==========================================================
:mod:`.law`               ``law.png`` of ``tetherdeploy run``: L, L', theta', T against t
:mod:`.comparison`        ``tetherdeploy compare``: each law's L, theta', T against t
:mod:`.dynamics`          a simulated run: spin-rate ripple (Fig. 12), 3-D path (Fig. 13)
:mod:`.region`            permissible-region maps and 1-D margins from ``region_map`` data
:mod:`.montecarlo`        histograms and scatter plots of a Monte Carlo study
:mod:`.paper`             Figs. 2-13 of the paper from the data of ``paper_figures``
========================  ==========================================================

Every plot function takes its data and ``ax=None`` (or ``fig=None``) and returns the
figure; with an ``ax`` it draws into that axes and leaves the rest of the figure alone.

Backend policy
--------------
This module is the only one that looks at Matplotlib's backend, once, when it is first
imported (importing :mod:`tetherdeploy` itself does not import Matplotlib):

- A backend the user chose is kept, whatever it is: ``MPLBACKEND``, ``backend`` in a
  matplotlibrc, or ``matplotlib.use()`` (or pyplot already set up) before the import.
- Otherwise Matplotlib would pick one itself. Where there is no display (a POSIX system
  other than macOS with neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` set: a server, CI, a
  container) Agg is selected, so figures render headless without trying GUI toolkits.
  Where there is a display the choice is left to Matplotlib (an interactive backend).
"""

from __future__ import annotations

import os
import sys

import matplotlib

__all__ = [
    "caption",
    "histograms",
    "plot_law",
    "plot_law_comparison",
    "plot_margins_1d",
    "plot_region",
    "plot_spin_ripple",
    "plot_trajectory_3d",
    "plt",
    "save_figures",
    "scatter",
]


def _chosen_backend() -> str | None:
    """Return the backend the user (or pyplot) set, or None when Matplotlib would pick."""
    params = matplotlib.rcParams
    try:
        return params._get_backend_or_none()
    except AttributeError:  # pragma: no cover - older Matplotlib
        from matplotlib import rcsetup

        value = dict.__getitem__(params, "backend")
        return None if value is getattr(rcsetup, "_auto_backend_sentinel", None) else value


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32", "cygwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


if _chosen_backend() is None and not _has_display():
    matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (after the backend policy)

from tetherdeploy.plotting._style import caption  # noqa: E402
from tetherdeploy.plotting.comparison import plot_law_comparison  # noqa: E402
from tetherdeploy.plotting.dynamics import plot_spin_ripple, plot_trajectory_3d  # noqa: E402
from tetherdeploy.plotting.law import plot_law  # noqa: E402
from tetherdeploy.plotting.montecarlo import histograms, save_figures, scatter  # noqa: E402
from tetherdeploy.plotting.region import plot_margins_1d, plot_region  # noqa: E402
